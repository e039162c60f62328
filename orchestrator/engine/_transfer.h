/* What the engine's two compiled loops (_stepping.c, _continuous.c) share: the values one FMU call moves. */
#ifndef QUADCOSIM_TRANSFER_H
#define QUADCOSIM_TRANSFER_H

#include <stdint.h>

typedef struct {
    int64_t n;
    const unsigned int *refs; /* the FMU's value references */
    const int64_t *columns;   /* where each value comes from or goes to in the signal vector */
} Transfer;

#endif
