/*
 * The desired trajectory (fmus/trajectory.py): X_d, Xd', Xd'' of
 * model.desired_trajectory (model_equations.h) at the current time, then psi_d.
 */
#include "model_equations.h"
#include "no_derived.h"

void model_outputs(State *s, const Derived *d, double *out) {
    (void)d;
    desired_trajectory(s, s->time, out);
    out[9] = V(yaw);
}
