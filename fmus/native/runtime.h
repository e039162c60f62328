/*
 * quadcosim native FMUs: the contract between a component's model and the
 * instance's life that every component and both FMI versions share.
 *
 * A component's model is a C file of this folder (plant.c, estimator.c, ...)
 * that implements the model_ functions below; its discrete state, beyond the
 * continuous states s->x, is its own ModelData (s->m), declared in the header
 * that model.h includes (admittance_data.h, vehicle_data.h, ...).  model.h and
 * model_equations.h are generated per component by fmus/native/generate.py
 * from the component's declaration and fmus/model.py.  runtime.c implements an
 * instance's life (the instance_ functions below) whatever the FMI version, and
 * fmi2.c and fmi3.c are the FMI 2.0 and 3.0 entry points over it: none of them
 * knows a model, nor what its ModelData holds.
 */
#ifndef QUADCOSIM_RUNTIME_H
#define QUADCOSIM_RUNTIME_H

#include <stddef.h>
#include <stdint.h>

#include "model.h"

enum { REAL, INTEGER, BOOLEAN };
enum { PARAMETER, INPUT, OUTPUT };
enum { FINITE, POSITIVE, NON_NEGATIVE };

typedef struct {
    const char *name;
    int type;
    int causality;
    int rule;              /* for parameters: FINITE, POSITIVE or NON_NEGATIVE */
    int tunable;           /* a parameter that may change after initialisation */
    double start;
    int choices;           /* > 0: an Integer that must be in 0 .. choices - 1 */
    const char *choices_text;
    int output;            /* for outputs: the index in model_outputs */
} Variable;

/* Everything an instance computes with: plain data, so a state copy is a memcpy, and its size the model's own. */
typedef struct {
    double v[N_VARIABLES];  /* every variable by value reference; outputs unused */
    double x[N_STATES > 0 ? N_STATES : 1];
    double time, start_time;
    int initialized;
    int model_exchange; /* the instance was instantiated for Model Exchange */
    ModelData m;        /* the model's discrete state: its own, which only its C file reads */
} State;

extern const Variable VARIABLES[N_VARIABLES];
/* The value references: the variables, then the N_STATES continuous states, their derivatives, and the
   N_EVENT_INDICATORS event indicators. */
#define N_REFERENCES (N_VARIABLES + 2 * N_STATES + N_EVENT_INDICATORS)
/* Pairs of parameters (value references) that must be in order: the first <= the second. */
extern const int N_ORDERED;
extern const int ORDERED[][2];

/*
 * What a component's model computes from its fixed parameters (matrices, a
 * gain), once they are all set; each component's C file defines it and sets
 * DERIVED_SIZE = sizeof(Derived).  Tunable parameters are read from the State.
 */
typedef struct Derived Derived;
extern const size_t DERIVED_SIZE;

/* The Derived of the parameters in s->v, each admissible on its own: 1, or 0 with the refusal in message. */
int model_prepare(const State *s, Derived *d, char *message, size_t size);
/* Discretise for a communication step h; called before the first step of each new h. 0 if memory ran out. */
int model_discretize(const State *s, Derived *d, double h);
/* The initial state; the outputs in declaration order; one step of length h. */
void model_start(State *s, const Derived *d);
void model_outputs(State *s, const Derived *d, double *out);
void model_advance(State *s, const Derived *d, double h);
/*
 * Model Exchange.  The derivative dx of the states s->x at s->time with the inputs as they are (N_STATES > 0);
 * the N_EVENT_INDICATORS event indicators z, whose sign changes are the state events; and, where
 * HAS_TIME_EVENTS, the event at s->time: it updates the discrete state and returns the next time event (INFINITY
 * if none).
 */
#if N_STATES > 0
void model_derivatives(State *s, const Derived *d, double *dx);
#endif
#if N_EVENT_INDICATORS > 0
void model_event_indicators(State *s, const Derived *d, double *z);
#endif
#if HAS_TIME_EVENTS
double model_event(State *s, const Derived *d);
#endif
/*
 * Directional derivatives, where IS_LINEAR: the outputs and derivatives are linear in the inputs and states
 * while the discrete state is held.  `seed` is a copy of s whose inputs and states hold a seed (the other
 * inputs 0); model_seed holds s's discrete state in it, and drops the terms that depend on neither (the noise),
 * so that model_outputs and model_derivatives of the seed are the Jacobian's product with it.
 */
#if IS_LINEAR
void model_seed(State *seed, const State *s);
#endif
/* Where the model's data says HAS_STEP_CHECK: whether a step from t over h may be taken, before anything of it is
   done; 0 with the refusal in message if not. */
#ifdef HAS_STEP_CHECK
int model_check_step(const State *s, double t, double h, char *message, size_t size);
#endif

