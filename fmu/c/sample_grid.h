/*
 * The sample clock and the time grid of the FMI glue, shared by the FMI 2.0 and FMI 3.0 glues (fmu/CONTROLLER.md,
 * "Timing"). Plain numbers: nothing here reads FMI types or the model.
 *
 * The model samples at t_k = t_start + k T. The sample clock is an integer count, t = t_start + (k + m / n_sub) T,
 * and never reads the master's time, so nothing drifts. The master's time is only checked, with a tolerance of
 * GRID_ULPS units in the last place of max(|t|, H) (what rounding in a master's time arithmetic can explain,
 * whatever |t| is): the communication point must be the previous point plus the previous step (a chained check,
 * as masters that accumulate t += H produce), and the step must be N T (1 <= N <= MAX_PERIODS_PER_STEP) or T / N
 * (2 <= N <= MAX_SUBDIVISION); inside a period the master keeps the same T / N until the next sample instant.
 */
#ifndef SAMPLE_GRID_H
#define SAMPLE_GRID_H

#include <float.h>
#include <stddef.h>

#include "state_fields.h"

#define GRID_ULPS 4.0                  /* tolerance of the time grid, in ulp of max(|t|, H) */
#define MAX_SUBDIVISION 1000000        /* smallest step T / MAX_SUBDIVISION */
#define MAX_PERIODS_PER_STEP 1000000LL /* largest step MAX_PERIODS_PER_STEP T (bounds one doStep's work) */

#define SAMPLE_CLOCK_MAX_K 4503599627370496LL /* 2^52 periods: the last sample instant (k exact as a double, t = t_start + k T) */

/* start_time [s]; k sample periods completed since start_time (at most SAMPLE_CLOCK_MAX_K: a step past it is refused);
 * m / n_sub the position inside the current period (steps T / n_sub); last_point [s] the master's previous communication
 * point (start time before the first step); last_step [s] the master's previous step size (0 before the first step).
 * Declared from its field list (state_fields.h): each field with the range a restored state must respect. */
#define SAMPLE_CLOCK_FIELDS(X)                                          \
    X(double, start_time, , FIELD_REAL, -DBL_MAX, DBL_MAX)              \
    X(long long, k, , FIELD_COUNT, 0, SAMPLE_CLOCK_MAX_K)               \
    X(int, m, , FIELD_INT, 0, MAX_SUBDIVISION - 1)                      \
    X(int, n_sub, , FIELD_INT, 1, MAX_SUBDIVISION)                      \
    X(double, last_point, , FIELD_REAL, -DBL_MAX, DBL_MAX)              \
    X(double, last_step, , FIELD_REAL, 0.0, DBL_MAX)
typedef struct {
    SAMPLE_CLOCK_FIELDS(STATE_MEMBER)
} SampleClock;

typedef enum {
    GRID_ON,             /* on the grid: *step says how */
    GRID_POINT_OFF,      /* the communication point is not the previous point plus the previous step */
    GRID_STEP_OFF,       /* the step is neither N T nor T / N */
    GRID_STEP_TOO_LONG,  /* the step is N T with N > MAX_PERIODS_PER_STEP */
    GRID_STEP_IN_PERIOD  /* between sample instants, the step is not the period's T / n_sub */
} GridVerdict;

typedef struct {
    long long periods; /* H = periods T (>= 1), or 0 */
    int fraction;      /* H = T / fraction (>= 2), or 0 */
} GridStep;

/* The clock at start_time, before the first step. */
void sample_clock_start(SampleClock *clock, double start_time);

/* [s] t_start + (k + m / n_sub) T: the sample clock's time (never the master's). */
double sample_clock_time(const SampleClock *clock, double T);

/* The master's time: the previous communication point plus the previous step. */
double sample_clock_next_point(const SampleClock *clock);

/* Whether (t, H) is on the grid after clock, for sample period T; off the grid, why[why_size] says what was expected. */
GridVerdict sample_grid_check(const SampleClock *clock, double t, double H, double T, GridStep *step, char *why, size_t why_size);

/* 1 if the step fits before the clock's last sample instant SAMPLE_CLOCK_MAX_K (k cannot overflow); else 0 and why. */
int sample_clock_has_room(const SampleClock *clock, const GridStep *step, char *why, size_t why_size);

/* A T / n_sub step from the clock's position: 1 when it reaches the next sample instant (k counted, m back to 0). */
int sample_clock_sub_step(SampleClock *clock, int n_sub);

/* A restored clock is one the clock can reach for sample period T: every field in its range (SAMPLE_CLOCK_FIELDS), the
 * position m / n_sub consistent, the previous step at most MAX_PERIODS_PER_STEP periods; else 0 with why[why_size]. */
int sample_clock_is_valid(const SampleClock *clock, double T, char *why, size_t why_size);

#endif
