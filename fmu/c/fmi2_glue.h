/*
 * The FMI 2.0 Co-Simulation glue (fmi2_glue.c: creation, state machine, doStep, status; fmi2_variables.c: get/set
 * and FMU states) on the shared instance of fmu_instance.h. Nothing Stewart-specific, nothing the FMI 3 glue needs.
 */
#ifndef FMI2_GLUE_H
#define FMI2_GLUE_H

#include "fmi2Functions.h"
#include "fmu_instance.h"

/* An FMI 2 instance: the shared instance first (fmi2Component points at both), then the host's callbacks. */
typedef struct {
    ModelInstance base;
    fmi2CallbackFunctions cb;
} Fmi2Instance;

#endif
