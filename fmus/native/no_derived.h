/*
 * For the components whose parameters determine nothing to compute in
 * advance (the nonlinear vehicle and the static maps): an empty Derived.
 * Unless HAS_STATE is defined, also no state of their own to start or advance;
 * unless HAS_PREPARE is, no parameters to refuse together.
 */
#ifndef QUADCOSIM_NO_DERIVED_H
#define QUADCOSIM_NO_DERIVED_H

#include "model.h"

struct Derived {
    int unused;
};
const size_t DERIVED_SIZE = sizeof(Derived);

#ifndef HAS_PREPARE
int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    (void)s; (void)d; (void)message; (void)size;
    return 1;
}
#endif

int model_discretize(const State *s, Derived *d, double h) {
    (void)s; (void)d; (void)h;
    return 1;
}

#ifndef HAS_STATE
void model_start(State *s, const Derived *d) { (void)s; (void)d; }

void model_advance(State *s, const Derived *d, double h) { (void)s; (void)d; (void)h; }
#endif

#endif
