/*
 * The FMU states one instance has handed out (fmi2GetFMUstate,
 * fmi2DeSerializeFMUstate) and not yet freed.  fmi2SetFMUstate,
 * fmi2SerializeFMUstate and fmi2FreeFMUstate take only these: a state of
 * another FMU or instance, or any other pointer, is refused without being
 * read.  Shared by the native FMUs (runtime.c) and the pythonfmu FMUs'
 * status shim; header-only, as each is one library.
 */
#ifndef QUADCOSIM_SAVED_STATES_H
#define QUADCOSIM_SAVED_STATES_H

#include <stdlib.h>

typedef struct {
    void **items;
    size_t n, capacity;
} SavedStates;

/* Remember state; 0 if memory ran out. */
static inline int saved_add(SavedStates *saved, void *state) {
    if (saved->n == saved->capacity) {
        size_t capacity = saved->capacity ? 2 * saved->capacity : 8;
        void **items = realloc(saved->items, capacity * sizeof *items);
        if (!items) return 0;
        saved->items = items;
        saved->capacity = capacity;
    }
    saved->items[saved->n++] = state;
    return 1;
}

static inline int saved_has(const SavedStates *saved, const void *state) {
    size_t i;
    for (i = 0; i < saved->n; i++)
        if (saved->items[i] == state) return 1;
    return 0;
}

static inline void saved_remove(SavedStates *saved, const void *state) {
    size_t i;
    for (i = 0; i < saved->n; i++) {
        if (saved->items[i] == state) {
            saved->items[i] = saved->items[--saved->n];
            return;
        }
    }
}

#endif
