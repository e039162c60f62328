/*
 * The human's push (fmus/human.py), model.push: the amplitude for
 * t_start <= t < t_end, times within EDGE_TOLERANCE of an edge counting as the edge.
 */
#include "model_equations.h"
#include "no_derived.h"

void model_outputs(State *s, const Derived *d, double *out) {
    const int on = s->time >= V(t_start) - EDGE_TOLERANCE && s->time < V(t_end) - EDGE_TOLERANCE;
    (void)d;
    out[0] = on ? V(amplitude_x) : 0.0;
    out[1] = on ? V(amplitude_y) : 0.0;
    out[2] = on ? V(amplitude_z) : 0.0;
}
