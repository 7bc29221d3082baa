/*
 * Generic FMI 2.0 Co-Simulation glue for a sampled-data model; see fmi2_glue.h.
 *
 * Timing (fmu/CONTROLLER.md, "Timing"): the model samples at t_k = t_start + k T. The sample
 * clock is an integer count, t = t_start + (k + m / n_sub) T, and never reads the master's
 * time, so nothing drifts. The master's time is only checked, with a tolerance of GRID_ULPS
 * units in the last place of max(|t|, H) (what rounding in a master's time arithmetic can
 * explain, whatever |t| is): currentCommunicationPoint must be the previous point plus the
 * previous step (a chained check, as masters that accumulate t += H produce), and the step
 * must be N T (1 <= N <= MAX_PERIODS_PER_STEP) or T / N (2 <= N <= MAX_SUBDIVISION). A step
 * H = N T runs N samples on the held inputs; a step H = T / N holds the outputs until the next
 * sample instant (the period's sample and state update are done when the step leaves t_k).
 * A communication point or step size off that grid returns fmi2Discard and, as FMI 2.0
 * prescribes, leaves the instance in stepFailed: fmi2SetFMUstate (a state saved before the
 * step) or fmi2Reset continue from there. fmi2Error leaves it in the error state, where
 * fmi2GetReal returns the outputs of the last good sample with fmi2Warning.
 * Every entry point checks the FMI state machine first.
 */
#include "fmi2_glue.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#define GRID_ULPS 4.0                  /* tolerance of the time grid, in ulp of max(|t|, H) */
#define MAX_SUBDIVISION 1000000        /* smallest step T / MAX_SUBDIVISION */
#define MAX_PERIODS_PER_STEP 1000000LL /* largest step MAX_PERIODS_PER_STEP T (bounds one doStep's work) */

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5
};
#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define ST_INITIALISED (ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define ST_SETTABLE (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)

/* Everything an FMU state snapshot holds. */
typedef struct {
    int machine;
    double start_time;     /* [s] */
    long long k;           /* sample periods completed since start_time */
    int m, n_sub;          /* position m / n_sub inside the current period (steps T / n_sub) */
    int outputs_valid;     /* outputs belong to the inputs at the current sample instant */
    int multi_step_warned; /* the H = N T warning is logged once */
    double last_point;     /* [s] the master's previous communication point (start time before the first step) */
    double last_step;      /* [s] the master's previous step size (0 before the first step) */
    int have_good_sample;  /* a sample succeeded: the outputs are its outputs */
    double good_time;      /* [s] instant of the last good sample */
    ModelData data;
} InstanceState;

struct ModelInstance {
    char *name;
    fmi2CallbackFunctions cb;
    int log_on[LOG_NUMBER_OF_CATEGORIES];
    InstanceState s;
};

#define SERIAL_MAGIC "FMI2GLU2"
#define SERIAL_GUID_BYTES 64
#define SERIAL_HEADER (8 + SERIAL_GUID_BYTES)
#define SERIAL_SIZE (SERIAL_HEADER + sizeof(InstanceState) + 4) /* header, payload, CRC-32 */

/* ---- logging and state machine ----------------------------------------------------- */

void fmu_log(const ModelInstance *inst, fmi2Status status, LogCategory category, const char *fmt, ...) {
    char message[2048];
    va_list args;
    if (inst == NULL || inst->cb.logger == NULL) return;
    if (status < fmi2Discard && !inst->log_on[category] && !inst->log_on[LOG_ALL]) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, MODEL_LOG_CATEGORIES[category], "%s", message);
}

ModelData *fmu_data(ModelInstance *inst) { return &inst->s.data; }

double fmu_time(const ModelInstance *inst) {
    const InstanceState *s = &inst->s;
    return s->start_time + ((double)s->k + (double)s->m / (double)s->n_sub) * model_sample_period(&s->data);
}

static const char *machine_name(int machine) {
    switch (machine) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initializationMode";
    case ST_STEP_COMPLETE: return "stepComplete";
    case ST_STEP_FAILED: return "stepFailed";
    case ST_TERMINATED: return "terminated";
    default: return "error";
    }
}

/* Entry check: a valid instance in one of the allowed states. */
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

