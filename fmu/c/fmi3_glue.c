/*
 * Generic FMI 3.0 Co-Simulation glue for a sampled-data model; see fmi3_glue.h.
 *
 * Semantics as fmi2_glue.c (fmu/CONTROLLER.md "Timing"): the model samples at t_k = t_start + k T, counted
 * as integers (k, and m / n_sub inside a period for steps H = T / n_sub), so the sample clock never reads the
 * master's time and nothing drifts. A step H = N T runs N samples on the held inputs; H = T / N holds the
 * outputs until the next sample instant.
 *
 * The time grid (issue 11, point 1), with tol = min(4 ulp(max(|t|, H)), 1e-6 T) at t = currentCommunicationPoint:
 *  - currentCommunicationPoint must equal the previous point plus the previous step within tol (a chained
 *    check: masters that accumulate t += H and masters that compute t = t0 + n H both pass);
 *  - H must be N T (N <= MAX_PERIODS_PER_STEP) or T / N (N <= MAX_SUBDIVISION) within tol;
 *  - anything else returns fmi3Discard, logged, and leaves the instance in Step Discarded: fmi3SetFMUState
 *    (a state saved before the step) or fmi3Reset continue from there. fmi3Error leaves it in the error state.
 * No event mode, clocks, intermediate update or early return (hasEventMode = false).
 */
#include "fmi3_glue.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define GRID_ULPS 4.0                   /* communication points and step sizes: within 4 ulp of max(|t|, H) */
#define GRID_MAX_REL 1e-6               /* ... and never further than 1e-6 T from the grid */
#define MAX_SUBDIVISION 1000000         /* H = T / N: N <= 10^6 */
#define MAX_PERIODS_PER_STEP 1000000LL  /* H = N T: N <= 10^6 sample periods per fmi3DoStep */

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP = 1 << 2,
    ST_STEP_DISCARDED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5
};
#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_STEP_DISCARDED | ST_TERMINATED | ST_ERROR)
#define ST_INITIALISED (ST_INIT | ST_STEP | ST_STEP_DISCARDED | ST_TERMINATED | ST_ERROR)
#define ST_SETTABLE (ST_INSTANTIATED | ST_INIT | ST_STEP)

/* Everything an FMU state snapshot holds. */
typedef struct {
    int machine;
    double start_time;     /* [s] */
    long long k;           /* sample periods completed since start_time */
    int m, n_sub;          /* position m / n_sub inside the current period (steps T / n_sub) */
    double next_point;     /* [s] the master's time: previous communication point + previous step */
    int outputs_valid;     /* outputs belong to the inputs at the current sample instant */
    int multi_step_warned; /* the H = N T warning is logged once */
    ModelData data;
} InstanceState;

struct ModelInstance {
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int log_on[LOG_NUMBER_OF_CATEGORIES];
    InstanceState s;
};

#define SERIAL_MAGIC "FMI3GLUE"
#define SERIAL_TOKEN_BYTES 64
#define SERIAL_HEADER (8 + SERIAL_TOKEN_BYTES + 8)
#define SERIAL_SIZE (SERIAL_HEADER + sizeof(InstanceState))

/* ---- the hook interface of fmi2_glue.h --------------------------------------------------- */

void fmu_log(const ModelInstance *inst, fmi2Status status, LogCategory category, const char *fmt, ...) {
    char message[2048];
    va_list args;
    if (inst == NULL || inst->logger == NULL) return;
    if (status < fmi2Discard && !inst->log_on[category] && !inst->log_on[LOG_ALL]) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    inst->logger(inst->env, (fmi3Status)status, MODEL_LOG_CATEGORIES[category], message); /* fmi2OK..fmi2Fatal = fmi3OK..fmi3Fatal */
}

ModelData *fmu_data(ModelInstance *inst) { return &inst->s.data; }

double fmu_time(const ModelInstance *inst) {
    const InstanceState *s = &inst->s;
    return s->start_time + ((double)s->k + (double)s->m / (double)s->n_sub) * model_sample_period(&s->data);
}

/* ---- state machine ------------------------------------------------------------------------ */

