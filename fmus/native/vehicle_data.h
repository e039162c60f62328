/*
 * The discrete state of both vehicles (plant.c, plant_nonlinear.c): the
 * measurement noise v of eq. (18), one sample held over each sample period
 * (model.MeasurementNoise).  vehicle.h draws it.
 */
#ifndef QUADCOSIM_VEHICLE_DATA_H
#define QUADCOSIM_VEHICLE_DATA_H

#include <stdint.h>

typedef struct {
    uint64_t rng;       /* splitmix64's state */
    int64_t index;      /* the sample's index: it covers t0 + index T <= t < t0 + (index + 1) T */
    double sample_time; /* T; 0: this vehicle draws no noise */
    double sample[6];   /* position x, y, z [m], then attitude phi, theta, psi [rad] */
} ModelData;

/* A vehicle refuses a step that would draw too many samples (model_check_step). */
#define HAS_STEP_CHECK 1

#endif
