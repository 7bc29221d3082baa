/* Hooks of fmu_model.h for the Stewart controller: sampling, state update, messages. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "fmu_model.h"
#include "adaptation.h"
#include "deck_attitude.h"
#include "frequency.h"

double model_sample_period(const ModelData *data) { return data->params.T; }

void model_reset_states(ModelData *data) {
    memset(&data->state, 0, sizeof data->state);
    memset(&data->outputs, 0, sizeof data->outputs);
    memset(&data->sample, 0, sizeof data->sample);
    data->sample_time = 0.0;
    data->saturation_active = 0;
    data->saturated_samples = 0;
}

/* One error message: what is wrong with J_T, then the pose it was computed at. */
static void log_jacobian(const ModelInstance *inst, const ModelData *d, const ControllerSample *sample, int singular) {
    const ControllerInputs *in = &d->inputs;
    char what[160];
    if (singular)
        snprintf(what, sizeof what, "the top Jacobian J_T is singular");
    else
        snprintf(what, sizeof what, "the top Jacobian J_T is ill-conditioned: cond_1(J_T D) = %.6g > cond_max = %.6g", sample->cond,
                 d->params.cond_max);
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
            "%s at t = %.16g: top.p = [%.9g, %.9g, %.9g], top.q = [%.9g, %.9g, %.9g, %.9g], base.p = [%.9g, %.9g, %.9g], "
            "base.q = [%.9g, %.9g, %.9g, %.9g]",
            what, fmu_time(inst), in->top_p[0], in->top_p[1], in->top_p[2], in->top_q[0], in->top_q[1], in->top_q[2], in->top_q[3],
            in->base_p[0], in->base_p[1], in->base_p[2], in->base_q[0], in->base_q[1], in->base_q[2], in->base_q[3]);
}

static void log_quaternion(const ModelInstance *inst, const char *name, const double q[4], double norm) {
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
            "%s = [%.16g, %.16g, %.16g, %.16g] at t = %.16g has norm %.16g: | |q| - 1 | = %.3g exceeds %g (only within it is q renormalised)",
            name, q[0], q[1], q[2], q[3], fmu_time(inst), norm, norm - 1.0 < 0 ? 1.0 - norm : norm - 1.0, CONTROLLER_QUAT_TOL);
}

static const double PI = 3.14159265358979323846;

/* The rules across parameters, for data: 2 sigma_r <= pi / T (the translation resonator at 2 sigma_r at most at Nyquist)
 * and every rot.ratio[h] sigma_r < pi / T; with the resonators following the deck (freq.track) the same at the top of the
 * estimate's range, freq.max_ratio sigma_r; ff.velocity_blend T <= 1. The fixed-frequency rules first, so that a ratio, sigma_r or T past them is
 * named as such; the messages are fmu/reference.py's, word for word. */
static FmuStatus check_rules(ModelInstance *inst, const char *function, const ModelData *d) {
    const ControllerParams *p = &d->params;
    const double top = p->freq_max_ratio * p->sigma_r;
    int h;
    if (!(p->sigma_r <= 0.5 * PI / p->T)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: sigma_r = %.16g rad/s must be <= 0.5 pi / T = %.16g rad/s: the resonator at 2 sigma_r would be above the Nyquist "
                "frequency (T = %.16g s)",
                function, p->sigma_r, 0.5 * PI / p->T, p->T);
        return FMU_ERROR;
    }
    if (!controller_resonators_below_nyquist(p, &h)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: rot.ratio[%d] = %.16g: rot.ratio[%d] * sigma_r = %.16g rad/s is at or above the Nyquist frequency pi / T = %.16g "
                "rad/s (sigma_r = %.16g rad/s, T = %.16g s)",
                function, h + 1, p->rot_ratio[h], h + 1, p->rot_ratio[h] * p->sigma_r, PI / p->T, p->sigma_r, p->T);
        return FMU_ERROR;
    }
    if (!(p->deck_velocity_blend * p->T <= 1.0)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: ff.velocity_blend = %.16g rad/s: ff.velocity_blend * T = %.16g must be <= 1 (T = %.16g s)",
                function, p->deck_velocity_blend, p->deck_velocity_blend * p->T, p->T);
        return FMU_ERROR;
    }
    if (!p->freq_track) return FMU_OK;
    if (!(top <= 0.5 * PI / p->T)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: freq.max_ratio = %.16g: freq.max_ratio * sigma_r = %.16g rad/s must be <= 0.5 pi / T = %.16g rad/s: the "
                "resonator at 2 freq.max_ratio sigma_r would be above the Nyquist frequency (sigma_r = %.16g rad/s, T = %.16g s)",
                function, p->freq_max_ratio, top, 0.5 * PI / p->T, p->sigma_r, p->T);
        return FMU_ERROR;
    }
    if (controller_tracked_resonators_below_nyquist(p, &h)) return FMU_OK;
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
            "%s: rot.ratio[%d] = %.16g with freq.max_ratio = %.16g: rot.ratio[%d] * freq.max_ratio * sigma_r = %.16g rad/s is at or "
            "above the Nyquist frequency pi / T = %.16g rad/s (sigma_r = %.16g rad/s, T = %.16g s)",
            function, h + 1, p->rot_ratio[h], p->freq_max_ratio, h + 1, p->rot_ratio[h] * p->freq_max_ratio * p->sigma_r, PI / p->T,
            p->sigma_r, p->T);
    return FMU_ERROR;
}