static const char *machine_name(int machine) {
    switch (machine) {
    case ST_INSTANTIATED: return "Instantiated";
    case ST_INIT: return "Initialization Mode";
    case ST_STEP: return "Step Mode";
    case ST_STEP_DISCARDED: return "Step Discarded";
    case ST_TERMINATED: return "Terminated";
    default: return "error";
    }
}

static int entry(ModelInstance *inst, const char *function, int allowed) {
    if (inst == NULL) return 0;
    if (inst->s.machine & allowed) {
        fmu_log(inst, fmi2OK, LOG_FMI_CALLS, "%s", function);
        return 1;
    }
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s must not be called in state %s", function, machine_name(inst->s.machine));
    inst->s.machine = ST_ERROR;
    return 0;
}

static fmi3Status finish(ModelInstance *inst, fmi3Status status) {
    if (status >= fmi3Error) inst->s.machine = ST_ERROR;
    return status;
}

static fmi3Status refuse(ModelInstance *inst, const char *function, const char *why) {
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: %s", function, why);
    return finish(inst, fmi3Error);
}

static void set_start_values(InstanceState *s) {
    size_t i;
    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {
        const ModelVariable *v = &MODEL_VARIABLES[i];
        char *field = (char *)&s->data + v->offset;
        if (v->type == VARIABLE_REAL) {
            memcpy(field, &v->start, sizeof(double));
        } else {
            const int n = v->type == VARIABLE_INTEGER ? (int)v->start : v->start != 0.0;
            memcpy(field, &n, sizeof(int));
        }
    }
    model_reset_states(&s->data);
    s->start_time = 0.0;
    s->next_point = 0.0;
    s->k = 0;
    s->m = 0;
    s->n_sub = 1;
    s->outputs_valid = 0;
    s->multi_step_warned = 0;
}

static fmi3Status ensure_outputs(ModelInstance *inst) {
    fmi2Status status;
    if (inst->s.outputs_valid || inst->s.m != 0 || !(inst->s.machine & (ST_INIT | ST_STEP))) return fmi3OK;
    status = model_sample(inst);
    if (status <= fmi2Warning) inst->s.outputs_valid = 1;
    return (fmi3Status)status;
}

