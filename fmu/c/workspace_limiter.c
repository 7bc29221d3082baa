/* The riding fractions' second-order limiter; see workspace_limiter.h and its twin fmu/workspace.py, limit_step. */
#include "workspace_limiter.h"

#include <math.h>

/* One sample of the second-order limiter (fmu/workspace.py, limit_step): the rate that can still stop at the target in whole
 * samples under the acceleration limit, at most the rate limit (rate rising, release_rate falling) and the whole distance in
 * one step. */
void workspace_limit_step(const WorkspaceParams *ws, double T, double s, double rate, double target, double *s_out, double *rate_out) {
    const double d = target - s, a_T = ws->acceleration * T, dist = fabs(d);
    const double limit = d > 0.0 ? ws->rate : ws->release_rate;
    double stopping, wanted, change, next;
    /* the landing step within both limits, its own rate kept: the next sample's stop is then an acceleration the limit
     * allows too (a rate reset to zero here let the next step change the fraction's rate by up to 1.6 a T) */
    if (dist <= (a_T < limit ? a_T : limit) * T && fabs(d / T - rate) <= a_T) {
        *s_out = target;
        *rate_out = d / T;
        return;
    }
    stopping = a_T * (sqrt(0.25 + 2.0 * dist / (a_T * T)) - 0.5);
    wanted = limit < stopping ? limit : stopping;
    if (dist / T < wanted) wanted = dist / T;
    wanted = copysign(wanted, d);
    change = wanted - rate;
    if (change > a_T) change = a_T;
    if (change < -a_T) change = -a_T;
    next = s + (rate + change) * T;
    if (next < 0.0) next = 0.0;
    if (next > 1.0) next = 1.0;
    *s_out = next;
    *rate_out = (next - s) / T;
}
