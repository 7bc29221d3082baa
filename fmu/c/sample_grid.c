/* The sample clock and the time grid; see sample_grid.h. */
#include "sample_grid.h"

#include <math.h>
#include <stdio.h>

void sample_clock_start(SampleClock *clock, double start_time) {
    clock->start_time = start_time;
    clock->k = 0;
    clock->m = 0;
    clock->n_sub = 1;
    clock->last_point = start_time;
    clock->last_step = 0.0;
}

double sample_clock_time(const SampleClock *clock, double T) {
    return clock->start_time + ((double)clock->k + (double)clock->m / (double)clock->n_sub) * T;
}

double sample_clock_next_point(const SampleClock *clock) { return clock->last_point + clock->last_step; }

/* [s] GRID_ULPS units in the last place of max(|t|, H): what rounding in a master's time arithmetic can explain. */
static double grid_tolerance(double t, double H) {
    const double x = fmax(fabs(t), fabs(H));
    return GRID_ULPS * (nextafter(x, INFINITY) - x);
}

/* Classify H as n T (step->periods = n >= 1) or T / n (step->fraction = n >= 2), each within tol. */
static GridVerdict classify_step(double H, double T, double tol, GridStep *step) {
    step->periods = 0;
    step->fraction = 0;
    if (!(H > 0.0) || !isfinite(H)) return GRID_STEP_OFF;
    if (H >= T - tol) {
        const double n = floor(H / T + 0.5);
        if (n > (double)MAX_PERIODS_PER_STEP) return GRID_STEP_TOO_LONG;
        if (n < 1.0 || fabs(H - n * T) > tol) return GRID_STEP_OFF;
        step->periods = (long long)n;
    } else {
        const double n = floor(T / H + 0.5);
        if (n < 2.0 || n > MAX_SUBDIVISION || fabs(H - T / n) > tol) return GRID_STEP_OFF;
        step->fraction = (int)n;
    }
    return GRID_ON;
}

GridVerdict sample_grid_check(const SampleClock *clock, double t, double H, double T, GridStep *step, char *why, size_t why_size) {
    const double expected = sample_clock_next_point(clock);
    /* the point's tolerance covers this step's H too: a master may compute t from the step it is about to take */
    const double point_tol = grid_tolerance(t, fmax(clock->last_step, H)), step_tol = grid_tolerance(t, H);
    GridVerdict verdict;
    if (!(fabs(t - expected) <= point_tol)) {
        snprintf(why, why_size,
                 "Expected currentCommunicationPoint = %.16g (the previous point %.16g plus the previous step %.16g, within %.3g s) "
                 "but was %.16g",
                 expected, clock->last_point, clock->last_step, point_tol, t);
        return GRID_POINT_OFF;
    }
    verdict = classify_step(H, T, step_tol, step);
    if (verdict == GRID_STEP_TOO_LONG) {
        snprintf(why, why_size, "communicationStepSize = %.16g covers %.16g sample periods T = %.16g s; one doStep covers at most %lld", H,
                 floor(H / T + 0.5), T, MAX_PERIODS_PER_STEP);
    } else if (clock->m != 0 && (verdict != GRID_ON || step->fraction != clock->n_sub)) {
        snprintf(why, why_size,
                 "at t = %.16g (between sample instants) expected communicationStepSize = %.16g (T / %d) until the next sample instant "
                 "but was %.16g",
                 t, T / clock->n_sub, clock->n_sub, H);
        verdict = GRID_STEP_IN_PERIOD;
    } else if (verdict == GRID_STEP_OFF) {
        snprintf(why, why_size,
                 "communicationStepSize = %.16g is off the sample grid: expected N T (N <= %lld) or T / N (N <= %d) with T = %.16g, "
                 "within %.3g s (%g ulp of max(|t|, H) at t = %.16g)",
                 H, MAX_PERIODS_PER_STEP, MAX_SUBDIVISION, T, step_tol, GRID_ULPS, t);
    }
    return verdict;
}

int sample_clock_sub_step(SampleClock *clock, int n_sub) {
    if (clock->m == 0) clock->n_sub = n_sub;
    clock->m += 1;
    if (clock->m < clock->n_sub) return 0;
    clock->m = 0;
    clock->n_sub = 1;
    clock->k += 1;
    return 1;
}

int sample_clock_has_room(const SampleClock *clock, const GridStep *step, char *why, size_t why_size) {
    const long long needed = step->periods > 0 ? step->periods : 1; /* a T / n step may complete the period */
    if (needed <= SAMPLE_CLOCK_MAX_K - clock->k) return 1;
    snprintf(why, why_size, "the sample clock is at k = %lld sample periods: the step would pass its last sample instant k = %lld", clock->k,
             SAMPLE_CLOCK_MAX_K);
    return 0;
}

#define CLOCK_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(SampleClock, type, name, kind, lower, upper)
static const StateField CLOCK_TABLE[] = {SAMPLE_CLOCK_FIELDS(CLOCK_ROW)};

int sample_clock_is_valid(const SampleClock *c, double T, char *why, size_t why_size) {
    const double longest = 2.0 * (double)MAX_PERIODS_PER_STEP * T; /* the largest accepted H, with a margin for the tolerance */
    if (!state_fields_valid(CLOCK_TABLE, sizeof CLOCK_TABLE / sizeof CLOCK_TABLE[0], c, "clock.", why, why_size)) return 0;
    if ((c->m == 0) != (c->n_sub == 1) || c->m >= c->n_sub) {
        snprintf(why, why_size, "sample clock position m / n_sub = %d / %d (0 / 1 at a sample instant, else 0 < m < n_sub)", c->m, c->n_sub);
        return 0;
    }
    if (!(c->last_step <= longest) || !isfinite(c->last_point + c->last_step)) {
        snprintf(why, why_size, "clock.last_step = %.16g s is longer than any accepted step (%lld periods of T = %.16g s) or last_point = %.16g",
                 c->last_step, MAX_PERIODS_PER_STEP, T, c->last_point);
        return 0;
    }
    return 1;
}
