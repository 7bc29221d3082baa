/* Hooks of fmi2_glue.h for the Stewart controller: sampling, state update, messages. */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_glue.h"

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
static void log_jacobian(const ModelInstance *inst, const ModelData *d, int singular) {
    const ControllerInputs *in = &d->inputs;
    char what[160];
    if (singular)
        snprintf(what, sizeof what, "the top Jacobian J_T is singular");
    else
        snprintf(what, sizeof what, "the top Jacobian J_T is ill-conditioned: cond_1(J_T) = %.6g > cond_max = %.6g", d->sample.cond,
                 d->params.cond_max);
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
            "%s at t = %.16g: top.p = [%.9g, %.9g, %.9g], top.q = [%.9g, %.9g, %.9g, %.9g], base.p = [%.9g, %.9g, %.9g], "
            "base.q = [%.9g, %.9g, %.9g, %.9g]",
            what, d->sample_time, in->top_p[0], in->top_p[1], in->top_p[2], in->top_q[0], in->top_q[1], in->top_q[2], in->top_q[3],
            in->base_p[0], in->base_p[1], in->base_p[2], in->base_q[0], in->base_q[1], in->base_q[2], in->base_q[3]);
}

static void log_quaternion(const ModelInstance *inst, const char *name, const double q[4], double norm) {
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
            "%s = [%.16g, %.16g, %.16g, %.16g] at t = %.16g has norm %.16g: | |q| - 1 | = %.3g exceeds %g (only within it is q renormalised)",
            name, q[0], q[1], q[2], q[3], fmu_time(inst), norm, norm - 1.0 < 0 ? 1.0 - norm : norm - 1.0, CONTROLLER_QUAT_TOL);
}

/* Nyquist: every rot.ratio[h] sigma_r < pi / T. Checked when a ratio, sigma_r or T is set and at the end of
 * initialisation (T and sigma_r may be set after the ratios). */
fmi2Status model_check_parameters(ModelInstance *inst, const char *function, const ModelVariable *changed) {
    const ModelData *d = fmu_data(inst);
    const ControllerParams *p = &d->params;
    int h;
    if (changed != NULL) {
        const size_t ratio = offsetof(ModelData, params.rot_ratio);
        const size_t o = changed->offset;
        const int relevant = o == offsetof(ModelData, params.T) || o == offsetof(ModelData, params.sigma_r) ||
                             (o >= ratio && o < ratio + sizeof p->rot_ratio);
        if (!relevant) return fmi2OK;
    }
    if (controller_resonators_below_nyquist(p, &h)) return fmi2OK;
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
            "%s: rot.ratio[%d] = %.16g: rot.ratio[%d] * sigma_r = %.16g rad/s is at or above the Nyquist frequency pi / T = %.16g rad/s "
            "(sigma_r = %.16g rad/s, T = %.16g s)",
            function, h + 1, p->rot_ratio[h], h + 1, p->rot_ratio[h] * p->sigma_r, 3.14159265358979323846 / p->T, p->sigma_r, p->T);
    return fmi2Error;
}

fmi2Status model_sample(ModelInstance *inst) {
    ModelData *d = fmu_data(inst);
    const ControllerResult result = controller_sample(&d->params, &d->state, &d->inputs, &d->outputs, &d->sample);
    d->sample_time = fmu_time(inst);
    switch (result) {
    case CONTROLLER_OK:
        return fmi2OK;
    case CONTROLLER_NONFINITE_INPUT:
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "an input is not finite at t = %.16g", d->sample_time);
        return fmi2Error;
    case CONTROLLER_BAD_TOP_QUATERNION:
        log_quaternion(inst, "top.q", d->inputs.top_q, d->sample.norm_top_q);
        return fmi2Error;
    case CONTROLLER_BAD_BASE_QUATERNION:
        log_quaternion(inst, "base.q", d->inputs.base_q, d->sample.norm_base_q);
        return fmi2Error;
    case CONTROLLER_SINGULAR_JACOBIAN:
        log_jacobian(inst, d, 1);
        return fmi2Error;
    case CONTROLLER_ILL_CONDITIONED_JACOBIAN:
    default:
        log_jacobian(inst, d, 0);
        return fmi2Error;
    }
}

fmi2Status model_advance(ModelInstance *inst) {
    ModelData *d = fmu_data(inst);
    const ControllerSample *s = &d->sample;
    if (s->saturated && !d->saturation_active) {
        fmu_log(inst, fmi2Warning, LOG_SATURATION,
                "saturation at t = %.16g: max |f_i| = %.6g N on leg %d exceeds f_max = %.6g N; f, u_F and u_tau scaled by 1/%.6g, "
                "integrators held (reported once per episode)",
                d->sample_time, s->scale * d->params.f_max, s->worst_leg + 1, d->params.f_max, s->scale);
        d->saturation_active = 1;
        d->saturated_samples = 0;
    } else if (!s->saturated && d->saturation_active) {
        fmu_log(inst, fmi2OK, LOG_SATURATION, "saturation ended at t = %.16g after %ld samples", d->sample_time, d->saturated_samples);
        d->saturation_active = 0;
    }
    if (s->saturated) d->saturated_samples += 1;
    controller_advance(&d->params, &d->state, s);
    return fmi2OK;
}
