/*
 * The human's push (fmus/human.py), model.push: the amplitude for
 * t_start <= t < t_end, times within EDGE_TOLERANCE of an edge counting as the edge.
 * For Model Exchange, the edges are time events, and the push is held between them.
 */
#include <math.h>

#include "model_equations.h"
#define HAS_STATE
#include "no_derived.h"

static int pushing(const State *s) {
    const double tolerance = time_tolerance(s->time, EDGE_TOLERANCE, 0.0);
    return s->time >= V(t_start) - tolerance && s->time < V(t_end) - tolerance;
}

void model_start(State *s, const Derived *d) {
    (void)d;
    s->m.push_on = pushing(s);
}

void model_advance(State *s, const Derived *d, double h) { (void)s; (void)d; (void)h; }

void model_outputs(State *s, const Derived *d, double *out) {
    const int on = s->model_exchange ? s->m.push_on : pushing(s);
    (void)d;
    out[0] = on ? V(amplitude_x) : 0.0;
    out[1] = on ? V(amplitude_y) : 0.0;
    out[2] = on ? V(amplitude_z) : 0.0;
}

double model_event(State *s, const Derived *d) {
    const double tolerance = time_tolerance(s->time, EDGE_TOLERANCE, 0.0);
    const double edges[2] = {V(t_start) - tolerance, V(t_end) - tolerance};
    double next = INFINITY;
    int k;
    (void)d;
    s->m.push_on = pushing(s);
    for (k = 0; k < 2; k++)
        if (edges[k] > s->time) next = fmin(next, edges[k]);
    return next;
}
