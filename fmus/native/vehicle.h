/*
 * What both vehicles (plant.c, plant_nonlinear.c) share, as fmus/plant.py's
 * Plant.start_state and Plant.outputs: the initial state and the noise
 * generator, and the outputs xi, then y = C xi + v (eq. 18); for Model
 * Exchange, each noise sample is drawn at a time event.  Included once, by
 * the vehicle's C file.
 */
#ifndef QUADCOSIM_VEHICLE_H
#define QUADCOSIM_VEHICLE_H

#include <string.h>

#include "runtime.h"

/* The noise's variances as noise_start and noise_at take them: position [m2], attitude [rad2]. */
#define NOISE_VARIANCE {V(noise_variance_position), V(noise_variance_attitude)}

void model_start(State *s, const Derived *d) {
    const double variance[2] = NOISE_VARIANCE;
    int i;
    (void)d;
    for (i = 0; i < N_STATES; i++) s->x[i] = s->v[INITIAL_STATE[i]];
    noise_start(s, variance, V(noise_sample_time), V(seed));
}

void model_outputs(State *s, const Derived *d, double *out) {
    const double variance[2] = NOISE_VARIANCE;
    /* Model Exchange draws each sample at its time event (model_event) */
    const double *noise = s->model_exchange ? s->noise : noise_at(s, s->time, variance, V(noise_sample_time));
    int i;
    (void)d;
    for (i = 0; i < N_STATES; i++) out[i] = s->x[i];
    for (i = 0; i < N_MEASURED; i++) out[N_STATES + i] = s->x[MEASURED_STATES[i]] + noise[i];
}

#if IS_LINEAR
/* The seed's outputs without the noise: y = C xi. */
void model_seed(State *seed, const State *s) {
    (void)s;
    seed->model_exchange = 1; /* the outputs read the held noise sample, which is 0 */
    memset(seed->noise, 0, sizeof seed->noise);
}
#endif

double model_event(State *s, const Derived *d) {
    const double variance[2] = NOISE_VARIANCE;
    (void)d;
    noise_at(s, s->time, variance, V(noise_sample_time));
    return noise_next_time(s, variance);
}

#endif
