/*
 * The linear near-hover quadrotor (fmus/plant.py): xi' = A xi + B u with
 * u = (T, p_cmd, q_cmd, r_cmd, Fx, Fy, Fz), eqs. (1)-(6), integrated exactly
 * for u held over each step; y = C xi + v (eq. 18).  A and B are
 * model.plant_matrices (model_equations.h).
 */
#include <string.h>

#include "linalg.h"
#include "model_equations.h"
#include "vehicle.h"

#define N_ZOH (N_STATES + N_INPUTS_U)

struct Derived {
    double A[N_STATES * N_STATES], B[N_STATES * N_INPUTS_U];
    double step[N_STATES * N_ZOH]; /* [Phi Gamma] for the current step */
};
const size_t DERIVED_SIZE = sizeof(Derived);

int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    (void)message; (void)size;
    plant_system(s, d->A, d->B);
    return 1;
}

int model_discretize(const State *s, Derived *d, double h) {
    (void)s;
    return zoh(N_STATES, N_INPUTS_U, d->A, d->B, h, d->step);
}

void model_start(State *s, const Derived *d) {
    (void)d;
    vehicle_start(s);
}

void model_outputs(State *s, const Derived *d, double *out) {
    (void)d;
    vehicle_outputs(s, out);
}

void model_advance(State *s, const Derived *d, double h) {
    double z[N_ZOH], next[N_STATES];
    int i;
    (void)h;
    for (i = 0; i < N_STATES; i++) z[i] = s->x[i];
    for (i = 0; i < N_INPUTS_U; i++) z[N_STATES + i] = s->v[INPUTS_U[i]];
    matvec(N_STATES, N_ZOH, d->step, z, next);
    memcpy(s->x, next, sizeof next);
}
