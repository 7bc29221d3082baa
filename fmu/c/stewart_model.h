/*
 * The Stewart controller as a sampled-data FMI model: its data (copied whole into FMU
 * states) and the hooks of fmu_model.h. The generated model_config.h maps every FMI
 * variable to a field of ModelData.
 */
#ifndef STEWART_MODEL_H
#define STEWART_MODEL_H

#include "controller.h"

typedef struct {
    ControllerParams params;   /* FMI parameters */
    ControllerInputs inputs;   /* FMI inputs */
    ControllerOutputs outputs; /* FMI outputs, held between sample instants */
    ControllerState state;     /* resonant and integral states */
    ControllerSample sample;   /* the last sample: e held over the period, saturation */
    double sample_time;        /* [s] instant of the last sample */
    int saturation_active;     /* a saturation episode is running (logged once per episode) */
    long saturated_samples;    /* samples in the current episode */
} ModelData;

#endif
