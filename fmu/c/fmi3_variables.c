/*
 * FMI 3.0 get/set of variables: each FMI 3 variable is a run of consecutive scalars of MODEL_VARIABLES (an array
 * row-major, or one scalar), read and written through the shared scalar rules (fmu_variables.c: ranges, rules
 * across parameters) and the shared output rule (fmu_instance.c: sampled lazily; in the error state the last
 * good sample's outputs with fmi3Warning). Value reference 0 is time, the master's (previous point + step).
 */
#include "fmi3_glue.h"

#define INST ((ModelInstance *)instance)

static const char *type_name(VariableType type) {
    switch (type) {
    case VARIABLE_REAL: return "Float64";
    case VARIABLE_INTEGER: return "Int32";
    default: return "Boolean";
    }
}

/* The FMI 3 variable behind vr if it exists and has this type, else log and NULL (time, vr 0, is handled by the callers). */
static const Fmi3Variable *variable(ModelInstance *inst, const char *function, fmi3ValueReference vr, VariableType type) {
    const Fmi3Variable *v;
    if (vr < 1 || vr > MODEL_FMI3_NUMBER_OF_VARIABLES) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: unknown value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = &MODEL_FMI3_VARIABLES[vr - 1];
    if (MODEL_VARIABLES[v->first].type != type) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: variable %s (value reference %u) is a %s", function, v->name, (unsigned)vr,
                type_name(MODEL_VARIABLES[v->first].type));
        return NULL;
    }
    return v;
}

/* The values of vr[0 .. nvr-1] in order, each variable's elements row-major; nValues must be their total. */
static fmi3Status get_values(ModelInstance *inst, const char *function, const fmi3ValueReference vr[], size_t nvr, VariableType type, void *values,
                             size_t nValues) {
    size_t i, j, n = 0;
    int warned = 0;
    FmuStatus result = FMU_OK;
    if (!fmu_entry(inst, function, ST_INITIALISED)) return fmi3Error;
    if (nvr > 0 && (vr == NULL || values == NULL)) return (fmi3Status)fmu_refuse(inst, function, "valueReferences or values is NULL");
    for (i = 0; i < nvr; i++) {
        const Fmi3Variable *v;
        if (type == VARIABLE_REAL && vr[i] == FMI3_TIME_VR) {
            if (n + 1 > nValues) break;
            ((fmi3Float64 *)values)[n++] = sample_clock_next_point(&inst->s.clock);
            continue;
        }
        v = variable(inst, function, vr[i], type);
        if (v == NULL) return (fmi3Status)fmu_finish(inst, FMU_ERROR);
        if (n + v->count > nValues) break;
        if (MODEL_VARIABLES[v->first].causality == CAUSALITY_OUTPUT) {
            const FmuStatus status = fmu_before_output(inst, function, &warned);
            if (status >= FMU_ERROR) return (fmi3Status)fmu_finish(inst, status);
            if (status > result) result = status;
        }
        for (j = 0; j < v->count; j++, n++) {
            const ModelVariable *e = &MODEL_VARIABLES[v->first + j];
            if (type == VARIABLE_REAL)
                ((fmi3Float64 *)values)[n] = fmu_get_real(inst, e);
            else if (type == VARIABLE_INTEGER)
                ((fmi3Int32 *)values)[n] = (fmi3Int32)fmu_get_int(inst, e);
            else
                ((fmi3Boolean *)values)[n] = fmu_get_int(inst, e) != 0;
        }
    }
    if (i < nvr || n != nValues) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: nValues = %u does not match the %u value references' number of elements", function,
                (unsigned)nValues, (unsigned)nvr);
        return (fmi3Status)fmu_finish(inst, FMU_ERROR);
    }
    return (fmi3Status)result;
}

static fmi3Status set_values(ModelInstance *inst, const char *function, const fmi3ValueReference vr[], size_t nvr, VariableType type,
                             const void *values, size_t nValues) {
    size_t i, j, n = 0, total = 0;
    if (!fmu_entry(inst, function, ST_SETTABLE)) return fmi3Error;
    if (nvr > 0 && (vr == NULL || values == NULL)) return (fmi3Status)fmu_refuse(inst, function, "valueReferences or values is NULL");
    for (i = 0; i < nvr; i++) { /* check the whole call before storing anything */
        const Fmi3Variable *v;
        if (type == VARIABLE_REAL && vr[i] == FMI3_TIME_VR)
            return (fmi3Status)fmu_refuse(inst, function, "time (value reference 0) is the independent variable and cannot be set");
        v = variable(inst, function, vr[i], type);
        if (v == NULL || !fmu_settable(inst, function, &MODEL_VARIABLES[v->first], v->name)) return (fmi3Status)fmu_finish(inst, FMU_ERROR);
        total += v->count;
    }
    if (total != nValues) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: nValues = %u but the %u value references have %u elements", function, (unsigned)nValues,
                (unsigned)nvr, (unsigned)total);
        return (fmi3Status)fmu_finish(inst, FMU_ERROR);
    }
    for (i = 0; i < nvr; i++) {
        const Fmi3Variable *v = &MODEL_FMI3_VARIABLES[vr[i] - 1];
        for (j = 0; j < v->count; j++, n++) {
            const ModelVariable *e = &MODEL_VARIABLES[v->first + j];
            int ok;
            if (type == VARIABLE_REAL)
                ok = fmu_set_real(inst, function, e, ((const fmi3Float64 *)values)[n]);
            else if (type == VARIABLE_INTEGER)
                ok = fmu_set_integer(inst, function, e, (int)((const fmi3Int32 *)values)[n]);
            else
                ok = fmu_set_boolean(inst, function, e, ((const fmi3Boolean *)values)[n] ? 1 : 0);
            if (!ok) return (fmi3Status)fmu_finish(inst, FMU_ERROR);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[], size_t nValues) {
    return get_values(INST, "fmi3GetFloat64", vr, nvr, VARIABLE_REAL, values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues) {
    return get_values(INST, "fmi3GetInt32", vr, nvr, VARIABLE_INTEGER, values, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[], size_t nValues) {
    return get_values(INST, "fmi3GetBoolean", vr, nvr, VARIABLE_BOOLEAN, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t nValues) {
    return set_values(INST, "fmi3SetFloat64", vr, nvr, VARIABLE_REAL, values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[], size_t nValues) {
    return set_values(INST, "fmi3SetInt32", vr, nvr, VARIABLE_INTEGER, values, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[], size_t nValues) {
    return set_values(INST, "fmi3SetBoolean", vr, nvr, VARIABLE_BOOLEAN, values, nValues);
}
