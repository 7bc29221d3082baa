/*
 * The instance shared by both FMI glues: creation, logging, state machine, initialisation, outputs and
 * doStep; see fmu_instance.h. The time grid and the sample clock are sample_grid.c's.
 *
 * A step H = N T runs N samples on the held inputs; a step H = T / N holds the outputs until the next
 * sample instant (the period's sample and state update are done when the step leaves t_k). A step off the
 * grid is refused with FMU_DISCARD and, as both standards prescribe, leaves the instance in stepFailed
 * (FMI 3: Step Discarded): setting an FMU state saved before the step, or a reset, continue from there.
 */
#include "fmu_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void fmu_log(const ModelInstance *inst, FmuStatus status, LogCategory category, const char *fmt, ...) {
    char message[2048];
    va_list args;
    if (inst == NULL || inst->standard == NULL) return;
    if (status < FMU_DISCARD && !inst->log_on[category] && !inst->log_on[LOG_ALL]) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    inst->standard->emit(inst, status, MODEL_LOG_CATEGORIES[category], message);
}

ModelData *fmu_data(ModelInstance *inst) { return &inst->s.data; }

double fmu_time(const ModelInstance *inst) { return sample_clock_time(&inst->s.clock, model_sample_period(&inst->s.data)); }

int fmu_instance_init(ModelInstance *inst, const FmuStandard *standard, const char *name, int logging_on) {
    int j;
    inst->standard = standard;
    inst->name = (char *)standard->allocate(inst, strlen(name) + 1);
    if (inst->name == NULL) return 0;
    strcpy(inst->name, name);
    for (j = 0; j < LOG_NUMBER_OF_CATEGORIES; j++) inst->log_on[j] = logging_on != 0;
    fmu_reset(inst);
    return 1;
}

void fmu_instance_free_name(ModelInstance *inst) { inst->standard->release(inst, inst->name); }

const char *fmu_state_name(const ModelInstance *inst) {
    int bit;
    for (bit = 0; bit < ST_NUMBER; bit++)
        if (inst->s.machine == 1 << bit) return inst->standard->state_names[bit];
    return "?";
}

int fmu_entry(ModelInstance *inst, const char *function, int allowed) {
    if (inst == NULL) return 0;
    if (inst->s.machine & allowed) {
        fmu_log(inst, FMU_OK, LOG_FMI_CALLS, "%s", function);
        return 1;
    }
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s must not be called in state %s", function, fmu_state_name(inst));
    inst->s.machine = ST_ERROR;
    return 0;
}

FmuStatus fmu_finish(ModelInstance *inst, FmuStatus status) {
    if (status >= FMU_ERROR) inst->s.machine = ST_ERROR;
    return status;
}

FmuStatus fmu_refuse(ModelInstance *inst, const char *function, const char *why) {
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: %s", function, why);
    return fmu_finish(inst, FMU_ERROR);
}

FmuStatus fmu_set_debug_logging(ModelInstance *inst, const char *function, int on, size_t n, const char *const categories[]) {
    size_t i;
    int j;
    if (n == 0) {
        for (j = 0; j < LOG_NUMBER_OF_CATEGORIES; j++) inst->log_on[j] = on != 0;
        return FMU_OK;
    }
    for (i = 0; i < n; i++) {
        int found = -1;
        for (j = 0; j < LOG_NUMBER_OF_CATEGORIES && categories != NULL && categories[i] != NULL; j++)
            if (strcmp(categories[i], MODEL_LOG_CATEGORIES[j]) == 0) found = j;
        if (found < 0) {
            fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: unknown log category \"%s\" (see <LogCategories> in modelDescription.xml)", function,
                    (categories != NULL && categories[i] != NULL) ? categories[i] : "(null)");
            return fmu_finish(inst, FMU_ERROR);
        }
        inst->log_on[found] = on != 0;
    }
    return FMU_OK;
}

void fmu_reset(ModelInstance *inst) {
    InstanceState *s = &inst->s;
    fmu_set_start_values(&s->data);
    model_reset_states(&s->data);
    sample_clock_start(&s->clock, 0.0);
    s->outputs_valid = 0;
    s->multi_step_warned = 0;
    s->have_good_sample = 0;
    s->good_time = 0.0;
    s->machine = ST_INSTANTIATED;
}