/* Every leg keeps a usable range, ws.length_min + ws.margin < ws.length_max - ws.margin. */
static FmuStatus check_workspace_range(ModelInstance *inst, const char *function, const ModelData *d) {
    const WorkspaceParams *ws = &d->params.ws;
    int i;
    if (workspace_range_usable(ws, &i)) return FMU_OK;
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
            "%s: ws.length_min[%d] = %.16g m and ws.length_max[%d] = %.16g m leave no usable range with ws.margin = %.16g m", function, i + 1,
            ws->length_min[i], i + 1, ws->length_max[i], ws->margin);
    return FMU_ERROR;
}

/* The rotation gains' schedule's used nodes ascend strictly (so that 1 + dk falls in one interval). */
static FmuStatus check_schedule(ModelInstance *inst, const char *function, const ModelData *d) {
    const ControllerParams *p = &d->params;
    int i;
    if (frequency_schedule_ascending(p, &i)) return FMU_OK;
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
            "%s: rot.schedule_ratio[%d] = %.16g must be above rot.schedule_ratio[%d] = %.16g: the schedule's %d nodes must ascend strictly",
            function, i + 1, p->rot_schedule_ratio[i], i, p->rot_schedule_ratio[i - 1], p->rot_schedule_nodes);
    return FMU_ERROR;
}

/* Checked when a ratio, sigma_r or T is set and at the end of initialisation (T and sigma_r may be set after the ratios). */
FmuStatus model_check_parameters(ModelInstance *inst, const char *function, const ModelVariable *changed) {
    if (changed != NULL) {
        const size_t ratio = offsetof(ModelData, params.rot_ratio);
        const size_t o = changed->offset;
        const int relevant = o == offsetof(ModelData, params.T) || o == offsetof(ModelData, params.sigma_r) ||
                             o == offsetof(ModelData, params.freq_track) || o == offsetof(ModelData, params.freq_max_ratio) ||
                             o == offsetof(ModelData, params.deck_velocity_blend) ||
                             (o >= ratio && o < ratio + sizeof(((ControllerParams *)0)->rot_ratio));
        if (!relevant) return FMU_OK;
        return check_rules(inst, function, fmu_data(inst));
    }
    /* the usable leg range only at the end of initialisation: its ends and the margin may be set in any order */
    if (check_workspace_range(inst, function, fmu_data(inst)) >= FMU_ERROR) return FMU_ERROR;
    if (check_schedule(inst, function, fmu_data(inst)) >= FMU_ERROR) return FMU_ERROR;
    return check_rules(inst, function, fmu_data(inst));
}

#define STATE_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(ControllerState, type, name, kind, lower, upper)
#define SAMPLE_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(ControllerSample, type, name, kind, lower, upper)
#define HISTORY_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(ModelData, type, name, kind, lower, upper)
static const StateField STATE_TABLE[] = {CONTROLLER_STATE_FIELDS(STATE_ROW)};
static const StateField SAMPLE_TABLE[] = {CONTROLLER_SAMPLE_FIELDS(SAMPLE_ROW)};
static const StateField HISTORY_TABLE[] = {MODEL_HISTORY_FIELDS(HISTORY_ROW)};
#define ROWS(table) (sizeof table / sizeof table[0])

#define WS_STATE_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(WorkspaceState, type, name, kind, lower, upper)
#define WS_RESULT_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(WorkspaceResult, type, name, kind, lower, upper)
static const StateField WS_STATE_TABLE[] = {WORKSPACE_STATE_FIELDS(WS_STATE_ROW)};
static const StateField WS_RESULT_TABLE[] = {WORKSPACE_RESULT_FIELDS(WS_RESULT_ROW)};
/* The governor's structs are the last members of the state and the sample, checked by their own tables: nothing may
 * follow them outside a field list (a negative array size if something does). */
