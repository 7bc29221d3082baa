/*
 * FMI 3.0 Co-Simulation glue: creation, state machine, initialisation, fmi3DoStep and the FMU state functions; see
 * fmi3_glue.h. The semantics are the FMI 2 glue's, from the same shared code (fmu_instance.h, sample_grid.h;
 * fmu/CONTROLLER.md, "Timing"): a communication point or step size off the grid returns fmi3Discard and leaves the
 * instance in Step Discarded, from which fmi3SetFMUState (a state saved before the step) or fmi3Reset continue;
 * fmi3Error leaves it in the error state, where the outputs read as those of the last good sample with fmi3Warning.
 * Serialized states carry the CRC-32 and are range-checked field by field, model_check_state included.
 * No event mode, clocks, intermediate update or early return (hasEventMode = false).
 */
#include "fmi3_glue.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void emit(const ModelInstance *inst, FmuStatus status, const char *category, const char *message) {
    const Fmi3Instance *i3 = (const Fmi3Instance *)inst;
    if (i3->logger != NULL) i3->logger(i3->env, (fmi3Status)status, category, message);
}

static void *allocate(const ModelInstance *inst, size_t size) {
    (void)inst;
    return calloc(1, size);
}

static void release(const ModelInstance *inst, void *memory) {
    (void)inst;
    free(memory);
}

static const FmuStandard FMI3 = {
    "fmi3",
    {"Instantiated", "Initialization Mode", "Step Mode", "Step Discarded", "Terminated", "error"},
    "FMI3GLUE",
    emit,
    allocate,
    release,
};

#define INST ((ModelInstance *)instance)

/* ---- inquiry, logging, creation --------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    if (!fmu_entry(INST, "fmi3SetDebugLogging", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_set_debug_logging(INST, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Fmi3Instance *inst;
    const int named = instanceName != NULL && instanceName[0] != '\0';
    char why[512];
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
    inst = (Fmi3Instance *)calloc(1, sizeof(Fmi3Instance));
    if (inst == NULL) return NULL;
    inst->env = instanceEnvironment;
    inst->logger = logMessage;
    if (!fmu_instance_init(&inst->base, &FMI3, instanceName, loggingOn)) {
        free(inst);
        return NULL;
    }
    return inst;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance == NULL) return;
    fmu_instance_free_name(INST);
    free(instance);
}

/* ---- initialisation, termination, reset -------------------------------------------------- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!fmu_entry(INST, "fmi3EnterInitializationMode", ST_INSTANTIATED)) return fmi3Error;
    if (fmu_set_start_time(INST, "fmi3EnterInitializationMode", startTime) != FMU_OK) return fmi3Error;
    INST->s.machine = ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (!fmu_entry(INST, "fmi3ExitInitializationMode", ST_INIT)) return fmi3Error;
    return (fmi3Status)fmu_exit_initialization(INST, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    if (!fmu_entry(INST, "fmi3Terminate", ST_STEP | ST_STEP_FAILED)) return fmi3Error;
    INST->s.machine = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!fmu_entry(INST, "fmi3Reset", ST_ANY)) return fmi3Error;
    fmu_reset(INST);
    fmu_log(INST, FMU_OK, LOG_EVENTS, "fmi3Reset: start values restored, internal states cleared");
    return fmi3OK;
}

/* ---- co-simulation --------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    FmuStatus status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!fmu_entry(INST, "fmi3DoStep", ST_STEP)) return fmi3Error;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = false;
    if (terminateSimulation != NULL) *terminateSimulation = false;
    if (earlyReturn != NULL) *earlyReturn = false;
    status = fmu_do_step(INST, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    /* the master's time after the step (before it if refused): the previous point plus the previous step */
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = sample_clock_next_point(&INST->s.clock);
    return (fmi3Status)status;
}

/* ---- FMU state ------------------------------------------------------------------------------ */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (!fmu_entry(INST, "fmi3GetFMUState", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_get_state(INST, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    if (!fmu_entry(INST, "fmi3SetFMUState", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_set_state(INST, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (!fmu_entry(INST, "fmi3FreeFMUState", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_free_state(INST, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    if (!fmu_entry(INST, "fmi3SerializedFMUStateSize", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_serialized_size(INST, "fmi3SerializedFMUStateSize", size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    if (!fmu_entry(INST, "fmi3SerializeFMUState", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_serialize(INST, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState) {
    if (!fmu_entry(INST, "fmi3DeserializeFMUState", ST_ANY)) return fmi3Error;
    return (fmi3Status)fmu_deserialize(INST, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}
