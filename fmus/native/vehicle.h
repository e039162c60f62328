/*
 * What both vehicles (plant.c, plant_nonlinear.c) share, as fmus/plant.py's
 * Plant.start_state and Plant.outputs: the initial state and the noise
 * generator, and the outputs xi, then y = C xi + v (eq. 18); for Model
 * Exchange, each noise sample is drawn at a time event.  The noise is the
 * vehicle's ModelData (vehicle_data.h).  Included once, by the vehicle's C file.
 */
#ifndef QUADCOSIM_VEHICLE_H
#define QUADCOSIM_VEHICLE_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

/* The noise's variances as noise_start and noise_at take them: position [m2], attitude [rad2]. */
#define NOISE_VARIANCE {V(noise_variance_position), V(noise_variance_attitude)}

/* splitmix64 and the Box-Muller transform: reproducible for a seed, not numpy's stream. */
#define SPLITMIX_GAMMA 0x9e3779b97f4a7c15ULL
#define DRAWS_PER_SAMPLE 6 /* uniforms: three Box-Muller pairs */

static double uniform(ModelData *m) {
    uint64_t z = (m->rng += SPLITMIX_GAMMA);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}

/* A sample: variance[0] on the three position channels, variance[1] on the three attitude ones. */
static void draw(ModelData *m, const double variance[2]) {
    int i;
    for (i = 0; i < 6; i += 2) {
        double r = sqrt(-2.0 * log(uniform(m))), a = 6.283185307179586 * uniform(m);
        m->sample[i] = sqrt(variance[i / 3]) * r * cos(a);
        m->sample[i + 1] = sqrt(variance[(i + 1) / 3]) * r * sin(a);
    }
    for (i = 0; i < 6; i++) {
        if (variance[i / 3] == 0.0) m->sample[i] = 0.0; /* +0, never -0 */
    }
}

static void noise_start(State *s, const double variance[2]) {
    s->m.rng = (uint64_t)(int64_t)V(seed);
    s->m.index = 0;
    s->m.sample_time = V(noise_sample_time);
    draw(&s->m, variance);
}

/* Beyond any count of noise samples a run can draw (model._MOST_SAMPLES). */
#define MOST_SAMPLES 4611686018427387904.0 /* 2^62 */

/* As model.MeasurementNoise: how close before a sample's start an instant near t counts as in it. */
static double noise_tolerance(const State *s, double t) {
    return time_tolerance(t, fmin(EDGE_TOLERANCE, 1e-6 * s->m.sample_time), s->start_time);
}

/* The index of the noise sample that covers time t (model.MeasurementNoise._index), clamped as it is. */
static double noise_index_at(const State *s, double t) {
    const double samples = floor((t - s->start_time + noise_tolerance(s, t)) / s->m.sample_time);
    return fmax(-MOST_SAMPLES, fmin(MOST_SAMPLES, samples)); /* NaN: a subnormal sample time at t = start */
}

static const double *noise_at(State *s, double t, const double variance[2]) {
    int64_t k = (int64_t)noise_index_at(s, t); /* model_check_step refuses steps that draw too many samples */
    if (k > s->m.index) {
        /* splitmix64 advances by a constant per draw: skip the samples between, then draw */
        s->m.rng += (uint64_t)(k - s->m.index - 1) * DRAWS_PER_SAMPLE * SPLITMIX_GAMMA;
        s->m.index = k;
        draw(&s->m, variance);
    }
    return s->m.sample;
}

/* The time of the noise sample after the current one; INFINITY if the noise is off. */
static double noise_next_time(const State *s, const double variance[2]) {
    if (!(s->m.sample_time > 0) || (variance[0] == 0.0 && variance[1] == 0.0)) return INFINITY;
    return s->start_time + (double)(s->m.index + 1) * s->m.sample_time;
}

int model_check_step(const State *s, double t, double h, char *message, size_t size) {
    const double variance[2] = NOISE_VARIANCE;
    char at[64], value[64], rounding[64], resolution[64];
    double samples;
    if (!(s->m.sample_time > 0)) return 1;
    if ((variance[0] != 0.0 || variance[1] != 0.0)
        && noise_tolerance(s, t + h) > NOISE_CLOCK_RESOLUTION * s->m.sample_time) { /* MeasurementNoise.clock_problem */
        format_real(t + h, at, sizeof at);
        format_real(s->m.sample_time, value, sizeof value);
        snprintf(rounding, sizeof rounding, "%.3g", noise_tolerance(s, t + h));
        format_real(NOISE_CLOCK_RESOLUTION, resolution, sizeof resolution);
        snprintf(message, size, "t = %s s is refused: times there are exact to %s s, too coarse for "
                 "noise_sample_time = %s s (at most %s of it)", at, rounding, value, resolution);
        return 0;
    }
    samples = noise_index_at(s, t + h) - (double)s->m.index;
    if (samples <= MAX_NOISE_SAMPLES_PER_STEP) return 1;
    format_real(t + h, at, sizeof at);
    format_real(s->m.sample_time, value, sizeof value);
    snprintf(message, size, "a step to t = %s would draw %.0f noise samples, more than %d in one step: "
             "noise_sample_time = %s s is too short for this step, or the communication point jumped",
             at, samples, MAX_NOISE_SAMPLES_PER_STEP, value);
    return 0;
}

void model_start(State *s, const Derived *d) {
    const double variance[2] = NOISE_VARIANCE;
    int i;
    (void)d;
    for (i = 0; i < N_STATES; i++) s->x[i] = s->v[INITIAL_STATE[i]];
    noise_start(s, variance);
}

void model_outputs(State *s, const Derived *d, double *out) {
    const double variance[2] = NOISE_VARIANCE;
    /* Model Exchange draws each sample at its time event (model_event) */
    const double *noise = s->model_exchange ? s->m.sample : noise_at(s, s->time, variance);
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
    memset(seed->m.sample, 0, sizeof seed->m.sample);
}
#endif

double model_event(State *s, const Derived *d) {
    const double variance[2] = NOISE_VARIANCE;
    (void)d;
    noise_at(s, s->time, variance);
    return noise_next_time(s, variance);
}

#endif
