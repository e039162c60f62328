/*
 * quadcosim native FMUs: the contract a component's model implements, and all
 * of it that its author reads.
 *
 * A component's model is a C file of this folder (plant.c, estimator.c, ...)
 * that implements the model_ functions below.  It computes with the instance's
 * State: the variables, the continuous states s->x, the time, and its own
 * discrete state s->m, its ModelData, declared in a header of its own that
 * config.h includes (admittance_data.h, vehicle_data.h, ...; no_model_data.h
 * for none).  config.h and model_equations.h are generated per component by
 * fmus/native/generate.py from the component's declaration and fmus/model.py.
 * The instance's life over the model is runtime.h's.
 */
#ifndef QUADCOSIM_MODEL_H
#define QUADCOSIM_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"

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
    int state;          /* of the FMI state machine (runtime.h): restored with the rest */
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
/*
 * A matrix as its nonzero entries, row by row (compressed sparse rows), in storage of the model's Derived
 * (SPARSE_STORAGE).  Model Exchange evaluates the derivatives and outputs many times a step, and the models'
 * matrices are mostly zeros (the plant's A and B: 24 nonzero entries of 330).  Skipping a zero entry drops a
 * term that is +0 or -0, which leaves a sum of finite terms bit for bit what it was: the product equals matvec's.
 */
typedef struct {
    int rows;
    int *start;     /* row i's entries are start[i] .. start[i + 1] - 1 */
    int *column;
    double *value;
} Sparse;
/* The members of a Derived that hold the Sparse `name` of a rows x cols matrix, and how it is filled from the
   dense M. */
#define SPARSE_STORAGE(name, rows, cols) \
    Sparse name; \
    int name##_start[(rows) + 1], name##_column[(rows) * (cols)]; \
    double name##_value[(rows) * (cols)]
#define SPARSE_OF(d, name, rows, cols, M) \
    sparse_of((rows), (cols), (M), &(d)->name, (d)->name##_start, (d)->name##_column, (d)->name##_value)
void sparse_of(int rows, int cols, const double *M, Sparse *S, int *start, int *column, double *value);
/* out = S z */
void sparse_product(const Sparse *S, const double *z, double *out);
/* dx = A x + B z for the states s->x (A's rows of them) and the values z */
void linear_derivative(const State *s, const Sparse *A, const Sparse *B, const double *z, double *dx);
/* z: the m variables `inputs`, as doubles */
void gather(const State *s, const int *inputs, int m, double *z);
/* linear_derivative with z the m variables `inputs` */
void linear_derivative_of(const State *s, const Sparse *A, const Sparse *B, const int *inputs, int m, double *dx);
void format_real(double x, char *buf, size_t size); /* as Python's repr */
/* model.time_tolerance: how close to an instant near time t, counted from `origin`, another counts as it: `floor`,
   or TIME_ULPS units in the last place of t or of the origin, whichever is further from 0 */
double time_tolerance(double t, double floor, double origin);

#endif
