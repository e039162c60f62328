/* The human's discrete state (human.c): for Model Exchange, the push, held on or off between its edges. */
#ifndef QUADCOSIM_HUMAN_DATA_H
#define QUADCOSIM_HUMAN_DATA_H

typedef struct {
    int push_on;
} ModelData;

#endif