typedef char ws_last_in_state[sizeof(ControllerState) == offsetof(ControllerState, ws) + sizeof(WorkspaceState) ? 1 : -1];
typedef char ws_last_in_sample[sizeof(ControllerSample) == offsetof(ControllerSample, ws) + sizeof(WorkspaceResult) ? 1 : -1];
typedef char ws_next_first[offsetof(WorkspaceResult, next) == 0 && offsetof(WorkspaceResult, target) == sizeof(WorkspaceState) ? 1 : -1];

FmuStatus model_check_state(ModelInstance *inst, const char *function, const ModelData *d) {
    char why[512];
    if (check_rules(inst, function, d) >= FMU_ERROR || check_workspace_range(inst, function, d) >= FMU_ERROR ||
        check_schedule(inst, function, d) >= FMU_ERROR)
        return FMU_ERROR;
    if (state_fields_valid(STATE_TABLE, ROWS(STATE_TABLE), &d->state, "state.", why, sizeof why) &&
        state_fields_valid(WS_STATE_TABLE, ROWS(WS_STATE_TABLE), &d->state.ws, "state.ws.", why, sizeof why) &&
        state_fields_valid(SAMPLE_TABLE, ROWS(SAMPLE_TABLE), &d->sample, "sample.", why, sizeof why) &&
        state_fields_valid(WS_STATE_TABLE, ROWS(WS_STATE_TABLE), &d->sample.ws.next, "sample.ws.next.", why, sizeof why) &&
        state_fields_valid(WS_RESULT_TABLE, ROWS(WS_RESULT_TABLE), &d->sample.ws, "sample.ws.", why, sizeof why) &&
        state_fields_valid(HISTORY_TABLE, ROWS(HISTORY_TABLE), d, "", why, sizeof why)) {
        if (!frequency_state_valid(&d->params, &d->state))
            snprintf(why, sizeof why, "state.freq_dk_fll, state.freq_dk (deck-frequency estimator) outside freq.min_ratio .. freq.max_ratio");
        else if (!deck_attitude_state_valid(&d->params, &d->state, d->sample.deck_q_next))
            snprintf(why, sizeof why, "state.deck_q, sample.deck_q_next (step 7a's deck attitude) not unit quaternions (or zero before the first)");
        else if (!adaptation_state_valid(&d->params, &d->state))
            snprintf(why, sizeof why, "state.adapt_dr (adapted feed-forward estimates) outside adapt.min_ratio - 1 .. adapt.max_ratio - 1");
        else
            return FMU_OK;
    }
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: corrupt state: %s", function, why);
    return FMU_ERROR;
}

static int sample_ok(const ModelData *d, const ControllerInputs *in, const ControllerState *state) {
    ControllerOutputs out;
    ControllerSample sample;
    return controller_sample(&d->params, state, in, &out, &sample) == CONTROLLER_OK;
}

/* A sample that failed (failure: what went wrong, e.g. "the outputs at t = ... would not be finite (f)"): name the input (or
 * else the parameter) which, alone at its start value, makes the sample good; else the internal states if zeroing them
 * does; else say that no single variable explains it. */
static void log_culprit(ModelInstance *inst, const ModelData *d, const char *failure) {
    size_t i;
    int pass;
    for (pass = 0; pass < 2; pass++) {
        for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) {
            const ModelVariable *v = &MODEL_VARIABLES[i];
            ModelData trial;
            double value;
            if (v->type != VARIABLE_REAL || v->causality != (pass == 0 ? CAUSALITY_INPUT : CAUSALITY_PARAMETER)) continue;
            memcpy(&value, (const char *)d + v->offset, sizeof value);
            if (value == v->start) continue;
            trial = *d;
            memcpy((char *)&trial + v->offset, &v->start, sizeof(double));
            if (sample_ok(&trial, &trial.inputs, &trial.state)) {
                fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                        "%s: %s %s = %.16g is too large for the controller (with it at its start value %.16g the sample is good); "
                        "the sample is rejected, the outputs stay those of the last good sample",
                        failure, pass == 0 ? "input" : "parameter", v->name, value, v->start);
                return;
            }
        }
    }
    {
        ControllerState zero;
        memset(&zero, 0, sizeof zero);
        if (sample_ok(d, &d->inputs, &zero)) {
            fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                    "%s: the controller's internal states (resonators, integrators) have grown too large (ref.p - top.p held too "
                    "long?); the sample is rejected, the outputs stay those of the last good sample",
                    failure);
            return;
        }
    }
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
            "%s: no single input or parameter explains it (several are too large); the sample is rejected, the outputs stay "
            "those of the last good sample",
            failure);
}

