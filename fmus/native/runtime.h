/*
 * quadcosim native FMUs: the FMI 2.0 co-simulation plumbing shared by every
 * component.  model.h and model.c are generated per component by
 * fmus/native/__init__.py from the Python model; this file and runtime.c
 * know nothing of the mathematics.
 */
#ifndef QUADCOSIM_RUNTIME_H
#define QUADCOSIM_RUNTIME_H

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
    int baked;             /* the value is compiled into the model's matrices */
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

/* Generated: the initial state, the outputs in declaration order, one step. */
void model_start(State *s);
void model_outputs(State *s, double *out);
void model_advance(State *s, double h);

/* Helpers for the generated code. */
void matvec(int rows, int cols, const double *M, const double *z, double *out);
void noise_start(State *s, double variance, double sample_time, double seed);
const double *noise_at(State *s, double t, double variance, double sample_time);

#endif