/* ---- inquiry, logging, creation --------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    ModelInstance *inst = (ModelInstance *)instance;
    size_t i;
    int j;
    if (!entry(inst, "fmi3SetDebugLogging", ST_ANY)) return fmi3Error;
    if (nCategories == 0) {
        for (j = 0; j < LOG_NUMBER_OF_CATEGORIES; j++) inst->log_on[j] = loggingOn;
        return fmi3OK;
    }
    for (i = 0; i < nCategories; i++) {
        int found = -1;
        for (j = 0; j < LOG_NUMBER_OF_CATEGORIES && categories != NULL && categories[i] != NULL; j++)
            if (strcmp(categories[i], MODEL_LOG_CATEGORIES[j]) == 0) found = j;
        if (found < 0) {
            fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi3SetDebugLogging: unknown log category \"%s\" (see <LogCategories> in modelDescription.xml)",
                    (categories != NULL && categories[i] != NULL) ? categories[i] : "(null)");
            return finish(inst, fmi3Error);
        }
        inst->log_on[found] = loggingOn;
    }
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateModelExchange: this FMU is Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    ModelInstance *inst;
    const int named = instanceName != NULL && instanceName[0] != '\0';
    char why[512];
    int j;
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    why[0] = '\0';
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_GUID) != 0 || !named)
        snprintf(why, sizeof why, "fmi3InstantiateCoSimulation: expected instantiationToken = %s and a non-empty instanceName but got %s, \"%s\"",
                 MODEL_GUID, instantiationToken != NULL ? instantiationToken : "(null)", instanceName != NULL ? instanceName : "(null)");
    else if (eventModeUsed)
        snprintf(why, sizeof why, "fmi3InstantiateCoSimulation: eventModeUsed = true but this FMU has no event mode (hasEventMode = false)");
    else if (nRequiredIntermediateVariables > 0)
        snprintf(why, sizeof why, "fmi3InstantiateCoSimulation: intermediate variables requested but providesIntermediateUpdate = false");
    if (why[0] != '\0') {
        if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError", why);
        return NULL;
    }
    inst = (ModelInstance *)calloc(1, sizeof(ModelInstance));
    if (inst == NULL) return NULL;
    inst->name = (char *)calloc(strlen(instanceName) + 1, 1);
    if (inst->name == NULL) {
        free(inst);
        return NULL;
    }
    strcpy(inst->name, instanceName);
    inst->env = instanceEnvironment;
    inst->logger = logMessage;
    for (j = 0; j < LOG_NUMBER_OF_CATEGORIES; j++) inst->log_on[j] = loggingOn;
    set_start_values(&inst->s);
    inst->s.machine = ST_INSTANTIATED;
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateScheduledExecution: this FMU is Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (inst == NULL) return;
    free(inst->name);
    free(inst);
}

/* ---- initialisation, termination, reset -------------------------------------------------- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ModelInstance *inst = (ModelInstance *)instance;
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!entry(inst, "fmi3EnterInitializationMode", ST_INSTANTIATED)) return fmi3Error;
    if (!isfinite(startTime)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi3EnterInitializationMode: startTime = %g is not finite", startTime);
        return finish(inst, fmi3Error);
    }
    inst->s.start_time = startTime;
    inst->s.next_point = startTime;
    inst->s.machine = ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3ExitInitializationMode", ST_INIT)) return fmi3Error;
    if (model_check_parameters(inst, "fmi3ExitInitializationMode", NULL) >= fmi2Error) return finish(inst, fmi3Error);
    inst->s.machine = ST_STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3EnterEventMode", ST_ANY)) return fmi3Error;
    return refuse(inst, "fmi3EnterEventMode", "this FMU has no event mode (hasEventMode = false)");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3Terminate", ST_STEP | ST_STEP_DISCARDED)) return fmi3Error;
    inst->s.machine = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3Reset", ST_ANY)) return fmi3Error;
    set_start_values(&inst->s);
    inst->s.machine = ST_INSTANTIATED;
    fmu_log(inst, fmi2OK, LOG_EVENTS, "fmi3Reset: start values restored, internal states cleared");
    return fmi3OK;
}

/* ---- get and set ---------------------------------------------------------------------------- */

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
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: unknown value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = &MODEL_FMI3_VARIABLES[vr - 1];
    if (MODEL_VARIABLES[v->first].type != type) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: variable %s (value reference %u) is a %s", function, v->name, (unsigned)vr,
                type_name(MODEL_VARIABLES[v->first].type));
        return NULL;
    }
    return v;
}

/* The values of vr[0 .. nvr-1] in order, each variable's elements row-major; nValues must be their total. */
static fmi3Status get_values(ModelInstance *inst, const char *function, const fmi3ValueReference vr[], size_t nvr, VariableType type, void *values,
                             size_t nValues) {
    size_t i, j, n = 0;
    if (nvr > 0 && (vr == NULL || values == NULL)) return refuse(inst, function, "valueReferences or values is NULL");
    for (i = 0; i < nvr; i++) {
        const Fmi3Variable *v;
        if (type == VARIABLE_REAL && vr[i] == FMI3_TIME_VR) {
            if (n + 1 > nValues) break;
            ((fmi3Float64 *)values)[n++] = inst->s.next_point;
            continue;
        }
        v = variable(inst, function, vr[i], type);
        if (v == NULL) return finish(inst, fmi3Error);
        if (n + v->count > nValues) break;
        if (MODEL_VARIABLES[v->first].causality == CAUSALITY_OUTPUT) {
            const fmi3Status status = ensure_outputs(inst);
            if (status >= fmi3Error) return finish(inst, status);
        }
        for (j = 0; j < v->count; j++, n++) {
            const char *field = (const char *)&inst->s.data + MODEL_VARIABLES[v->first + j].offset;
            int k;
            if (type == VARIABLE_REAL) {
                memcpy((fmi3Float64 *)values + n, field, sizeof(double));
                continue;
            }
            memcpy(&k, field, sizeof(int));
            if (type == VARIABLE_INTEGER)
                ((fmi3Int32 *)values)[n] = (fmi3Int32)k;
            else
                ((fmi3Boolean *)values)[n] = k != 0;
        }
    }
    if (i < nvr || n != nValues) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: nValues = %u does not match the %u value references' number of elements", function,
                (unsigned)nValues, (unsigned)nvr);
        return finish(inst, fmi3Error);
    }
    return fmi3OK;
}

