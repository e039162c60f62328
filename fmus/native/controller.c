/*
 * The position and attitude controller (fmus/controller.py): u = K_xi xi^ + K_r r,
 * eq. (24), with K_xi and K_r of model.controller_gains (model_equations.h).
 * A static map; its gains are tunable, so they are evaluated at each call.
 */
#include "model_equations.h"
#include "no_derived.h"

void model_outputs(State *s, const Derived *d, double *out) {
    double K[4 * N_INPUTS_XI_R] = {0.0}, z[N_INPUTS_XI_R];
    int i;
    (void)d;
    controller_gains(s, K);
    for (i = 0; i < N_INPUTS_XI_R; i++) z[i] = s->v[INPUTS_XI_R[i]];
    matvec(4, N_INPUTS_XI_R, K, z, out);
}

void model_seed(State *seed, const State *s) { (void)seed; (void)s; } /* no discrete state */
