/*
 * The Stewart controller as a sampled-data FMI model: its data (copied whole into FMU
 * states) and the hooks of fmu_model.h. The generated model_config.h maps every FMI
 * variable to a field of ModelData.
 */
#ifndef STEWART_MODEL_H
#define STEWART_MODEL_H

#include "controller.h"

#define MODEL_MAX_COUNT 4503599627370496LL /* 2^52: counters stop here (no overflow; exact as doubles) */

/* The model's own fields beyond the controller's (state_fields.h): sample_time [s] the instant of the last sample;
 * saturation_active: a saturation episode is running (logged once per episode); saturated_samples: samples in the
 * current (or last) episode, saturating at MODEL_MAX_COUNT. */
#define MODEL_HISTORY_FIELDS(X)                                 \
    X(double, sample_time, , FIELD_REAL, -DBL_MAX, DBL_MAX)     \
    X(int, saturation_active, , FIELD_INT, 0, 1)                \
    X(long long, saturated_samples, , FIELD_COUNT, 0, MODEL_MAX_COUNT)

/* params, inputs and outputs are the FMI variables (checked from the variable table), state and sample the controller's
 * (CONTROLLER_STATE_FIELDS, CONTROLLER_SAMPLE_FIELDS), then the model's own. */
typedef struct {
    ControllerParams params;   /* FMI parameters */
    ControllerInputs inputs;   /* FMI inputs */
    ControllerOutputs outputs; /* FMI outputs, held between sample instants */
    ControllerState state;     /* resonant and integral states */
    ControllerSample sample;   /* the last sample: e held over the period, saturation */
    MODEL_HISTORY_FIELDS(STATE_MEMBER)
} ModelData;

#endif
