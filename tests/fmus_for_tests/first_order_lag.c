/* The native model of the test component first_order_lag.py: tau y' = k u - y, exact for u held (co-simulation). */
#include <math.h>

#include "model_equations.h"

struct Derived {
    double a; /* exp(-h / tau) for the current step h */
};
const size_t DERIVED_SIZE = sizeof(Derived);

int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    (void)s; (void)message; (void)size;
    d->a = 0.0;
    return 1;
}

int model_discretize(const State *s, Derived *d, double h) {
    d->a = exp(-h / V(tau));
    return 1;
}

void model_start(State *s, const Derived *d) {
    (void)d;
    s->x[0] = V(y0);
}

void model_outputs(State *s, const Derived *d, double *out) {
    (void)d;
    out[0] = s->x[0];
    out[1] = V(k) * s->v[INPUTS_U[0]] - s->x[0];
}

void model_advance(State *s, const Derived *d, double h) {
    (void)h;
    s->x[0] = d->a * s->x[0] + (1.0 - d->a) * V(k) * s->v[INPUTS_U[0]];
}

void model_derivatives(State *s, const Derived *d, double *dx) {
    (void)d;
    dx[0] = (V(k) * s->v[INPUTS_U[0]] - s->x[0]) / V(tau);
}
