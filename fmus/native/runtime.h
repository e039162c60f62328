/*
 * quadcosim native FMUs: an instance's life over a component's model, whatever
 * the FMI version.  runtime.c implements the instance_ functions below; fmi2.c
 * and fmi3.c are the FMI 2.0 and 3.0 entry points over them.  None of them
 * knows a model, nor what its ModelData holds: they call the model through the
 * contract of model.h.
 */
#ifndef QUADCOSIM_RUNTIME_H
#define QUADCOSIM_RUNTIME_H

#include <stddef.h>

#include "fmi_states.h"
#include "model.h"

/* -- an instance, whatever the FMI version (runtime.c) ------------------------------------------------- */

/* What an instance's calls return: the values FMI 2.0 and 3.0 both give OK and Error. */
enum { STATUS_OK = 0, STATUS_ERROR = 3 };

/* The FMI version's side (fmi2.c or fmi3.c): "fmi2" or "fmi3", and "a Real" ... in its own type names. */
extern const char FMI[];
extern const char *const KIND_NAMES[3];

/* An instance (runtime.c); `Logger` is how the version's entry points pass the importer's logger `logger` (of
   `environment`) an error message of the instance `name`. */
typedef struct Instance Instance;
typedef void (*Logger)(void (*logger)(void), void *environment, const char *name, const char *message);

/* A new instance, Instantiated, with every variable at its start value, for co-simulation or (model_exchange)
   Model Exchange; NULL if memory ran out. */
Instance *instance_new(const char *name, int model_exchange, Logger log, void (*logger)(void), void *environment);
void instance_free(Instance *i);
/* Log the message (printf's format) as an error of the instance and return STATUS_ERROR.  As FMI 3.0 (section
   2.3.1) and Reference-FMUs have it, an error leaves the instance Terminated, where only the getters, the FMU
   state functions, Reset and FreeInstance remain. */
int refuse(Instance *i, const char *format, ...);
/* STATUS_OK if the instance is in one of the states of `mask` (and of its interface), else the refusal of `call`
   naming the state it is in and the states `call` is allowed in. */
int instance_allows(Instance *i, const char *call, int mask);
/* A transition the entry point's mask has allowed: into Initialization Mode, Event Mode, Continuous-Time Mode or
   Terminated. */
void instance_enter(Instance *i, int state);
/* The start time, refused unless finite; then the end of initialisation (Event Mode or Step Mode, once the
   parameters are prepared), and Reset (back to Instantiated). */
int instance_setup(Instance *i, const char *call, double start_time);
int instance_exit_initialization(Instance *i);
void instance_reset(Instance *i);
double instance_time(const Instance *i);
/* Get or set the n variables vr, each of `kind`, as doubles. */
int instance_get(Instance *i, const char *call, const unsigned int vr[], size_t n, double values[], int kind);
int instance_set(Instance *i, const char *call, const unsigned int vr[], size_t n, const double values[], int kind);
int instance_step(Instance *i, const char *call, double t, double h);
/* Model Exchange: the time; the continuous states (get or set), their nominal values and derivatives; the event
   indicators; the event update, which says when the next time event is (INFINITY: none).  Each refuses an n
   other than the FMU's number.  Before initialisation ends, the states and what follows from them are those of
   the start values set so far. */
int instance_set_time(Instance *i, const char *call, double t);
int instance_states(Instance *i, const char *call, double x[], size_t n, int set);
int instance_nominals(Instance *i, const char *call, double x[], size_t n);
int instance_derivatives(Instance *i, const char *call, double dx[], size_t n);
int instance_event_indicators(Instance *i, const char *call, double z[], size_t n);
int instance_event_update(Instance *i, double *next_time);
/* The directional derivatives: sensitivity = J seed, for J the Jacobian of the nu unknowns (outputs, state
   derivatives) with respect to the nk knowns (inputs, states); refused unless IS_LINEAR. */
int instance_directional_derivative(Instance *i, const char *call, const unsigned int unknowns[], size_t nu,
                                    const unsigned int knowns[], size_t nk, const double seed[],
                                    double sensitivity[]);
/* The FMU states of the instance: get, set, free, and their serialised form. */
int state_get(Instance *i, const char *call, void **state);
int state_set(Instance *i, const char *call, void *state);
int state_free(Instance *i, const char *call, void **state);
int state_size(Instance *i, const char *call, void *state, size_t *size);
int state_serialize(Instance *i, const char *call, void *state, unsigned char bytes[], size_t size);
int state_deserialize(Instance *i, const char *call, const unsigned char bytes[], size_t size, void **state);

/* As Reference-FMUs do, every entry point checks its instance, its state, then its pointers, before it reads
   them: a NULL instance is an error (there is no one to tell), a call in a state its mask MASK_<call> (fmi2.c,
   fmi3.c) does not name a refusal, and so is a NULL array of n > 0 values. */
#define INSTANCE(c) \
    Instance *i = (Instance *)(c); \
    if (!i) return STATUS_ERROR
#define ENTRY(call) \
    INSTANCE(c); \
    if (instance_allows(i, #call, MASK_##call) != STATUS_OK) return STATUS_ERROR
#define NOT_NULL(pointer, call) \
    if (!(pointer)) return refuse(i, "%s is refused: its argument %s is NULL", call, #pointer)
/* The body of an Integer or Boolean get or set of either version: one value at a time, through a double.  Each
   version defines ARGUMENTS_CALL(call), with the call's name, the checks its get and set functions make of their arguments. */
#define GET_EACH(call, kind, convert) \
    size_t k; \
    ARGUMENTS_CALL(call); \
    for (k = 0; k < n; k++) { \
        double x; \
        if (instance_get(i, #call, &vr[k], 1, &x, kind) != STATUS_OK) return STATUS_ERROR; \
        values[k] = convert; \
    } \
    return STATUS_OK
#define SET_EACH(call, kind, convert) \
    size_t k; \
    ARGUMENTS_CALL(call); \
    for (k = 0; k < n; k++) { \
        double x = convert; \
        if (instance_set(i, #call, &vr[k], 1, &x, kind) != STATUS_OK) return STATUS_ERROR; \
    } \
    return STATUS_OK

#endif