static int settable(ModelInstance *inst, const char *function, const Fmi3Variable *v) {
    const ModelVariable *first = &MODEL_VARIABLES[v->first];
    if (first->causality == CAUSALITY_OUTPUT) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: %s is an output and cannot be set", function, v->name);
        return 0;
    }
    if (first->causality == CAUSALITY_PARAMETER && !(inst->s.machine & (ST_INSTANTIATED | ST_INIT))) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "%s: %s is a fixed parameter and can only be set before fmi3ExitInitializationMode (state %s, t = %.16g)", function, v->name,
                machine_name(inst->s.machine), fmu_time(inst));
        return 0;
    }
    return 1;
}

static int in_range(ModelInstance *inst, const char *function, const ModelVariable *v, double value) {
    if (v->has_lower && (v->lower_strict ? !(value > v->lower) : !(value >= v->lower))) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: %s = %.16g must be %s %.16g", function, v->name, value, v->lower_strict ? ">" : ">=",
                v->lower);
        return 0;
    }
    if (v->has_upper && !(value <= v->upper)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: %s = %.16g must be <= %.16g", function, v->name, value, v->upper);
        return 0;
    }
    return 1;
}

/* Store one element (size bytes) in its field; a parameter the model's cross-parameter rules refuse keeps its old value. */
static int store(ModelInstance *inst, const char *function, const ModelVariable *v, const void *value, size_t size) {
    char *field = (char *)&inst->s.data + v->offset;
    char old[sizeof(double)];
    memcpy(old, field, size);
    memcpy(field, value, size);
    if (v->causality == CAUSALITY_PARAMETER && model_check_parameters(inst, function, v) >= fmi2Error) {
        memcpy(field, old, size);
        return 0;
    }
    /* between sample instants the outputs are held whatever the inputs do */
    if (v->causality == CAUSALITY_PARAMETER || inst->s.m == 0) inst->s.outputs_valid = 0;
    return 1;
}

