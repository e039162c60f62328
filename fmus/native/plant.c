/*
 * The linear near-hover quadrotor (fmus/plant.py): xi' = A xi + B u with
 * u = (T, p_cmd, q_cmd, r_cmd, Fx, Fy, Fz), eqs. (1)-(6), integrated exactly
 * for u held over each step (co-simulation) or as it comes (Model Exchange);
 * y = C xi + v (eq. 18).  A and B are model.plant_matrices (model_equations.h).
 */
#include "linalg.h"
#include "model_equations.h"
#include "vehicle.h"

#define N_ZOH (N_STATES + N_INPUTS_U)

struct Derived {
    double A[N_STATES * N_STATES], B[N_STATES * N_INPUTS_U];
    double step[N_STATES * N_ZOH]; /* [Phi Gamma] for the current step */
    SPARSE_STORAGE(sparse_A, N_STATES, N_STATES);
    SPARSE_STORAGE(sparse_B, N_STATES, N_INPUTS_U);
};
const size_t DERIVED_SIZE = sizeof(Derived);

int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    (void)message; (void)size;
    plant_system(s, d->A, d->B);
    SPARSE_OF(d, sparse_A, N_STATES, N_STATES, d->A);
    SPARSE_OF(d, sparse_B, N_STATES, N_INPUTS_U, d->B);
    return 1;
}

int model_discretize(const State *s, Derived *d, double h) {
    (void)s;
    return zoh(N_STATES, N_INPUTS_U, d->A, d->B, h, d->step);
}

void model_advance(State *s, const Derived *d, double h) {
    (void)h;
    advance_linear(s, N_STATES, d->step, INPUTS_U, N_INPUTS_U);
}

void model_derivatives(State *s, const Derived *d, double *dx) {
    linear_derivative_of(s, &d->sparse_A, &d->sparse_B, INPUTS_U, N_INPUTS_U, dx);
}
