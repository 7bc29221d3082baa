/*
 * The workspace governor's limiter (fmu/CONTROLLER.md, step 0): one sample of the second-order filter its riding fractions
 * follow their target through, rate- (rising and falling apart) and acceleration-limited. The Python twin is
 * fmu/workspace.py, limit_step.
 */
#ifndef STEWART_WORKSPACE_LIMITER_H
#define STEWART_WORKSPACE_LIMITER_H

#include "workspace.h"

/* The fraction s (rate `rate`) one sample T on toward `target`: *s_out in [0, 1] and its rate *rate_out. */
void workspace_limit_step(const WorkspaceParams *ws, double T, double s, double rate, double target, double *s_out, double *rate_out);

#endif