/* Helpers for the models. */
#define V(name) (s->v[VR_##name])
void matvec(int rows, int cols, const double *M, const double *z, double *out);
/* x <- [Phi Gamma] (x, u) for the n states s->x and the inputs u = the variables `inputs` (m of them) */
void advance_linear(State *s, int n, const double *step, const int *inputs, int m);
/* dx = A x + B z for the n states s->x and the m values z */
void linear_derivative(const State *s, int n, const double *A, const double *B, const double *z, int m, double *dx);
/* z: the m variables `inputs`, as doubles */
void gather(const State *s, const int *inputs, int m, double *z);
/* linear_derivative with z the m variables `inputs` */
void linear_derivative_of(const State *s, int n, const double *A, const double *B, const int *inputs, int m,
                          double *dx);
void format_real(double x, char *buf, size_t size); /* as Python's repr */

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

/* A new instance with every variable at its start value, for co-simulation or (model_exchange) Model Exchange;
   NULL if memory ran out. */
Instance *instance_new(const char *name, int model_exchange, Logger log, void (*logger)(void), void *environment);
void instance_free(Instance *i);
/* Log the message (printf's format) as an error of the instance and return STATUS_ERROR. */
int refuse(Instance *i, const char *format, ...);
int instance_setup(Instance *i, const char *call, double start_time);
int instance_enter_initialization(Instance *i, const char *call);
int instance_exit_initialization(Instance *i, const char *call);
void instance_terminate(Instance *i);
void instance_reset(Instance *i);
double instance_time(const Instance *i);
/* Get or set the n variables vr, each of `kind`, as doubles. */
int instance_get(Instance *i, const char *call, const unsigned int vr[], size_t n, double values[], int kind);
int instance_set(Instance *i, const char *call, const unsigned int vr[], size_t n, const double values[], int kind);
int instance_step(Instance *i, const char *call, double t, double h);
/* Model Exchange: the time; the continuous states (get or set), their nominal values and derivatives; the event
   indicators; the event update, which says when the next time event is (INFINITY: none).  Each refuses a co-simulation instance, and an n other than the FMU's number. */
int instance_set_time(Instance *i, const char *call, double t);
int instance_states(Instance *i, const char *call, double x[], size_t n, int set);
int instance_nominals(Instance *i, const char *call, double x[], size_t n);
int instance_derivatives(Instance *i, const char *call, double dx[], size_t n);
int instance_event_indicators(Instance *i, const char *call, double z[], size_t n);
int instance_event_update(Instance *i, const char *call, double *next_time);
/* The directional derivatives: sensitivity = J seed, for J the Jacobian of the nu unknowns (outputs, state
   derivatives) with respect to the nk knowns (inputs, states); refused unless IS_LINEAR. */
int instance_directional_derivative(Instance *i, const char *call, const unsigned int unknowns[], size_t nu,
                                    const unsigned int knowns[], size_t nk, const double seed[],
                                    double sensitivity[]);
/* STATUS_ERROR, and the refusal of `call`, unless the instance was instantiated for Model Exchange. */
int instance_model_exchange(Instance *i, const char *call);
/* The FMU states of the instance: get, set, free, and their serialised form. */
int state_get(Instance *i, const char *call, void **state);
int state_set(Instance *i, const char *call, void *state);
int state_free(Instance *i, const char *call, void **state);
int state_size(Instance *i, const char *call, void *state, size_t *size);
int state_serialize(Instance *i, const char *call, void *state, unsigned char bytes[], size_t size);
int state_deserialize(Instance *i, const char *call, const unsigned char bytes[], size_t size, void **state);

/* As Reference-FMUs do, every entry point checks its instance, then its pointers, before it reads them: a NULL
   instance is an error (there is no one to tell), a NULL array of n > 0 values a refusal naming the call. */
#define INSTANCE(c) \
    Instance *i = (Instance *)(c); \
    if (!i) return STATUS_ERROR
#define NOT_NULL(pointer, call) \
    if (!(pointer)) return refuse(i, "%s is refused: its argument %s is NULL", call, #pointer)
/* The body of an Integer or Boolean get or set of either version: one value at a time, through a double.  Each
   version defines ARGUMENTS_CALL(call), the checks its get and set functions make of their arguments. */
#define GET_EACH(call, kind, convert) \
    size_t k; \
    ARGUMENTS_CALL(call); \
    for (k = 0; k < n; k++) { \
        double x; \
        if (instance_get(i, call, &vr[k], 1, &x, kind) != STATUS_OK) return STATUS_ERROR; \
        values[k] = convert; \
    } \
    return STATUS_OK
#define SET_EACH(call, kind, convert) \
    size_t k; \
    ARGUMENTS_CALL(call); \
    for (k = 0; k < n; k++) { \
        double x = convert; \
        if (instance_set(i, call, &vr[k], 1, &x, kind) != STATUS_OK) return STATUS_ERROR; \
    } \
    return STATUS_OK

#endif
