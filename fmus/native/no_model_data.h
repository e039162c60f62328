/*
 * The discrete state of a component that keeps none beyond its continuous
 * states s->x (the estimator, the controller, the trajectory): an empty
 * ModelData.  A component with a discrete state of its own names its header
 * instead (NativeModel.model_data in generate.py).
 */
#ifndef QUADCOSIM_NO_MODEL_DATA_H
#define QUADCOSIM_NO_MODEL_DATA_H

typedef struct {
    char unused; /* C has no empty structs */
} ModelData;

#endif
