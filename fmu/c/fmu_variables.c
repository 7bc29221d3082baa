/*
 * One scalar of the model's variable table, for both FMI glues: start values, the rules for setting a variable
 * now, its range and the model's rules across parameters (the same numbers as the XML's min/max), and reading
 * its field; see fmu_instance.h. Each glue maps its value references (FMI 3: arrays of consecutive scalars)
 * onto these.
 */
#include "fmu_instance.h"

#include <math.h>
#include <string.h>

void fmu_set_start_values(ModelData *data) {
    size_t i;
    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {
        const ModelVariable *v = &MODEL_VARIABLES[i];
        char *field = (char *)data + v->offset;
        if (v->type == VARIABLE_REAL) {
            memcpy(field, &v->start, sizeof(double));
        } else {
            const int n = v->type == VARIABLE_INTEGER ? (int)v->start : v->start != 0.0;
            memcpy(field, &n, sizeof(int));
        }
    }
}

int fmu_settable(ModelInstance *inst, const char *function, const ModelVariable *v, const char *name) {
    if (v->causality == CAUSALITY_OUTPUT) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: %s is an output and cannot be set", function, name);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && !(inst->s.machine & (ST_INSTANTIATED | ST_INIT))) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: %s is a fixed parameter and can only be set before %sExitInitializationMode (state %s, t = %.16g)", function, name,
                inst->standard->prefix, fmu_state_name(inst), fmu_time(inst));
        return 0;
    }
    return 1;
}

int fmu_in_range(const ModelInstance *inst, const char *function, const ModelVariable *v, double value) {
    if (v->has_lower && (v->lower_strict ? !(value > v->lower) : !(value >= v->lower))) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: %s = %.16g must be %s %.16g", function, v->name, value, v->lower_strict ? ">" : ">=",
                v->lower);
        return 0;
    }
    if (v->has_upper && !(value <= v->upper)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: %s = %.16g must be <= %.16g", function, v->name, value, v->upper);
        return 0;
    }
    return 1;
}

/* Store size bytes of value in v's field; for a parameter check the model's rules across parameters and restore the old
 * value if they refuse it. Between sample instants the outputs are held whatever the inputs do. */
static int store(ModelInstance *inst, const char *function, const ModelVariable *v, const void *value, size_t size) {
    char *field = (char *)&inst->s.data + v->offset;
    char old[sizeof(double)];
    if (size == sizeof(double)) { /* the sizes as constants: each copy a move, not a call (35 inputs a step) */
        memcpy(old, field, sizeof(double));
        memcpy(field, value, sizeof(double));
    } else {
        memcpy(old, field, sizeof(int));
        memcpy(field, value, sizeof(int));
    }
    if (v->causality == CAUSALITY_PARAMETER && model_check_parameters(inst, function, v) >= FMU_ERROR) {
        memcpy(field, old, size);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER || inst->s.clock.m == 0) inst->s.outputs_valid = 0;
    return 1;
}

int fmu_set_real(ModelInstance *inst, const char *function, const ModelVariable *v, double value) {
    if (!isfinite(value)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: %s = %g is not finite", function, v->name, value);
        return 0;
    }
    return fmu_in_range(inst, function, v, value) && store(inst, function, v, &value, sizeof value);
}

int fmu_set_integer(ModelInstance *inst, const char *function, const ModelVariable *v, int value) {
    return fmu_in_range(inst, function, v, (double)value) && store(inst, function, v, &value, sizeof value);
}

int fmu_set_boolean(ModelInstance *inst, const char *function, const ModelVariable *v, int value) {
    const int b = value != 0;
    return store(inst, function, v, &b, sizeof b);
}

double fmu_get_real(const ModelInstance *inst, const ModelVariable *v) {
    double x;
    memcpy(&x, (const char *)&inst->s.data + v->offset, sizeof x);
    return x;
}

int fmu_get_int(const ModelInstance *inst, const ModelVariable *v) {
    int n;
    memcpy(&n, (const char *)&inst->s.data + v->offset, sizeof n);
    return n;
}