static fmi3Status set_values(ModelInstance *inst, const char *function, const fmi3ValueReference vr[], size_t nvr, VariableType type,
                             const void *values, size_t nValues) {
    size_t i, j, n = 0, total = 0;
    if (!entry(inst, function, ST_SETTABLE)) return fmi3Error;
    if (nvr > 0 && (vr == NULL || values == NULL)) return refuse(inst, function, "valueReferences or values is NULL");
    for (i = 0; i < nvr; i++) { /* check the whole call before storing anything */
        const Fmi3Variable *v;
        if (type == VARIABLE_REAL && vr[i] == FMI3_TIME_VR) return refuse(inst, function, "time (value reference 0) is the independent variable and cannot be set");
        v = variable(inst, function, vr[i], type);
        if (v == NULL || !settable(inst, function, v)) return finish(inst, fmi3Error);
        total += v->count;
    }
    if (total != nValues) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: nValues = %u but the %u value references have %u elements", function, (unsigned)nValues,
                (unsigned)nvr, (unsigned)total);
        return finish(inst, fmi3Error);
    }
    for (i = 0; i < nvr; i++) {
        const Fmi3Variable *v = &MODEL_FMI3_VARIABLES[vr[i] - 1];
        for (j = 0; j < v->count; j++, n++) {
            const ModelVariable *e = &MODEL_VARIABLES[v->first + j];
            if (type == VARIABLE_REAL) {
                const double x = ((const fmi3Float64 *)values)[n];
                if (!isfinite(x)) {
                    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: %s = %g is not finite", function, e->name, x);
                    return finish(inst, fmi3Error);
                }
                if (!in_range(inst, function, e, x) || !store(inst, function, e, &x, sizeof(double))) return finish(inst, fmi3Error);
            } else if (type == VARIABLE_INTEGER) {
                const int k = (int)((const fmi3Int32 *)values)[n];
                if (!in_range(inst, function, e, (double)k) || !store(inst, function, e, &k, sizeof(int))) return finish(inst, fmi3Error);
            } else {
                const int b = ((const fmi3Boolean *)values)[n] ? 1 : 0;
                if (!store(inst, function, e, &b, sizeof(int))) return finish(inst, fmi3Error);
            }
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[], size_t nValues) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3GetFloat64", ST_INITIALISED)) return fmi3Error;
    return get_values(inst, "fmi3GetFloat64", vr, nvr, VARIABLE_REAL, values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3GetInt32", ST_INITIALISED)) return fmi3Error;
    return get_values(inst, "fmi3GetInt32", vr, nvr, VARIABLE_INTEGER, values, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[], size_t nValues) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3GetBoolean", ST_INITIALISED)) return fmi3Error;
    return get_values(inst, "fmi3GetBoolean", vr, nvr, VARIABLE_BOOLEAN, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t nValues) {
    return set_values((ModelInstance *)instance, "fmi3SetFloat64", vr, nvr, VARIABLE_REAL, values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[], size_t nValues) {
    return set_values((ModelInstance *)instance, "fmi3SetInt32", vr, nvr, VARIABLE_INTEGER, values, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[], size_t nValues) {
    return set_values((ModelInstance *)instance, "fmi3SetBoolean", vr, nvr, VARIABLE_BOOLEAN, values, nValues);
}

/* Types this FMU has no variables of: an empty call is fine, any value reference is unknown. */
static fmi3Status no_such_type(fmi3Instance instance, const char *function, size_t nvr, int allowed) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, function, allowed)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    return refuse(inst, function, "this FMU has no variables of that type");
}

#define NO_GETTER(NAME, TYPE)                                                                                                                  \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, TYPE values[], size_t nValues) {                         \
        (void)vr, (void)values, (void)nValues;                                                                                                 \
        return no_such_type(instance, #NAME, nvr, ST_INITIALISED);                                                                             \
    }
#define NO_SETTER(NAME, TYPE)                                                                                                                  \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const TYPE values[], size_t nValues) {                   \
        (void)vr, (void)values, (void)nValues;                                                                                                 \
        return no_such_type(instance, #NAME, nvr, ST_SETTABLE);                                                                                \
    }
NO_GETTER(fmi3GetFloat32, fmi3Float32)
NO_GETTER(fmi3GetInt8, fmi3Int8)
NO_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_GETTER(fmi3GetInt16, fmi3Int16)
NO_GETTER(fmi3GetUInt16, fmi3UInt16)
NO_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_GETTER(fmi3GetInt64, fmi3Int64)
NO_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_GETTER(fmi3GetString, fmi3String)
NO_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SETTER(fmi3SetInt8, fmi3Int8)
NO_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SETTER(fmi3SetInt16, fmi3Int16)
NO_SETTER(fmi3SetUInt16, fmi3UInt16)
NO_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SETTER(fmi3SetInt64, fmi3Int64)
NO_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SETTER(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(instance, "fmi3GetBinary", nvr, ST_INITIALISED);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[], const fmi3Binary values[],
                         size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(instance, "fmi3SetBinary", nvr, ST_SETTABLE);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr, (void)values;
    return no_such_type(instance, "fmi3GetClock", nvr, ST_INITIALISED);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)vr, (void)values;
    return no_such_type(instance, "fmi3SetClock", nvr, ST_SETTABLE);
}

/* ---- FMU state ------------------------------------------------------------------------------ */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3GetFMUState", ST_ANY)) return fmi3Error;
    if (FMUState == NULL) return refuse(inst, "fmi3GetFMUState", "FMUState is NULL");
    if (*FMUState == NULL) *FMUState = calloc(1, sizeof(InstanceState));
    if (*FMUState == NULL) return refuse(inst, "fmi3GetFMUState", "out of memory");
    memcpy(*FMUState, &inst->s, sizeof(InstanceState));
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3SetFMUState", ST_ANY)) return fmi3Error;
    if (FMUState == NULL) return refuse(inst, "fmi3SetFMUState", "FMUState is NULL");
    memcpy(&inst->s, FMUState, sizeof(InstanceState));
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3FreeFMUState", ST_ANY)) return fmi3Error;
    if (FMUState != NULL && *FMUState != NULL) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    ModelInstance *inst = (ModelInstance *)instance;
    (void)FMUState;
    if (!entry(inst, "fmi3SerializedFMUStateSize", ST_ANY)) return fmi3Error;
    if (size == NULL) return refuse(inst, "fmi3SerializedFMUStateSize", "size is NULL");
    *size = SERIAL_SIZE;
    return fmi3OK;
}

