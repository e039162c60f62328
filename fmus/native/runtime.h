/*
 * quadcosim native FMUs: the FMI 2.0 co-simulation plumbing shared by every
 * component.  Each component's model is a C file of this folder (plant.c,
 * estimator.c, ...) that implements the model_ functions below; model.h and
 * model_equations.h are generated per component by fmus/native/__init__.py
 * from fmus/model.py.  This file and runtime.c know nothing of the mathematics.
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

/* Everything an instance computes with: plain data, so a state copy is a memcpy. */
typedef struct {
    double v[N_VARIABLES];  /* every variable by value reference; outputs unused */
    double x[N_STATES > 0 ? N_STATES : 1];
    double time, start_time;
    int initialized;
    /* measurement noise, held over each sample period */
    uint64_t rng;
    int64_t noise_index;
    double noise_sample_time; /* 0: this FMU draws no noise */
    double noise[6];
    /* the dwell switch of the admittance */
    int switch_on;
    double elapsed;
} State;

extern const Variable VARIABLES[N_VARIABLES];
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

/* Helpers for the models. */
#define V(name) (s->v[VR_##name])
void matvec(int rows, int cols, const double *M, const double *z, double *out);
/* x <- [Phi Gamma] (x, u) for the n states s->x and the inputs u = the variables `inputs` (m of them) */
void advance_linear(State *s, int n, const double *step, const int *inputs, int m);
void format_real(double x, char *buf, size_t size); /* as Python's repr */
/* variance: {position [m2], attitude [rad2]} */
void noise_start(State *s, const double variance[2], double sample_time, double seed);
const double *noise_at(State *s, double t, const double variance[2], double sample_time);

#endif