FmuStatus fmu_set_start_time(ModelInstance *inst, const char *function, double start_time) {
    if (!isfinite(start_time)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: startTime = %g is not finite", function, start_time);
        return fmu_finish(inst, FMU_ERROR);
    }
    sample_clock_start(&inst->s.clock, start_time);
    return FMU_OK;
}

FmuStatus fmu_exit_initialization(ModelInstance *inst, const char *function) {
    if (model_check_parameters(inst, function, NULL) >= FMU_ERROR) return fmu_finish(inst, FMU_ERROR);
    inst->s.machine = ST_STEP;
    return FMU_OK;
}

/* Sample at the current instant if the inputs changed since the last sample. On FMU_ERROR the model left the outputs
 * of the last good sample in place. */
static FmuStatus ensure_outputs(ModelInstance *inst) {
    InstanceState *s = &inst->s;
    FmuStatus status;
    if (s->outputs_valid || s->clock.m != 0 || !(s->machine & (ST_INIT | ST_STEP))) return FMU_OK;
    status = model_sample(inst);
    if (status <= FMU_WARNING) {
        s->outputs_valid = 1;
        s->have_good_sample = 1;
        s->good_time = fmu_time(inst);
    }
    return status;
}

FmuStatus fmu_before_output(ModelInstance *inst, const char *function, int *warned) {
    if (inst->s.machine != ST_ERROR) return ensure_outputs(inst);
    if (!*warned) {
        if (inst->s.have_good_sample)
            fmu_log(inst, FMU_WARNING, LOG_STATUS_WARNING, "%s: the instance is in the error state: outputs are those of the last good sample (t = %.16g)",
                    function, inst->s.good_time);
        else
            fmu_log(inst, FMU_WARNING, LOG_STATUS_WARNING, "%s: the instance is in the error state and no sample succeeded: outputs are 0", function);
        *warned = 1;
    }
    return FMU_WARNING;
}

/* One sample period from the current sample instant: sample (if not done), advance. */
static FmuStatus run_period(ModelInstance *inst) {
    const FmuStatus status = ensure_outputs(inst);
    if (status >= FMU_ERROR) return status;
    return model_advance(inst);
}

FmuStatus fmu_do_step(ModelInstance *inst, const char *function, double t, double H) {
    InstanceState *s = &inst->s;
    char why[512];
    GridStep step;
    long long i;
    FmuStatus status = FMU_OK, period_status;
    if (sample_grid_check(&s->clock, t, H, model_sample_period(&s->data), &step, why, sizeof why) != GRID_ON) {
        fmu_log(inst, FMU_DISCARD, LOG_STATUS_DISCARD, "%s: %s", function, why);
        s->machine = ST_STEP_FAILED;
        return FMU_DISCARD;
    }
    if (!sample_clock_has_room(&s->clock, &step, why, sizeof why)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: %s", function, why);
        return fmu_finish(inst, FMU_ERROR);
    }
    if (step.fraction > 0) {
        if (s->clock.m == 0) {
            status = run_period(inst);
            if (status >= FMU_ERROR) return fmu_finish(inst, status);
        }
        if (sample_clock_sub_step(&s->clock, step.fraction)) s->outputs_valid = 0;
    } else {
        if (step.periods > 1 && !s->multi_step_warned) {
            fmu_log(inst, FMU_WARNING, LOG_STATUS_WARNING,
                    "%s: communicationStepSize = %.16g is %lld sample periods: the controller runs %lld samples on inputs held over the step",
                    function, H, step.periods, step.periods);
            s->multi_step_warned = 1;
            status = FMU_WARNING;
        }
        for (i = 0; i < step.periods; i++) {
            period_status = run_period(inst);
            if (period_status >= FMU_ERROR) return fmu_finish(inst, period_status);
            if (period_status > status) status = period_status;
            s->clock.k += 1;
            s->outputs_valid = 0;
        }
    }
    s->clock.last_point = t;
    s->clock.last_step = H;
    return status;
}
