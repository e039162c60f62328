/*
 * The nonlinear quadrotor (fmus/plant_nonlinear.py): xi' = f(xi, u) of
 * model.nonlinear_derivative, printed for both variants in
 * model_equations.h, integrated as model.rk4 does over
 * model.substeps_for(h, max_substep) equal substeps with u held; for Model
 * Exchange, f itself.  The authors' variant sets its torques after each step
 * (model.authors_torque), an algebraic loop that Model Exchange has no step to
 * close: there it is refused.
 */
#include <math.h>
#include <stdio.h>

#include "model_equations.h"
#include "vehicle.h"
#define HAS_STATE
#define HAS_PREPARE
#include "no_derived.h"

int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    (void)d;
    if (s->model_exchange && (int)V(variant) == NONLINEAR_AUTHORS) {
        snprintf(message, size, "parameter variant = %d is refused: the authors' model sets its torques after each "
                 "step, which Model Exchange cannot integrate (co-simulation can; variant %d is the rigid body)",
                 NONLINEAR_AUTHORS, NONLINEAR_RIGID_BODY);
        return 0;
    }
    return 1;
}

static void derivative(const State *s, const double *x, const double *u, double *dx) {
    if ((int)V(variant) == NONLINEAR_AUTHORS) derivative_authors(s, x, u, dx);
    else derivative_rigid_body(s, x, u, dx);
}

void model_derivatives(State *s, const Derived *d, double *dx) {
    double u[N_INPUTS_U];
    (void)d;
    gather(s, INPUTS_U, N_INPUTS_U, u);
    derivative(s, s->x, u, dx);
}

void model_advance(State *s, const Derived *d, double h) {
    double u[N_INPUTS_U], k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], y[N_STATES];
    double ratio = h / V(max_substep) - 1e-9, dt; /* model.substeps_for */
    int substeps = ratio >= MAX_SUBSTEPS ? MAX_SUBSTEPS : ratio > 1.0 ? (int)ceil(ratio) : 1, i, j;
    (void)d;
    dt = h / substeps;
    gather(s, INPUTS_U, N_INPUTS_U, u);
    for (j = 0; j < substeps; j++) {
        derivative(s, s->x, u, k1);
        for (i = 0; i < N_STATES; i++) y[i] = s->x[i] + 0.5 * dt * k1[i];
        derivative(s, y, u, k2);
        for (i = 0; i < N_STATES; i++) y[i] = s->x[i] + 0.5 * dt * k2[i];
        derivative(s, y, u, k3);
        for (i = 0; i < N_STATES; i++) y[i] = s->x[i] + dt * k3[i];
        derivative(s, y, u, k4);
        for (i = 0; i < N_STATES; i++) s->x[i] += dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    if ((int)V(variant) == NONLINEAR_AUTHORS) authors_torque(s, s->x, u, s->x + 12);
}