static void log_nonfinite(ModelInstance *inst, const ModelData *d, const ControllerOutputs *bad) {
    const char *what = !controller_all_finite(bad->f, CONTROLLER_LEGS) ? "f" : !controller_all_finite(bad->u_F, 3) ? "u_F" : "u_tau";
    char failure[160];
    snprintf(failure, sizeof failure, "the outputs at t = %.16g would not be finite (%s)", fmu_time(inst), what);
    log_culprit(inst, d, failure);
}

/* J_T singular or ill-conditioned: where only at step 6's hold poses (J_T fine at the measured ones), the twist that moved
 * them is named as an overflowing input is; otherwise the pose. */
static void log_jacobian_failure(ModelInstance *inst, const ModelData *d, const ControllerSample *sample, int singular) {
    ModelData measured = *d;
    ControllerOutputs out;
    ControllerSample at_measured;
    ControllerResult result;
    char failure[224];
    measured.params.jacobian_lead = 0.0;
    result = controller_sample(&measured.params, &measured.state, &measured.inputs, &out, &at_measured);
    if (d->params.jacobian_lead == 0.0 || result == CONTROLLER_SINGULAR_JACOBIAN || result == CONTROLLER_ILL_CONDITIONED_JACOBIAN) {
        log_jacobian(inst, d, sample, singular);
        return;
    }
    snprintf(failure, sizeof failure,
             "the top Jacobian J_T at t = %.16g is %s at step 6's hold poses (the top's and the deck's advanced by jacobian_lead T "
             "along their twists), not at the measured ones",
             fmu_time(inst), singular ? "singular" : "ill-conditioned");
    log_culprit(inst, d, failure);
}

FmuStatus model_sample(ModelInstance *inst) {
    ModelData *d = fmu_data(inst);
    ControllerOutputs out;
    ControllerSample sample;
    const ControllerResult result = controller_sample(&d->params, &d->state, &d->inputs, &out, &sample);
    switch (result) {
    case CONTROLLER_OK:
        d->outputs = out;
        d->sample = sample;
        d->sample_time = fmu_time(inst);
        return FMU_OK;
    case CONTROLLER_NONFINITE_INPUT:
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "an input is not finite at t = %.16g", fmu_time(inst));
        return FMU_ERROR;
    case CONTROLLER_BAD_TOP_QUATERNION:
        log_quaternion(inst, "top.q", d->inputs.top_q, sample.norm_top_q);
        return FMU_ERROR;
    case CONTROLLER_BAD_BASE_QUATERNION:
        log_quaternion(inst, "base.q", d->inputs.base_q, sample.norm_base_q);
        return FMU_ERROR;
    case CONTROLLER_SINGULAR_JACOBIAN:
        log_jacobian_failure(inst, d, &sample, 1);
        return FMU_ERROR;
    case CONTROLLER_ILL_CONDITIONED_JACOBIAN:
        log_jacobian_failure(inst, d, &sample, 0);
        return FMU_ERROR;
    case CONTROLLER_NONFINITE_OUTPUT:
    default:
        log_nonfinite(inst, d, &out);
        return FMU_ERROR;
    }
}

FmuStatus model_advance(ModelInstance *inst) {
    ModelData *d = fmu_data(inst);
    const ControllerSample *s = &d->sample;
    ControllerState next = d->state;
    controller_advance(&d->params, &next, s);
    if (!controller_all_finite(next.x, CONTROLLER_STATES) || !controller_all_finite(&next.x_rot[0][0], 3 * CONTROLLER_ROT_STATES)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "the controller's internal states would not be finite after t = %.16g: the translation error ref.p - top.p = [%.9g, %.9g, "
                "%.9g] held too long for the integrators and resonators; the states are left as they were",
                d->sample_time, s->e[0], s->e[1], s->e[2]);
        return FMU_ERROR;
    }
    if (s->saturated && !d->saturation_active) {
        fmu_log(inst, FMU_WARNING, LOG_SATURATION,
                "saturation at t = %.16g: max |f_i| = %.6g N on leg %d exceeds f_max = %.6g N; f, u_F and u_tau scaled by 1/%.6g, "
                "integrators held (reported once per episode)",
                d->sample_time, s->scale * d->params.f_max, s->worst_leg + 1, d->params.f_max, s->scale);
        d->saturation_active = 1;
        d->saturated_samples = 0;
    } else if (!s->saturated && d->saturation_active) {
        fmu_log(inst, FMU_OK, LOG_SATURATION, "saturation ended at t = %.16g after %lld samples", d->sample_time, d->saturated_samples);
        d->saturation_active = 0;
    }
    if (s->saturated && d->saturated_samples < MODEL_MAX_COUNT) d->saturated_samples += 1;
    d->state = next;
    return FMU_OK;
}
