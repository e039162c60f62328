/*
 * What the two state-machine walkers (fmi2_state_walk.c, fmi3_state_walk.c) share: their arguments, the last
 * message an FMU logged, and the line each walked call prints.
 *
 *   WALKER UNZIPPED_FMU MODEL_IDENTIFIER cs|me NX NZ OUTPUT INPUT INTEGER BOOLEAN
 *
 * NX and NZ are the numbers of continuous states and event indicators; OUTPUT, INPUT, INTEGER and BOOLEAN the
 * value reference of a Real output, a Real input, an Integer and a Boolean variable (-1: the FMU has none).
 * Each walker (walk()) brings a new instance to each state its interface reaches, by the shortest calling sequence the
 * standard allows, makes one call with valid arguments, and prints "STATE CALL STATUS MESSAGE", MESSAGE being
 * the last one the FMU logged during the call (or "-").  A call the binary lacks prints the status "absent".
 */
#ifndef QUADCOSIM_TEST_WALK_H
#define QUADCOSIM_TEST_WALK_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "guid.h"
#include "library.h"

/* The states, in the words of the tests (test_state_machine.py). */
enum { INSTANTIATED, INITIALIZATION_MODE, EVENT_MODE, CONTINUOUS_TIME_MODE, STEP_MODE, TERMINATED, N_STATES };
static const char *const STATES[N_STATES] = {"Instantiated", "InitializationMode", "EventMode",
                                             "ContinuousTimeMode", "StepMode", "Terminated"};

typedef struct {
    const char *folder, *identifier;
    int model_exchange;
    size_t nx, nz;
    long output, input, integer, boolean; /* value references, or -1 */
    char token[128], resources[4200];    /* the GUID or instantiation token; the resources' location */
    double *x, *z;                       /* room for the states and the event indicators */
} Walk;

static Walk w;
static char last_message[2048];

static void remember(const char *message) { snprintf(last_message, sizeof last_message, "%s", message); }

/* What a walker gives walk(): a new instance in a state (NULL after a message), one call of an entry point by its
   name, with valid arguments, and the instance's end. */
typedef struct {
    void *(*reach)(int state);
    int (*call)(void *instance, const char *name);
    void (*free_instance)(void *instance);
} Walker;

/* Read the arguments, load the binary for `platform` and each of the `n` calls `names` into `functions` (NULL:
   absent), then walk each state the interface reaches and each call but instantiation and freeing.  The
   walker's exit status: 0, 2 (usage) or 1. */
static int walk(int argc, char **argv, const char *platform, const char *token_name, const char *const names[],
                size_t n, void **functions, Walker walker) {
    char path[4096];
    Library library;
    size_t k;
    int state;
    if (argc != 10) {
        fprintf(stderr, "usage: %s UNZIPPED_FMU MODEL_IDENTIFIER cs|me NX NZ OUTPUT INPUT INTEGER BOOLEAN\n",
                argv[0]);
        return 2;
    }
    w.folder = argv[1];
    w.identifier = argv[2];
    w.model_exchange = strcmp(argv[3], "me") == 0;
    w.nx = (size_t)strtoul(argv[4], NULL, 10);
    w.nz = (size_t)strtoul(argv[5], NULL, 10);
    w.output = strtol(argv[6], NULL, 10);
    w.input = strtol(argv[7], NULL, 10);
    w.integer = strtol(argv[8], NULL, 10);
    w.boolean = strtol(argv[9], NULL, 10);
    snprintf(path, sizeof path, "%s/binaries/%s/%s" SUFFIX, w.folder, platform, w.identifier);
    if (!(library = open_library(path))) {
        fprintf(stderr, "cannot load %s: %s\n", path, load_error());
        return 1;
    }
    for (k = 0; k < n; k++) functions[k] = find(library, names[k]);
    snprintf(w.resources, sizeof w.resources, "file://%s/resources/", w.folder);
    if (!read_guid(w.folder, token_name, w.token, sizeof w.token)) return 1;
    w.x = calloc(w.nx + 1, sizeof *w.x);
    w.z = calloc(w.nz + 1, sizeof *w.z);
    for (state = 0; state < N_STATES; state++) {
        if (w.model_exchange ? state == STEP_MODE : state == EVENT_MODE || state == CONTINUOUS_TIME_MODE) continue;
        for (k = 0; k < n; k++) {
            void *instance;
            int status;
            if (strstr(names[k], "Instantiate") || strstr(names[k], "FreeInstance")) continue;
            if (!functions[k]) {
                printf("%s %s absent -\n", STATES[state], names[k]);
                continue;
            }
            if (!(instance = walker.reach(state))) return 1;
            last_message[0] = '\0';
            status = walker.call(instance, names[k]);
            printf("%s %s %d %s\n", STATES[state], names[k], status, last_message[0] ? last_message : "-");
            walker.free_instance(instance);
        }
    }
    free(w.x);
    free(w.z);
    return 0;
}

#endif