/* FNV-1a, 64 bit: detects changed bytes of the payload (not an authentication). */
static uint64_t checksum(const unsigned char *bytes, size_t n) {
    uint64_t h = 14695981039346656037ULL;
    size_t i;
    for (i = 0; i < n; i++) h = (h ^ bytes[i]) * 1099511628211ULL;
    return h;
}

/* Layout: magic (8), instantiation token (64, NUL padded), checksum of the payload (8), the InstanceState bytes (this binary only). */
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    ModelInstance *inst = (ModelInstance *)instance;
    char token[SERIAL_TOKEN_BYTES];
    uint64_t sum;
    if (!entry(inst, "fmi3SerializeFMUState", ST_ANY)) return fmi3Error;
    if (FMUState == NULL || serializedState == NULL || size < SERIAL_SIZE) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi3SerializeFMUState: need a state and a buffer of %u bytes, got %u bytes", (unsigned)SERIAL_SIZE,
                (unsigned)size);
        return finish(inst, fmi3Error);
    }
    memset(token, 0, sizeof token);
    strncpy(token, MODEL_GUID, sizeof token - 1);
    sum = checksum((const unsigned char *)FMUState, sizeof(InstanceState));
    memcpy(serializedState, SERIAL_MAGIC, 8);
    memcpy(serializedState + 8, token, SERIAL_TOKEN_BYTES);
    memcpy(serializedState + 8 + SERIAL_TOKEN_BYTES, &sum, 8);
    memcpy(serializedState + SERIAL_HEADER, FMUState, sizeof(InstanceState));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState) {
    ModelInstance *inst = (ModelInstance *)instance;
    InstanceState restored;
    uint64_t sum;
    if (!entry(inst, "fmi3DeserializeFMUState", ST_ANY)) return fmi3Error;
    if (serializedState == NULL || FMUState == NULL || size != SERIAL_SIZE || memcmp(serializedState, SERIAL_MAGIC, 8) != 0 ||
        strncmp((const char *)serializedState + 8, MODEL_GUID, SERIAL_TOKEN_BYTES) != 0) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "fmi3DeserializeFMUState: not a state of this FMU (expected %u bytes starting with %s and instantiation token %s, got %u bytes)",
                (unsigned)SERIAL_SIZE, SERIAL_MAGIC, MODEL_GUID, (unsigned)size);
        return finish(inst, fmi3Error);
    }
    memcpy(&sum, serializedState + 8 + SERIAL_TOKEN_BYTES, 8);
    memcpy(&restored, serializedState + SERIAL_HEADER, sizeof restored);
    if (checksum((const unsigned char *)&restored, sizeof restored) != sum)
        return refuse(inst, "fmi3DeserializeFMUState", "corrupt state: the checksum of its payload does not match");
    if (!(restored.machine == ST_INSTANTIATED || restored.machine == ST_INIT || restored.machine == ST_STEP || restored.machine == ST_STEP_DISCARDED ||
          restored.machine == ST_TERMINATED || restored.machine == ST_ERROR) ||
        restored.n_sub < 1 || restored.n_sub > MAX_SUBDIVISION || restored.m < 0 || restored.m >= restored.n_sub || restored.k < 0 ||
        !isfinite(restored.start_time) || !isfinite(restored.next_point)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi3DeserializeFMUState: corrupt state (machine %d, k = %lld, step %d / %d)", restored.machine,
                restored.k, restored.m, restored.n_sub);
        return finish(inst, fmi3Error);
    }
    if (*FMUState == NULL) *FMUState = calloc(1, sizeof(InstanceState));
    if (*FMUState == NULL) return refuse(inst, "fmi3DeserializeFMUState", "out of memory");
    memcpy(*FMUState, &restored, sizeof restored);
    return fmi3OK;
}