/* The FMI consequence of a returned status: fmi2Error leaves the instance in the error state. */
static fmi2Status finish(ModelInstance *inst, fmi2Status status) {
    if (status >= fmi2Error) inst->s.machine = ST_ERROR;
    return status;
}

static void set_start_values(InstanceState *s) {
    size_t i;
    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {
        const ModelVariable *v = &MODEL_VARIABLES[i];
        char *field = (char *)&s->data + v->offset;
        if (v->type == VARIABLE_REAL) {
            memcpy(field, &v->start, sizeof(double));
        } else if (v->type == VARIABLE_INTEGER) {
            const int n = (int)v->start;
            memcpy(field, &n, sizeof(int));
        } else {
            const int b = v->start != 0.0;
            memcpy(field, &b, sizeof(int));
        }
    }
    model_reset_states(&s->data);
    s->start_time = 0.0;
    s->k = 0;
    s->m = 0;
    s->n_sub = 1;
    s->outputs_valid = 0;
    s->multi_step_warned = 0;
    s->last_point = 0.0;
    s->last_step = 0.0;
    s->have_good_sample = 0;
    s->good_time = 0.0;
}

/* Sample at the current instant if the inputs changed since the last sample. On fmi2Error the
 * model left the outputs of the last good sample in place. */
static fmi2Status ensure_outputs(ModelInstance *inst) {
    fmi2Status status;
    if (inst->s.outputs_valid || inst->s.m != 0 || !(inst->s.machine & (ST_INIT | ST_STEP_COMPLETE))) return fmi2OK;
    status = model_sample(inst);
    if (status <= fmi2Warning) {
        inst->s.outputs_valid = 1;
        inst->s.have_good_sample = 1;
        inst->s.good_time = fmu_time(inst);
    }
    return status;
}

/* ---- inquiry, logging, creation ------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    ModelInstance *inst = (ModelInstance *)c;
    size_t i;
    int j;
    if (!entry(inst, "fmi2SetDebugLogging", ST_ANY)) return fmi2Error;
    if (nCategories == 0) {
        for (j = 0; j < LOG_NUMBER_OF_CATEGORIES; j++) inst->log_on[j] = loggingOn != fmi2False;
        return fmi2OK;
    }
    for (i = 0; i < nCategories; i++) {
        int found = -1;
        for (j = 0; j < LOG_NUMBER_OF_CATEGORIES && categories != NULL && categories[i] != NULL; j++) {
            if (strcmp(categories[i], MODEL_LOG_CATEGORIES[j]) == 0) found = j;
        }
        if (found < 0) {
            fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SetDebugLogging: unknown log category \"%s\" (see <LogCategories> in modelDescription.xml)",
                    (categories != NULL && categories[i] != NULL) ? categories[i] : "(null)");
            return finish(inst, fmi2Error);
        }
        inst->log_on[found] = loggingOn != fmi2False;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    ModelInstance *inst;
    const int named = instanceName != NULL && instanceName[0] != '\0';
    const char *name = named ? instanceName : "?";
    int j;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "fmi2Instantiate: the callbacks allocateMemory and freeMemory are required");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0 || !named) {
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "fmi2Instantiate: expected fmuType = fmi2CoSimulation, fmuGUID = %s and a non-empty instanceName "
                              "but got fmuType = %d, fmuGUID = %s, instanceName = \"%s\"",
                              MODEL_GUID, (int)fmuType, fmuGUID != NULL ? fmuGUID : "(null)", instanceName != NULL ? instanceName : "(null)");
        return NULL;
    }
    inst = (ModelInstance *)functions->allocateMemory(1, sizeof(ModelInstance));
    if (inst == NULL) return NULL;
    inst->name = (char *)functions->allocateMemory(strlen(name) + 1, 1);
    if (inst->name == NULL) {
        functions->freeMemory(inst);
        return NULL;
    }
    strcpy(inst->name, name);
    inst->cb = *functions;
    for (j = 0; j < LOG_NUMBER_OF_CATEGORIES; j++) inst->log_on[j] = loggingOn != fmi2False;
    set_start_values(&inst->s);
    inst->s.machine = ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    ModelInstance *inst = (ModelInstance *)c;
    if (inst == NULL) return;
    inst->cb.freeMemory(inst->name);
    inst->cb.freeMemory(inst);
}

/* ---- initialisation, termination, reset ---------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!entry(inst, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SetupExperiment: startTime = %g is not finite", startTime);
        return finish(inst, fmi2Error);
    }
    inst->s.start_time = startTime;
    inst->s.last_point = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2EnterInitializationMode", ST_INSTANTIATED)) return fmi2Error;
    inst->s.machine = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    if (model_check_parameters(inst, "fmi2ExitInitializationMode", NULL) >= fmi2Error) return finish(inst, fmi2Error);
    inst->s.machine = ST_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2Terminate", ST_STEP_COMPLETE | ST_STEP_FAILED)) return fmi2Error;
    inst->s.machine = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2Reset", ST_ANY)) return fmi2Error;
    set_start_values(&inst->s);
    inst->s.machine = ST_INSTANTIATED;
    fmu_log(inst, fmi2OK, LOG_EVENTS, "fmi2Reset: start values restored, internal states cleared");
    return fmi2OK;
}

/* ---- get and set ----------------------------------------------------------------------- */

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
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: unknown value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = &MODEL_VARIABLES[vr];
    if (v->type != type) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: variable %s (value reference %u) is a %s", function, v->name, (unsigned)vr,
                type_name(v->type));
        return NULL;
    }
    return v;
}

