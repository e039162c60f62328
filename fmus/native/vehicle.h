/*
 * What both vehicles (plant.c, plant_nonlinear.c) share, as fmus/plant.py's
 * Plant.start_state and Plant.outputs: the initial state and the noise
 * generator, and the outputs xi, then y = C xi + v (eq. 18).
 */
#ifndef QUADCOSIM_VEHICLE_H
#define QUADCOSIM_VEHICLE_H

#include "runtime.h"

static void vehicle_start(State *s) {
    int i;
    for (i = 0; i < N_STATES; i++) s->x[i] = s->v[INITIAL_STATE[i]];
    noise_start(s, V(noise_variance), V(noise_sample_time), V(seed));
}

static void vehicle_outputs(State *s, double *out) {
    const double *noise = noise_at(s, s->time, V(noise_variance), V(noise_sample_time));
    int i;
    for (i = 0; i < N_STATES; i++) out[i] = s->x[i];
    for (i = 0; i < N_MEASURED; i++) out[N_STATES + i] = s->x[MEASURED_STATES[i]] + noise[i];
}

#endif
