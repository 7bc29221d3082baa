/*
 * FMI 2.0 get/set of variables (value reference = row of MODEL_VARIABLES) and the FMU state functions, on the shared
 * instance: ranges and rules across parameters (fmu_variables.c), outputs sampled lazily and, in the error state,
 * those of the last good sample with fmi2Warning (fmu_instance.c), snapshots and serialized states (fmu_state.c).
 */
#include "fmi2_glue.h"

#define INST ((ModelInstance *)c)

static const char *type_name(VariableType type) {
    switch (type) {
    case VARIABLE_REAL: return "Real";
    case VARIABLE_INTEGER: return "Integer";
    default: return "Boolean";
    }
}

/* The variable behind vr if it exists and has the given type, else log and NULL. */
static const ModelVariable *variable(ModelInstance *inst, const char *function, fmi2ValueReference vr, VariableType type) {
    const ModelVariable *v;
    if (vr >= MODEL_NUMBER_OF_VARIABLES) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: unknown value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = &MODEL_VARIABLES[vr];
    if (v->type != type) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: variable %s (value reference %u) is a %s", function, v->name, (unsigned)vr,
                type_name(v->type));
        return NULL;
    }
    return v;
}

static fmi2Status get_values(ModelInstance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr, VariableType type,
                             fmi2Real *reals, fmi2Boolean *booleans, fmi2Integer *integers) {
    size_t i;
    int warned = 0;
    FmuStatus result = FMU_OK;
    if (!fmu_entry(inst, function, ST_INITIALISED)) return fmi2Error;
    if (nvr > 0 && vr == NULL) return (fmi2Status)fmu_refuse(inst, function, "vr is NULL");
    for (i = 0; i < nvr; i++) {
        const ModelVariable *v = variable(inst, function, vr[i], type);
        if (v == NULL) return (fmi2Status)fmu_finish(inst, FMU_ERROR);
        if (v->causality == CAUSALITY_OUTPUT) {
            const FmuStatus status = fmu_before_output(inst, function, &warned);
            if (status >= FMU_ERROR) return (fmi2Status)fmu_finish(inst, status);
            if (status > result) result = status;
        }
        if (type == VARIABLE_REAL)
            reals[i] = fmu_get_real(inst, v);
        else if (type == VARIABLE_INTEGER)
            integers[i] = fmu_get_int(inst, v);
        else
            booleans[i] = fmu_get_int(inst, v) ? fmi2True : fmi2False;
    }
    return (fmi2Status)result;
}

/* Set vr[0 .. nvr-1] from value (doubles, or fmi2Integer / fmi2Boolean, both int), each checked before it is stored. */
static fmi2Status set_values(ModelInstance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr, VariableType type,
                             const void *value) {
    size_t i;
    if (!fmu_entry(inst, function, ST_SETTABLE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return (fmi2Status)fmu_refuse(inst, function, "vr or value is NULL");
    for (i = 0; i < nvr; i++) {
        const ModelVariable *v = variable(inst, function, vr[i], type);
        int ok;
        if (v == NULL || !fmu_settable(inst, function, v, v->name)) return (fmi2Status)fmu_finish(inst, FMU_ERROR);
        if (type == VARIABLE_REAL)
            ok = fmu_set_real(inst, function, v, ((const fmi2Real *)value)[i]);
        else if (type == VARIABLE_INTEGER)
            ok = fmu_set_integer(inst, function, v, (int)((const fmi2Integer *)value)[i]);
        else
            ok = fmu_set_boolean(inst, function, v, ((const fmi2Boolean *)value)[i] != fmi2False);
        if (!ok) return (fmi2Status)fmu_finish(inst, FMU_ERROR);
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return get_values(INST, "fmi2GetReal", vr, nvr, VARIABLE_REAL, value, NULL, NULL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return get_values(INST, "fmi2GetInteger", vr, nvr, VARIABLE_INTEGER, NULL, NULL, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return get_values(INST, "fmi2GetBoolean", vr, nvr, VARIABLE_BOOLEAN, NULL, value, NULL);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return set_values(INST, "fmi2SetReal", vr, nvr, VARIABLE_REAL, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_values(INST, "fmi2SetInteger", vr, nvr, VARIABLE_INTEGER, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_values(INST, "fmi2SetBoolean", vr, nvr, VARIABLE_BOOLEAN, value);
}

static fmi2Status no_such_type(fmi2Component c, const char *function, size_t nvr, int allowed) {
    if (!fmu_entry(INST, function, allowed)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_refuse(INST, function, "this FMU has no variables of that type");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2GetString", nvr, ST_INITIALISED);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2SetString", nvr, ST_SETTABLE);
}

/* ---- FMU state --------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!fmu_entry(INST, "fmi2GetFMUstate", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_get_state(INST, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    if (!fmu_entry(INST, "fmi2SetFMUstate", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_set_state(INST, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!fmu_entry(INST, "fmi2FreeFMUstate", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_free_state(INST, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    if (!fmu_entry(INST, "fmi2SerializedFMUstateSize", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_serialized_size(INST, "fmi2SerializedFMUstateSize", size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    if (!fmu_entry(INST, "fmi2SerializeFMUstate", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_serialize(INST, "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    if (!fmu_entry(INST, "fmi2DeSerializeFMUstate", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_deserialize(INST, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size, FMUstate);
}