/* FMI rules for setting v now: inputs while stepping, parameters (fixed) only before initialisation ends. */
static int settable(ModelInstance *inst, const char *function, const ModelVariable *v) {
    if (v->causality == CAUSALITY_OUTPUT) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: %s is an output and cannot be set", function, v->name);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && !(inst->s.machine & (ST_INSTANTIATED | ST_INIT))) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "%s: %s is a fixed parameter and can only be set before fmi2ExitInitializationMode (state %s, t = %.16g)", function,
                v->name, machine_name(inst->s.machine), fmu_time(inst));
        return 0;
    }
    return 1;
}

static void mark_changed(ModelInstance *inst, const ModelVariable *v) {
    /* between sample instants the outputs are held whatever the inputs do */
    if (v->causality == CAUSALITY_PARAMETER || inst->s.m == 0) inst->s.outputs_valid = 0;
}

/* v's own range: lower (strict or not) and upper bound; else log and 0. */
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

/* Store size bytes of value in v's field; for a parameter check the model's cross-parameter rules
 * and restore the old value if they refuse it. */
static int store(ModelInstance *inst, const char *function, const ModelVariable *v, const void *value, size_t size) {
    char *field = (char *)&inst->s.data + v->offset;
    char old[sizeof(double)];
    memcpy(old, field, size);
    memcpy(field, value, size);
    if (v->causality == CAUSALITY_PARAMETER && model_check_parameters(inst, function, v) >= fmi2Error) {
        memcpy(field, old, size);
        return 0;
    }
    mark_changed(inst, v);
    return 1;
}

