/*
 * Generic FMI 2.0 Co-Simulation glue for a sampled-data model (nothing Stewart-specific).
 *
 * The glue owns the FMI state machine, get/set through the model's variable table,
 * the sample-time grid (integer counters, no drift), logging with categories, FMU
 * state get/set/serialize and reset. A model provides, through "model_config.h":
 *   MODEL_IDENTIFIER, MODEL_GUID, the ModelData struct (plain data, copied as a whole
 *   for FMU states), MODEL_VARIABLES[MODEL_NUMBER_OF_VARIABLES] indexed by value
 *   reference, MODEL_LOG_CATEGORIES[LOG_NUMBER_OF_CATEGORIES] with the LogCategory
 *   enumerators the glue uses (LOG_EVENTS, LOG_STATUS_WARNING, LOG_STATUS_DISCARD,
 *   LOG_STATUS_ERROR, LOG_FMI_CALLS, LOG_ALL), and the hooks declared below.
 */
#ifndef FMI2_GLUE_H
#define FMI2_GLUE_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"

typedef enum { VARIABLE_REAL, VARIABLE_BOOLEAN, VARIABLE_INTEGER } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT } VariableCausality;

typedef struct {
    const char *name;   /* FMI name, e.g. "top.q[1]" */
    VariableType type;
    VariableCausality causality;
    size_t offset;      /* byte offset of the value in ModelData (double for Real, int for Boolean and Integer) */
    double start;       /* start value (Booleans: 0 or 1) */
    int has_lower;      /* value must be >= lower (> lower if lower_strict) */
    double lower;
    int lower_strict;
    int has_upper;      /* value must be <= upper */
    double upper;
} ModelVariable;

typedef struct ModelInstance ModelInstance;

#include "model_config.h"

/* Log through the host's logger if the category (or logAll) is on; messages with
 * status >= fmi2Discard (why a call failed) are always logged. printf-style. */
void fmu_log(const ModelInstance *inst, fmi2Status status, LogCategory category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The model's data and the current communication time, for the hooks. */
ModelData *fmu_data(ModelInstance *inst);
double fmu_time(const ModelInstance *inst);

/* ---- hooks the model implements ---------------------------------------------------- */

/* [s] the sample period (read after initialisation; must be > 0). */
double model_sample_period(const ModelData *data);

/* Clear the model's internal (discrete) states; called at instantiation and fmi2Reset. */
void model_reset_states(ModelData *data);

/* Compute the outputs at a sample instant from the inputs there; log and return
 * fmi2Error on bad input or when an output would not be finite, leaving every output (and
 * whatever model_advance uses) as the last good sample left it. May be called several times
 * at one instant. */
fmi2Status model_sample(ModelInstance *inst);

/* Commit the last sample and advance the internal states over one period; log and return
 * fmi2Error (states unchanged) if they would not stay finite. */
fmi2Status model_advance(ModelInstance *inst);

/* Rules across parameters (beyond each variable's own range): called after a parameter was
 * set (changed = that variable; on fmi2Error the glue restores its old value) and at
 * fmi2ExitInitializationMode (changed = NULL: check everything). Log and return fmi2Error
 * to refuse. */
fmi2Status model_check_parameters(ModelInstance *inst, const char *function, const ModelVariable *changed);

/* A restored state (fmi2DeSerializeFMUstate): the model's own checks of data, beyond each
 * variable's range and finiteness, which the glue checks from the variable table: the rules
 * across parameters and every internal state field. Log (naming the field) and return
 * fmi2Error to refuse. */
fmi2Status model_check_state(ModelInstance *inst, const char *function, const ModelData *data);

#endif