/* ---- what this FMU does not provide ------------------------------------------------------------ */

static fmi3Status not_provided(fmi3Instance instance, const char *function, const char *why) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, function, ST_ANY)) return fmi3Error;
    return refuse(inst, function, why);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies", "not provided (providesPerElementDependencies = false)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies", "not provided (providesPerElementDependencies = false)");
}

#define DERIVATIVE_ARGS                                                                                                                        \
    fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,          \
        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity
#define UNUSED_DERIVATIVE_ARGS (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity, (void)nSensitivity

fmi3Status fmi3GetDirectionalDerivative(DERIVATIVE_ARGS) {
    UNUSED_DERIVATIVE_ARGS;
    return not_provided(instance, "fmi3GetDirectionalDerivative", "not provided (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(DERIVATIVE_ARGS) {
    UNUSED_DERIVATIVE_ARGS;
    return not_provided(instance, "fmi3GetAdjointDerivative", "not provided (providesAdjointDerivatives = false)");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

#define NO_CLOCKS "this FMU has no clocks"
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return not_provided(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    return not_provided(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return not_provided(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

#define NO_EVENT_MODE "this FMU has no event mode (hasEventMode = false)"
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return not_provided(instance, "fmi3EvaluateDiscreteStates", NO_EVENT_MODE); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined, (void)nextEventTime;
    return not_provided(instance, "fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return not_provided(instance, "fmi3EnterStepMode", NO_EVENT_MODE); }

#define CS_ONLY "this FMU is Co-Simulation only"
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { return not_provided(instance, "fmi3EnterContinuousTimeMode", CS_ONLY); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return not_provided(instance, "fmi3CompletedIntegratorStep", CS_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return not_provided(instance, "fmi3SetTime", CS_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3SetContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStateDerivatives", CS_ONLY);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    return not_provided(instance, "fmi3GetEventIndicators", CS_ONLY);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNominalsOfContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3GetNumberOfEventIndicators", ST_ANY)) return fmi3Error;
    if (nEventIndicators == NULL) return refuse(inst, "fmi3GetNumberOfEventIndicators", "nEventIndicators is NULL");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    ModelInstance *inst = (ModelInstance *)instance;
    if (!entry(inst, "fmi3GetNumberOfContinuousStates", ST_ANY)) return fmi3Error;
    if (nContinuousStates == NULL) return refuse(inst, "fmi3GetNumberOfContinuousStates", "nContinuousStates is NULL");
    *nContinuousStates = 0;
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return not_provided(instance, "fmi3ActivateModelPartition", "this FMU is Co-Simulation only");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    ModelInstance *inst = (ModelInstance *)instance;
    (void)vr, (void)orders, (void)values, (void)nValues;
    if (!entry(inst, "fmi3GetOutputDerivatives", ST_INITIALISED)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    return refuse(inst, "fmi3GetOutputDerivatives", "not provided (maxOutputDerivativeOrder = 0)");
}

/* ---- co-simulation --------------------------------------------------------------------------- */

/* min(4 ulp(max(|t|, H)), 1e-6 T): how far a communication point or step size may be from the grid. */
static double grid_tolerance(double t, double H, double T) {
    const double x = fmax(fabs(t), fabs(H));
    return fmin(GRID_ULPS * (nextafter(x, INFINITY) - x), GRID_MAX_REL * T);
}

/* Classify H as n T (*multiple = n >= 1) or T / n (*fraction = n >= 2) within tol; 0 if neither (or beyond the caps). */
static int classify_step(double H, double T, double tol, long long *multiple, int *fraction) {
    *multiple = 0;
    *fraction = 0;
    if (!(H > 0.0) || !isfinite(H)) return 0;
    if (H >= T - tol) {
        const double n = floor(H / T + 0.5);
        if (n < 1.0 || n > (double)MAX_PERIODS_PER_STEP || fabs(H - n * T) > tol) return 0;
        *multiple = (long long)n;
    } else {
        const double n = floor(T / H + 0.5);
        if (n < 2.0 || n > MAX_SUBDIVISION || fabs(H - T / n) > tol) return 0;
        *fraction = (int)n;
    }
    return 1;
}

static fmi3Status discard(ModelInstance *inst, fmi3Float64 *lastSuccessfulTime) {
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = inst->s.next_point;
    inst->s.machine = ST_STEP_DISCARDED;
    return fmi3Discard;
}

static fmi3Status run_period(ModelInstance *inst) {
    const fmi3Status status = ensure_outputs(inst);
    if (status >= fmi3Error) return status;
    return (fmi3Status)model_advance(inst);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    ModelInstance *inst = (ModelInstance *)instance;
    InstanceState *s;
    double T, tol, H = communicationStepSize;
    long long multiple, i;
    int fraction;
    fmi3Status status = fmi3OK, period_status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!entry(inst, "fmi3DoStep", ST_STEP)) return fmi3Error;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = false;
    if (terminateSimulation != NULL) *terminateSimulation = false;
    if (earlyReturn != NULL) *earlyReturn = false;
    s = &inst->s;
    T = model_sample_period(&s->data);
    tol = grid_tolerance(currentCommunicationPoint, H, T);
    if (!(fabs(currentCommunicationPoint - s->next_point) <= tol)) {
        fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                "fmi3DoStep: expected currentCommunicationPoint = %.17g (the previous point plus the previous step, within %.3g s) but was %.17g",
                s->next_point, tol, currentCommunicationPoint);
        return discard(inst, lastSuccessfulTime);
    }
    if (!classify_step(H, T, tol, &multiple, &fraction) || (s->m != 0 && fraction != s->n_sub)) {
        if (s->m != 0)
            fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                    "fmi3DoStep: at t = %.17g (between sample instants) expected communicationStepSize = %.17g (T / %d) until the next sample "
                    "instant but was %.17g",
                    currentCommunicationPoint, T / s->n_sub, s->n_sub, H);
        else
            fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                    "fmi3DoStep: communicationStepSize = %.17g is off the sample grid: expected N T (N <= %lld) or T / N (N <= %d) with T = %.17g, "
                    "within %.3g s at t = %.17g",
                    H, MAX_PERIODS_PER_STEP, MAX_SUBDIVISION, T, tol, currentCommunicationPoint);
        return discard(inst, lastSuccessfulTime);
    }
    if (fraction > 0) {
        if (s->m == 0) {
            status = run_period(inst);
            if (status >= fmi3Error) return finish(inst, status);
            s->n_sub = fraction;
        }
        s->m += 1;
        if (s->m == s->n_sub) {
            s->m = 0;
            s->n_sub = 1;
            s->k += 1;
            s->outputs_valid = 0;
        }
    } else {
        if (multiple > 1 && !s->multi_step_warned) {
            fmu_log(inst, fmi2Warning, LOG_STATUS_WARNING,
                    "fmi3DoStep: communicationStepSize = %.17g is %lld sample periods: the controller runs %lld samples on inputs held over the step",
                    H, multiple, multiple);
            s->multi_step_warned = 1;
            status = fmi3Warning;
        }
        for (i = 0; i < multiple; i++) {
            period_status = run_period(inst);
            if (period_status >= fmi3Error) return finish(inst, period_status);
            if (period_status > status) status = period_status;
            s->k += 1;
            s->outputs_valid = 0;
        }
    }
    s->next_point = currentCommunicationPoint + H;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = s->next_point;
    return status;
}