static fmi2Status get_values(ModelInstance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr, VariableType type,
                             fmi2Real *reals, fmi2Boolean *booleans, fmi2Integer *integers) {
    size_t i;
    fmi2Status result = fmi2OK;
    if (nvr > 0 && vr == NULL) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: vr is NULL", function);
        return finish(inst, fmi2Error);
    }
    for (i = 0; i < nvr; i++) {
        const ModelVariable *v = variable(inst, function, vr[i], type);
        const char *field;
        if (v == NULL) return finish(inst, fmi2Error);
        if (v->causality == CAUSALITY_OUTPUT && inst->s.machine == ST_ERROR) {
            if (result == fmi2OK) {
                if (inst->s.have_good_sample)
                    fmu_log(inst, fmi2Warning, LOG_STATUS_WARNING,
                            "%s: the instance is in the error state: outputs are those of the last good sample (t = %.16g)", function,
                            inst->s.good_time);
                else
                    fmu_log(inst, fmi2Warning, LOG_STATUS_WARNING,
                            "%s: the instance is in the error state and no sample succeeded: outputs are 0", function);
            }
            result = fmi2Warning;
        } else if (v->causality == CAUSALITY_OUTPUT) {
            const fmi2Status status = ensure_outputs(inst);
            if (status >= fmi2Error) return finish(inst, status);
        }
        field = (const char *)&inst->s.data + v->offset;
        if (type == VARIABLE_REAL) {
            memcpy(&reals[i], field, sizeof(double));
        } else if (type == VARIABLE_INTEGER) {
            int n;
            memcpy(&n, field, sizeof(int));
            integers[i] = n;
        } else {
            int b;
            memcpy(&b, field, sizeof(int));
            booleans[i] = b ? fmi2True : fmi2False;
        }
    }
    return result;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2GetReal", ST_INITIALISED)) return fmi2Error;
    return get_values(inst, "fmi2GetReal", vr, nvr, VARIABLE_REAL, value, NULL, NULL);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2GetBoolean", ST_INITIALISED)) return fmi2Error;
    return get_values(inst, "fmi2GetBoolean", vr, nvr, VARIABLE_BOOLEAN, NULL, value, NULL);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    size_t i;
    if (!entry(inst, "fmi2SetReal", ST_SETTABLE)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        const ModelVariable *v = variable(inst, "fmi2SetReal", vr[i], VARIABLE_REAL);
        if (v == NULL || !settable(inst, "fmi2SetReal", v)) return finish(inst, fmi2Error);
        if (!isfinite(value[i])) {
            fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SetReal: %s = %g is not finite", v->name, value[i]);
            return finish(inst, fmi2Error);
        }
        if (!in_range(inst, "fmi2SetReal", v, value[i]) || !store(inst, "fmi2SetReal", v, &value[i], sizeof(double)))
            return finish(inst, fmi2Error);
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    size_t i;
    if (!entry(inst, "fmi2SetBoolean", ST_SETTABLE)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        const ModelVariable *v = variable(inst, "fmi2SetBoolean", vr[i], VARIABLE_BOOLEAN);
        int b;
        if (v == NULL || !settable(inst, "fmi2SetBoolean", v)) return finish(inst, fmi2Error);
        b = value[i] != fmi2False;
        if (!store(inst, "fmi2SetBoolean", v, &b, sizeof(int))) return finish(inst, fmi2Error);
    }
    return fmi2OK;
}

