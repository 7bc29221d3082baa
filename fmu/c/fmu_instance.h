/*
 * The instance of a sampled-data model behind either FMI standard: what the FMI 2.0 glue (fmi2_*.c) and the
 * FMI 3.0 glue (fmi3_*.c) share, so that each rule (state machine, variable ranges and the rules across
 * parameters, outputs of the last good sample in the error state, the time grid, serialized states with a
 * CRC-32 and range checks) has one implementation. A glue fills an FmuStandard (its names and its host's
 * logger and memory) and keeps its host's callbacks in a struct whose first member is the ModelInstance.
 *
 * State machine: both standards' states map onto the same bits; ST_STEP is FMI 2's stepComplete and FMI 3's
 * Step Mode, ST_STEP_FAILED FMI 2's stepFailed and FMI 3's Step Discarded. fmu_entry checks it first in every
 * entry point; an FMU_ERROR leaves the instance in ST_ERROR, where outputs read as those of the last good
 * sample with FMU_WARNING.
 */
#ifndef FMU_INSTANCE_H
#define FMU_INSTANCE_H

#include "fmu_model.h"
#include "sample_grid.h"

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5
};
#define ST_NUMBER 6
#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define ST_INITIALISED (ST_INIT | ST_STEP | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define ST_SETTABLE (ST_INSTANTIATED | ST_INIT | ST_STEP)

/* The glue's own fields of a snapshot (state_fields.h): machine, exactly one ST_* bit (checked beyond its range);
 * outputs_valid: the outputs belong to the inputs at the current sample instant; multi_step_warned: the H = N T warning
 * is logged once; have_good_sample: a sample succeeded, the outputs are its outputs; good_time [s] the instant of the
 * last good sample (0 before one: checked beyond its range against the clock). */
#define INSTANCE_FIELDS(X)                                      \
    X(int, machine, , FIELD_INT, ST_INSTANTIATED, ST_ERROR)     \
    X(int, outputs_valid, , FIELD_INT, 0, 1)                    \
    X(int, multi_step_warned, , FIELD_INT, 0, 1)                \
    X(int, have_good_sample, , FIELD_INT, 0, 1)                 \
    X(double, good_time, , FIELD_REAL, -DBL_MAX, DBL_MAX)

/* Everything an FMU state snapshot holds: the glue's fields, the sample clock (the integer clock and the master's
 * previous point and step) and the model's data. */
typedef struct {
    INSTANCE_FIELDS(STATE_MEMBER)
    SampleClock clock;
    ModelData data;
} InstanceState;

/* What differs between the standards, for the shared code. */
typedef struct {
    const char *prefix;                   /* "fmi2" or "fmi3": function names in messages */
    const char *state_names[ST_NUMBER];   /* the standard's name of each ST_* state, by bit */
    const char *serial_magic;             /* 8 characters opening a serialized state */
    void (*emit)(const ModelInstance *inst, FmuStatus status, const char *category, const char *message); /* the host's logger */
    void *(*allocate)(const ModelInstance *inst, size_t size); /* zeroed memory, or NULL */
    void (*release)(const ModelInstance *inst, void *memory);
} FmuStandard;

struct ModelInstance {
    const FmuStandard *standard;
    char *name;
    int log_on[LOG_NUMBER_OF_CATEGORIES];
    InstanceState s;
};

/* ---- fmu_instance.c: creation, logging, state machine, initialisation, outputs, doStep ---- */

/* Set up inst (standard and the glue's host fields already set): name copied, logging, start values; 0 if out of memory. */
int fmu_instance_init(ModelInstance *inst, const FmuStandard *standard, const char *name, int logging_on);
void fmu_instance_free_name(ModelInstance *inst);

const char *fmu_state_name(const ModelInstance *inst);

/* Entry check: a valid instance in one of the allowed states (logged as an FMI call); else the error state and 0. */
int fmu_entry(ModelInstance *inst, const char *function, int allowed);

/* The FMI consequence of a returned status: FMU_ERROR and worse leave the instance in the error state. */
FmuStatus fmu_finish(ModelInstance *inst, FmuStatus status);

/* Log "function: why" as an error and return fmu_finish(inst, FMU_ERROR). */
FmuStatus fmu_refuse(ModelInstance *inst, const char *function, const char *why);

FmuStatus fmu_set_debug_logging(ModelInstance *inst, const char *function, int on, size_t n, const char *const categories[]);

/* Start values, cleared internal states, the clock at 0, state Instantiated (instantiation and reset). */
void fmu_reset(ModelInstance *inst);

FmuStatus fmu_set_start_time(ModelInstance *inst, const char *function, double start_time);
FmuStatus fmu_exit_initialization(ModelInstance *inst, const char *function);

/* Before an output is read: sample if the inputs changed; in the error state FMU_WARNING (logged once per call, *warned)
 * for the last good sample's outputs. */
FmuStatus fmu_before_output(ModelInstance *inst, const char *function, int *warned);

/* One doStep from t by H: FMU_DISCARD (logged) if off the grid, leaving the instance in ST_STEP_FAILED; FMU_ERROR
 * (logged by the model) leaves it in the error state. */
FmuStatus fmu_do_step(ModelInstance *inst, const char *function, double t, double H);

/* ---- fmu_variables.c: one scalar of the variable table ---- */

/* FMI rules for setting v now (shown as name): inputs while stepping, parameters (fixed) only before initialisation ends. */
int fmu_settable(ModelInstance *inst, const char *function, const ModelVariable *v, const char *name);

/* v's own range: lower (strict or not) and upper bound; else log and 0. */
int fmu_in_range(const ModelInstance *inst, const char *function, const ModelVariable *v, double value);

/* Check and store one value (finite and in range; a parameter also by the model's rules across parameters); else log and 0. */
int fmu_set_real(ModelInstance *inst, const char *function, const ModelVariable *v, double value);
int fmu_set_integer(ModelInstance *inst, const char *function, const ModelVariable *v, int value);
int fmu_set_boolean(ModelInstance *inst, const char *function, const ModelVariable *v, int value);

double fmu_get_real(const ModelInstance *inst, const ModelVariable *v);
int fmu_get_int(const ModelInstance *inst, const ModelVariable *v); /* Integer or Boolean (0, 1) */

/* Every variable at its start value in data. */
void fmu_set_start_values(ModelData *data);

/* ---- fmu_state.c: FMU states and their serialized form ---- */

FmuStatus fmu_get_state(ModelInstance *inst, const char *function, void **state);
FmuStatus fmu_set_state(ModelInstance *inst, const char *function, const void *state);
FmuStatus fmu_free_state(ModelInstance *inst, const char *function, void **state);
FmuStatus fmu_serialized_size(ModelInstance *inst, const char *function, size_t *size);
FmuStatus fmu_serialize(ModelInstance *inst, const char *function, const void *state, unsigned char *out, size_t size);
FmuStatus fmu_deserialize(ModelInstance *inst, const char *function, const unsigned char *in, size_t size, void **state);

#endif
