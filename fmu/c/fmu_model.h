/*
 * The interface between a sampled-data model and the FMI glue, tied to no FMI version.
 *
 * The glue (fmu_instance.c, fmu_state.c, sample_grid.c shared by both standards, and fmi2_*.c or fmi3_*.c for
 * the standard's own entry points) owns the state machine, get/set through the model's variable table, the
 * sample-time grid, logging, FMU states and reset. A model provides, through the generated "model_config.h":
 * MODEL_IDENTIFIER, MODEL_GUID (the FMI 2 GUID, the FMI 3 instantiation token), the ModelData struct (plain
 * data, copied whole into FMU states), MODEL_VARIABLES[MODEL_NUMBER_OF_VARIABLES] indexed by FMI 2 value
 * reference, MODEL_LOG_CATEGORIES[LOG_NUMBER_OF_CATEGORIES] with the LogCategory enumerators the glue uses
 * (LOG_EVENTS, LOG_STATUS_WARNING, LOG_STATUS_DISCARD, LOG_STATUS_ERROR, LOG_FMI_CALLS, LOG_ALL), and the
 * hooks declared below.
 */
#ifndef FMU_MODEL_H
#define FMU_MODEL_H

#include <stddef.h>

/* The status of a hook or glue function; the values equal fmi2OK .. fmi2Fatal and fmi3OK .. fmi3Fatal. */
typedef enum { FMU_OK = 0, FMU_WARNING = 1, FMU_DISCARD = 2, FMU_ERROR = 3, FMU_FATAL = 4 } FmuStatus;

typedef enum { VARIABLE_REAL, VARIABLE_BOOLEAN, VARIABLE_INTEGER } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT } VariableCausality;

typedef struct {
    const char *name;   /* FMI 2 name, e.g. "top.q[1]" */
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
 * status >= FMU_DISCARD (why a call failed) are always logged. printf-style. */
void fmu_log(const ModelInstance *inst, FmuStatus status, LogCategory category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The model's data and the current communication time (the integer sample clock), for the hooks. */
ModelData *fmu_data(ModelInstance *inst);
double fmu_time(const ModelInstance *inst);

/* ---- hooks the model implements ---------------------------------------------------- */

/* [s] the sample period (read after initialisation; must be > 0). */
double model_sample_period(const ModelData *data);

/* Clear the model's internal (discrete) states; called at instantiation and reset. */
void model_reset_states(ModelData *data);

/* Compute the outputs at a sample instant from the inputs there; log and return
 * FMU_ERROR on bad input or when an output would not be finite, leaving every output (and
 * whatever model_advance uses) as the last good sample left it. May be called several times
 * at one instant. */
FmuStatus model_sample(ModelInstance *inst);

/* Commit the last sample and advance the internal states over one period; log and return
 * FMU_ERROR (states unchanged) if they would not stay finite. */
FmuStatus model_advance(ModelInstance *inst);

/* Rules across parameters (beyond each variable's own range): called after a parameter was
 * set (changed = that variable; on FMU_ERROR the glue restores its old value) and at the end of
 * initialisation (changed = NULL: check everything). Log and return FMU_ERROR to refuse. */
FmuStatus model_check_parameters(ModelInstance *inst, const char *function, const ModelVariable *changed);

/* A restored state (deserialisation of an FMU state): the model's own checks of data, beyond each
 * variable's range and finiteness, which the glue checks from the variable table: the rules
 * across parameters and every internal state field. Log (naming the field) and return
 * FMU_ERROR to refuse. */
FmuStatus model_check_state(ModelInstance *inst, const char *function, const ModelData *data);

#endif