static fmi2Status no_such_type(fmi2Component c, const char *function, size_t nvr, int allowed) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, function, allowed)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: this FMU has no variables of that type", function);
    return finish(inst, fmi2Error);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2GetInteger", ST_INITIALISED)) return fmi2Error;
    return get_values(inst, "fmi2GetInteger", vr, nvr, VARIABLE_INTEGER, NULL, NULL, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2GetString", nvr, ST_INITIALISED);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    size_t i;
    if (!entry(inst, "fmi2SetInteger", ST_SETTABLE)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        const ModelVariable *v = variable(inst, "fmi2SetInteger", vr[i], VARIABLE_INTEGER);
        int n;
        if (v == NULL || !settable(inst, "fmi2SetInteger", v)) return finish(inst, fmi2Error);
        n = (int)value[i];
        if (!in_range(inst, "fmi2SetInteger", v, (double)n) || !store(inst, "fmi2SetInteger", v, &n, sizeof(int)))
            return finish(inst, fmi2Error);
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2SetString", nvr, ST_SETTABLE);
}

/* ---- FMU state --------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2GetFMUstate", ST_ANY)) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2GetFMUstate: FMUstate is NULL");
        return finish(inst, fmi2Error);
    }
    if (*FMUstate == NULL) *FMUstate = inst->cb.allocateMemory(1, sizeof(InstanceState));
    if (*FMUstate == NULL) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2GetFMUstate: out of memory");
        return finish(inst, fmi2Error);
    }
    memcpy(*FMUstate, &inst->s, sizeof(InstanceState));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2SetFMUstate", ST_ANY)) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SetFMUstate: FMUstate is NULL");
        return finish(inst, fmi2Error);
    }
    memcpy(&inst->s, FMUstate, sizeof(InstanceState));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2FreeFMUstate", ST_ANY)) return fmi2Error;
    if (FMUstate != NULL && *FMUstate != NULL) {
        inst->cb.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)FMUstate;
    if (!entry(inst, "fmi2SerializedFMUstateSize", ST_ANY)) return fmi2Error;
    if (size == NULL) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SerializedFMUstateSize: size is NULL");
        return finish(inst, fmi2Error);
    }
    *size = SERIAL_SIZE;
    return fmi2OK;
}

/* CRC-32 (IEEE 802.3, the polynomial of zlib's crc32) of n bytes: detects every change of up to 4 bytes in a row. */
static unsigned long crc32_of(const unsigned char *bytes, size_t n) {
    unsigned long crc = 0xFFFFFFFFUL;
    size_t i;
    int bit;
    for (i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (bit = 0; bit < 8; bit++) crc = (crc >> 1) ^ (0xEDB88320UL & (0UL - (crc & 1UL)));
    }
    return crc ^ 0xFFFFFFFFUL;
}

static int is_flag(int x) { return x == 0 || x == 1; }

/* Every field of a restored state within what the glue and the model can produce; else log and 0. */
static int state_is_valid(ModelInstance *inst, const char *function, const InstanceState *r) {
    const int machine_ok = r->machine == ST_INSTANTIATED || r->machine == ST_INIT || r->machine == ST_STEP_COMPLETE ||
                           r->machine == ST_STEP_FAILED || r->machine == ST_TERMINATED || r->machine == ST_ERROR;
    size_t i;
    if (!machine_ok) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: corrupt state: machine = %d is not an FMI state", function, r->machine);
        return 0;
    }
    if (!isfinite(r->start_time) || !isfinite(r->last_point) || !(r->last_step >= 0.0 && isfinite(r->last_step)) || !isfinite(r->good_time)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "%s: corrupt state: start_time = %.16g, last_point = %.16g, last_step = %.16g, good_time = %.16g must be finite (last_step >= 0)",
                function, r->start_time, r->last_point, r->last_step, r->good_time);
        return 0;
    }
    if (r->k < 0 || r->n_sub < 1 || r->n_sub > MAX_SUBDIVISION || r->m < 0 || r->m >= r->n_sub || (r->m == 0) != (r->n_sub == 1)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: corrupt state: sample clock k = %lld, step %d / %d", function, r->k, r->m, r->n_sub);
        return 0;
    }
    if (!is_flag(r->outputs_valid) || !is_flag(r->multi_step_warned) || !is_flag(r->have_good_sample)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: corrupt state: flags outputs_valid = %d, multi_step_warned = %d, have_good_sample = %d",
                function, r->outputs_valid, r->multi_step_warned, r->have_good_sample);
        return 0;
    }
    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {
        const ModelVariable *v = &MODEL_VARIABLES[i];
        const char *field = (const char *)&r->data + v->offset;
        if (v->type == VARIABLE_REAL) {
            double x;
            memcpy(&x, field, sizeof x);
            if (!isfinite(x)) {
                fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: corrupt state: %s = %g is not finite", function, v->name, x);
                return 0;
            }
            if (v->causality == CAUSALITY_PARAMETER && !in_range(inst, function, v, x)) return 0;
        } else {
            int n;
            memcpy(&n, field, sizeof n);
            if (v->type == VARIABLE_BOOLEAN && !is_flag(n)) {
                fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s: corrupt state: Boolean %s = %d is neither 0 nor 1", function, v->name, n);
                return 0;
            }
            if (v->type == VARIABLE_INTEGER && !in_range(inst, function, v, (double)n)) return 0;
        }
    }
    return model_check_state(inst, function, &r->data) < fmi2Error;
}

