/*
 * FMI 2.0 Co-Simulation glue: creation, state machine, initialisation, fmi2DoStep and the status inquiries; see
 * fmi2_glue.h. The rules (grid, outputs in the error state, ranges, FMU states) are the shared ones of
 * fmu_instance.h and sample_grid.h (fmu/CONTROLLER.md, "Timing"): a communication point or step size off the grid
 * returns fmi2Discard and leaves the instance in stepFailed, from which fmi2SetFMUstate (a state saved before the
 * step) or fmi2Reset continue; fmi2Error leaves it in the error state, where fmi2GetReal returns the outputs of
 * the last good sample with fmi2Warning. Every entry point checks the FMI state machine first.
 */
#include "fmi2_glue.h"

#include <string.h>

static void emit(const ModelInstance *inst, FmuStatus status, const char *category, const char *message) {
    const Fmi2Instance *i2 = (const Fmi2Instance *)inst;
    if (i2->cb.logger != NULL) i2->cb.logger(i2->cb.componentEnvironment, inst->name, (fmi2Status)status, category, "%s", message);
}

static void *allocate(const ModelInstance *inst, size_t size) { return ((const Fmi2Instance *)inst)->cb.allocateMemory(1, size); }

static void release(const ModelInstance *inst, void *memory) { ((const Fmi2Instance *)inst)->cb.freeMemory(memory); }

static const FmuStandard FMI2 = {
    "fmi2",
    {"instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error"},
    "FMI2GLU2",
    emit,
    allocate,
    release,
};

#define INST ((ModelInstance *)c)

/* ---- inquiry, logging, creation ------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    if (!fmu_entry(INST, "fmi2SetDebugLogging", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_set_debug_logging(INST, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    Fmi2Instance *inst;
    const int named = instanceName != NULL && instanceName[0] != '\0';
    const char *name = named ? instanceName : "?";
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
    inst = (Fmi2Instance *)functions->allocateMemory(1, sizeof(Fmi2Instance));
    if (inst == NULL) return NULL;
    inst->cb = *functions;
    if (!fmu_instance_init(&inst->base, &FMI2, name, loggingOn != fmi2False)) {
        functions->freeMemory(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Fmi2Instance *inst = (Fmi2Instance *)c;
    if (inst == NULL) return;
    fmu_instance_free_name(&inst->base);
    inst->cb.freeMemory(inst);
}

/* ---- initialisation, termination, reset ---------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!fmu_entry(INST, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    return (fmi2Status)fmu_set_start_time(INST, "fmi2SetupExperiment", startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!fmu_entry(INST, "fmi2EnterInitializationMode", ST_INSTANTIATED)) return fmi2Error;
    INST->s.machine = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!fmu_entry(INST, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    return (fmi2Status)fmu_exit_initialization(INST, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!fmu_entry(INST, "fmi2Terminate", ST_STEP | ST_STEP_FAILED)) return fmi2Error;
    INST->s.machine = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!fmu_entry(INST, "fmi2Reset", ST_ANY)) return fmi2Error;
    fmu_reset(INST);
    fmu_log(INST, FMU_OK, LOG_EVENTS, "fmi2Reset: start values restored, internal states cleared");
    return fmi2OK;
}

/* ---- co-simulation -------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!fmu_entry(INST, "fmi2DoStep", ST_STEP)) return fmi2Error;
    return (fmi2Status)fmu_do_step(INST, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    if (!fmu_entry(INST, "fmi2CancelStep", ST_ANY)) return fmi2Error;
    return (fmi2Status)fmu_refuse(INST, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending (canRunAsynchronuously = false)");
}

#define STATUS_STATES (ST_STEP | ST_STEP_FAILED | ST_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    if (!fmu_entry(INST, "fmi2GetStatus", STATUS_STATES)) return fmi2Error;
    return fmi2Discard; /* only meaningful after fmi2Pending, which never happens */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (!fmu_entry(INST, "fmi2GetRealStatus", STATUS_STATES)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = fmu_time(INST);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    if (!fmu_entry(INST, "fmi2GetIntegerStatus", STATUS_STATES)) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!fmu_entry(INST, "fmi2GetBooleanStatus", STATUS_STATES)) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False; /* the controller never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    if (!fmu_entry(INST, "fmi2GetStringStatus", STATUS_STATES)) return fmi2Error;
    return fmi2Discard;
}

/* ---- what this FMU does not provide ---------------------------------------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (!fmu_entry(INST, "fmi2GetDirectionalDerivative", ST_INITIALISED)) return fmi2Error;
    return (fmi2Status)fmu_refuse(INST, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (!fmu_entry(INST, "fmi2SetRealInputDerivatives", ST_SETTABLE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_refuse(INST, "fmi2SetRealInputDerivatives", "inputs are sampled, not interpolated (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (!fmu_entry(INST, "fmi2GetRealOutputDerivatives", ST_INITIALISED)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_refuse(INST, "fmi2GetRealOutputDerivatives", "not provided (maxOutputDerivativeOrder = 0)");
}

/* Model-exchange entry points are not provided: this is a Co-Simulation-only FMU. */