/* Layout: magic (8), GUID (64, NUL padded), the InstanceState bytes (this binary only), CRC-32 of all before it (4, little endian). */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ModelInstance *inst = (ModelInstance *)c;
    unsigned char *out = (unsigned char *)serializedState;
    char guid[SERIAL_GUID_BYTES];
    unsigned long crc;
    int j;
    if (!entry(inst, "fmi2SerializeFMUstate", ST_ANY)) return fmi2Error;
    if (FMUstate == NULL || serializedState == NULL || size < SERIAL_SIZE) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SerializeFMUstate: need a state and a buffer of %u bytes, got %u bytes",
                (unsigned)SERIAL_SIZE, (unsigned)size);
        return finish(inst, fmi2Error);
    }
    memset(guid, 0, sizeof guid);
    strncpy(guid, MODEL_GUID, sizeof guid - 1);
    memcpy(out, SERIAL_MAGIC, 8);
    memcpy(out + 8, guid, SERIAL_GUID_BYTES);
    memcpy(out + SERIAL_HEADER, FMUstate, sizeof(InstanceState));
    crc = crc32_of(out, SERIAL_SIZE - 4);
    for (j = 0; j < 4; j++) out[SERIAL_SIZE - 4 + j] = (unsigned char)((crc >> (8 * j)) & 0xFFUL);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    ModelInstance *inst = (ModelInstance *)c;
    const unsigned char *in = (const unsigned char *)serializedState;
    InstanceState restored;
    unsigned long stored = 0, computed;
    int j;
    if (!entry(inst, "fmi2DeSerializeFMUstate", ST_ANY)) return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL || size != SERIAL_SIZE || memcmp(serializedState, SERIAL_MAGIC, 8) != 0 ||
        strncmp(serializedState + 8, MODEL_GUID, SERIAL_GUID_BYTES) != 0) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "fmi2DeSerializeFMUstate: not a state of this FMU (expected %u bytes starting with %s and GUID %s, got %u bytes)",
                (unsigned)SERIAL_SIZE, SERIAL_MAGIC, MODEL_GUID, (unsigned)size);
        return finish(inst, fmi2Error);
    }
    for (j = 0; j < 4; j++) stored |= (unsigned long)in[SERIAL_SIZE - 4 + j] << (8 * j);
    computed = crc32_of(in, SERIAL_SIZE - 4);
    if (stored != computed) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "fmi2DeSerializeFMUstate: checksum mismatch (stored CRC-32 0x%08lx, computed 0x%08lx): the bytes were changed after "
                "fmi2SerializeFMUstate",
                stored, computed);
        return finish(inst, fmi2Error);
    }
    memcpy(&restored, in + SERIAL_HEADER, sizeof restored);
    if (!state_is_valid(inst, "fmi2DeSerializeFMUstate", &restored)) return finish(inst, fmi2Error);
    if (*FMUstate == NULL) *FMUstate = inst->cb.allocateMemory(1, sizeof(InstanceState));
    if (*FMUstate == NULL) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2DeSerializeFMUstate: out of memory");
        return finish(inst, fmi2Error);
    }
    memcpy(*FMUstate, &restored, sizeof restored);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (!entry(inst, "fmi2GetDirectionalDerivative", ST_INITIALISED)) return fmi2Error;
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)");
    return finish(inst, fmi2Error);
}

/* ---- co-simulation -------------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)vr;
    (void)order;
    (void)value;
    if (!entry(inst, "fmi2SetRealInputDerivatives", ST_SETTABLE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2SetRealInputDerivatives: inputs are sampled, not interpolated (canInterpolateInputs = false)");
    return finish(inst, fmi2Error);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)vr;
    (void)order;
    (void)value;
    if (!entry(inst, "fmi2GetRealOutputDerivatives", ST_INITIALISED)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)");
    return finish(inst, fmi2Error);
}

/* [s] GRID_ULPS units in the last place of max(|t|, H): what rounding in a master's time arithmetic can explain. */
static double grid_tolerance(double t, double H) {
    const double x = fmax(fabs(t), fabs(H));
    return GRID_ULPS * (nextafter(x, INFINITY) - x);
}

typedef enum { STEP_ON_GRID, STEP_OFF_GRID, STEP_TOO_LONG } StepKind;

/* Classify H as n T (*multiple = n >= 1) or T / n (*fraction = n >= 2), each within tol. */
static StepKind classify_step(double H, double T, double tol, long long *multiple, int *fraction) {
    *multiple = 0;
    *fraction = 0;
    if (!(H > 0.0) || !isfinite(H)) return STEP_OFF_GRID;
    if (H >= T - tol) {
        const double n = floor(H / T + 0.5);
        if (n > (double)MAX_PERIODS_PER_STEP) return STEP_TOO_LONG;
        if (n < 1.0 || fabs(H - n * T) > tol) return STEP_OFF_GRID;
        *multiple = (long long)n;
    } else {
        const double n = floor(T / H + 0.5);
        if (n < 2.0 || n > MAX_SUBDIVISION || fabs(H - T / n) > tol) return STEP_OFF_GRID;
        *fraction = (int)n;
    }
    return STEP_ON_GRID;
}

static fmi2Status discard(ModelInstance *inst) {
    inst->s.machine = ST_STEP_FAILED;
    return fmi2Discard;
}

/* One sample period from the current sample instant: sample (if not done), advance. */
static fmi2Status run_period(ModelInstance *inst) {
    fmi2Status status = ensure_outputs(inst);
    if (status >= fmi2Error) return status;
    return model_advance(inst);
}

/* fmi2Discard (logged) unless currentCommunicationPoint and communicationStepSize are on the grid; see the file comment. */
static fmi2Status check_grid(ModelInstance *inst, double t, double H, double T, long long *multiple, int *fraction) {
    const InstanceState *s = &inst->s;
    const double expected = s->last_point + s->last_step;
    const double point_tol = grid_tolerance(t, fmax(s->last_step, H)), step_tol = grid_tolerance(t, H);
    StepKind kind;
    if (!(fabs(t - expected) <= point_tol)) {
        fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                "fmi2DoStep: Expected currentCommunicationPoint = %.16g (the previous point %.16g plus the previous step %.16g, within "
                "%.3g s) but was %.16g",
                expected, s->last_point, s->last_step, point_tol, t);
        return fmi2Discard;
    }
    kind = classify_step(H, T, step_tol, multiple, fraction);
    if (kind == STEP_TOO_LONG) {
        fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                "fmi2DoStep: communicationStepSize = %.16g covers %.16g sample periods T = %.16g s; one doStep covers at most %lld",
                H, floor(H / T + 0.5), T, MAX_PERIODS_PER_STEP);
        return fmi2Discard;
    }
    if (kind == STEP_OFF_GRID || (s->m != 0 && *fraction != s->n_sub)) {
        if (s->m != 0)
            fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                    "fmi2DoStep: at t = %.16g (between sample instants) expected communicationStepSize = %.16g (T / %d) until the next "
                    "sample instant but was %.16g",
                    t, T / s->n_sub, s->n_sub, H);
        else
            fmu_log(inst, fmi2Discard, LOG_STATUS_DISCARD,
                    "fmi2DoStep: communicationStepSize = %.16g is off the sample grid: expected N T or T / N with T = %.16g, within %.3g s "
                    "(%g ulp of max(|t|, H) at t = %.16g)",
                    H, T, step_tol, GRID_ULPS, t);
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ModelInstance *inst = (ModelInstance *)c;
    InstanceState *s;
    double T;
    long long multiple, i;
    int fraction;
    fmi2Status status = fmi2OK, period_status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!entry(inst, "fmi2DoStep", ST_STEP_COMPLETE)) return fmi2Error;
    s = &inst->s;
    T = model_sample_period(&s->data);
    if (check_grid(inst, currentCommunicationPoint, communicationStepSize, T, &multiple, &fraction) != fmi2OK) return discard(inst);
    if (fraction > 0) {
        if (s->m == 0) {
            status = run_period(inst);
            if (status >= fmi2Error) return finish(inst, status);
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
                    "fmi2DoStep: communicationStepSize = %.16g is %lld sample periods: the controller runs %lld samples on inputs held over "
                    "the step",
                    communicationStepSize, multiple, multiple);
            s->multi_step_warned = 1;
            status = fmi2Warning;
        }
        for (i = 0; i < multiple; i++) {
            period_status = run_period(inst);
            if (period_status >= fmi2Error) return finish(inst, period_status);
            if (period_status > status) status = period_status;
            s->k += 1;
            s->outputs_valid = 0;
        }
    }
    s->last_point = currentCommunicationPoint;
    s->last_step = communicationStepSize;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2CancelStep", ST_ANY)) return fmi2Error;
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending (canRunAsynchronuously = false)");
    return finish(inst, fmi2Error);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)s;
    (void)value;
    if (!entry(inst, "fmi2GetStatus", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)) return fmi2Error;
    return fmi2Discard; /* only meaningful after fmi2Pending, which never happens */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2GetRealStatus", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = fmu_time(inst);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)s;
    (void)value;
    if (!entry(inst, "fmi2GetIntegerStatus", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ModelInstance *inst = (ModelInstance *)c;
    if (!entry(inst, "fmi2GetBooleanStatus", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False; /* the controller never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ModelInstance *inst = (ModelInstance *)c;
    (void)s;
    (void)value;
    if (!entry(inst, "fmi2GetStringStatus", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)) return fmi2Error;
    return fmi2Discard;
}

/* Model-exchange entry points are not provided: this is a Co-Simulation-only FMU. */
