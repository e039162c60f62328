/*
 * quadcosim native FMUs: an instance's life over the generated model, whatever
 * the FMI version (see runtime.h; fmi2.c and fmi3.c call it).  Behaviour
 * follows the pythonfmu FMUs: refusals of bad parameters and of non-finite
 * inputs are errors with a message naming the variable and its value.  Every
 * parameter can be set until initialisation ends, and the tunable ones after
 * it; any step size is taken.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime.h"
#include "saved_states.h"

#define STATE_MAGIC 0x71636f73696d3031ULL

struct Instance {
    State s;
    char name[256];
    Logger log;
    void (*logger)(void);
    void *environment;
    SavedStates saved;
    /* model_prepare's results for the parameters in s, while prepared; discretised for step h */
    Derived *derived;
    int prepared;
    double h;
    int inputs[N_VARIABLES]; /* the value references of the inputs, which every evaluation checks */
    int n_inputs;
};

/* A serialised state: STATE_MAGIC, MODEL_DIGEST (this FMU's sources), the State's checksum, then the State. */
#define HEADER_WORDS 3
#define SERIALIZED_SIZE (HEADER_WORDS * sizeof(uint64_t) + sizeof(State))

/* FNV-1a, to recognise a corrupted serialised state. */
static uint64_t checksum(const void *data, size_t size) {
    const unsigned char *byte = data;
    uint64_t hash = 0xcbf29ce484222325ULL;
    size_t k;
    for (k = 0; k < size; k++) hash = (hash ^ byte[k]) * 0x100000001b3ULL;
    return hash;
}

/* Python's repr of a float, so that messages read as the pythonfmu FMUs' do. */
void format_real(double x, char *buf, size_t size) {
    int digits, exponent;
    if (isnan(x)) { snprintf(buf, size, "nan"); return; }
    if (isinf(x)) { snprintf(buf, size, x > 0 ? "inf" : "-inf"); return; }
    for (digits = 1; digits < 17; digits++) {
        snprintf(buf, size, "%.*e", digits - 1, x);
        if (strtod(buf, NULL) == x) break;
    }
    snprintf(buf, size, "%.*e", digits - 1, x);
    exponent = atoi(strchr(buf, 'e') + 1);
    if (exponent >= -4 && exponent < 16) {
        int decimals = digits - 1 - exponent;
        snprintf(buf, size, "%.*f", decimals > 0 ? decimals : 0, x);
        if (!strchr(buf, '.')) strncat(buf, ".0", size - strlen(buf) - 1);
    }
}

int refuse(Instance *i, const char *format, ...) {
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (i->logger) i->log(i->logger, i->environment, i->name, message);
    i->s.state = TERMINATED;
    return STATUS_ERROR;
}

int instance_allows(Instance *i, const char *call, int mask) {
    char message[512];
    if (!state_refusal(i->s.state, i->s.model_exchange, FMI, call, mask, message, sizeof message))
        return STATUS_OK;
    return refuse(i, "%s", message);
}

void instance_enter(Instance *i, int state) { i->s.state = state; }

void matvec(int rows, int cols, const double *M, const double *z, double *out) {
    int i, j;
    for (i = 0; i < rows; i++) {
        double sum = 0.0;
        for (j = 0; j < cols; j++) sum += M[i * cols + j] * z[j];
        out[i] = sum;
    }
}

void gather(const State *s, const int *inputs, int m, double *z) {
    int i;
    for (i = 0; i < m; i++) z[i] = s->v[inputs[i]];
}

void advance_linear(State *s, int n, const double *step, const int *inputs, int m) {
    double z[N_STATES + N_VARIABLES], next[N_STATES > 0 ? N_STATES : 1];
    memcpy(z, s->x, sizeof(double) * n);
    gather(s, inputs, m, z + n);
    matvec(n, n + m, step, z, next);
    memcpy(s->x, next, sizeof(double) * n);
}

double time_tolerance(double t, double floor, double origin) {
    const double magnitude = fmax(fabs(t), fabs(origin));
    return fmax(floor, TIME_ULPS * (nextafter(magnitude, INFINITY) - magnitude));
}

void sparse_of(int rows, int cols, const double *M, Sparse *S, int *start, int *column, double *value) {
    int i, j, n = 0;
    S->rows = rows;
    S->start = start;
    S->column = column;
    S->value = value;
    for (i = 0; i < rows; i++) {
        start[i] = n;
        for (j = 0; j < cols; j++) {
            if (M[i * cols + j] == 0.0) continue;
            column[n] = j;
            value[n++] = M[i * cols + j];
        }
    }
    start[rows] = n;
}

void sparse_product(const Sparse *S, const double *z, double *out) {
    int i, k;
    for (i = 0; i < S->rows; i++) {
        double sum = 0.0;
        for (k = S->start[i]; k < S->start[i + 1]; k++) sum += S->value[k] * z[S->column[k]];
        out[i] = sum;
    }
}

void linear_derivative(const State *s, const Sparse *A, const Sparse *B, const double *z, double *dx) {
    double forced[N_STATES > 0 ? N_STATES : 1];
    int i;
    sparse_product(A, s->x, dx);
    sparse_product(B, z, forced);
    for (i = 0; i < A->rows; i++) dx[i] += forced[i];
}

void linear_derivative_of(const State *s, const Sparse *A, const Sparse *B, const int *inputs, int m, double *dx) {
    double z[N_VARIABLES];
    gather(s, inputs, m, z);
    linear_derivative(s, A, B, z, dx);
}

/* Parameter v = x, refused unless admissible. */
static int check(Instance *c, const Variable *v, double x) {
    const char *rule = NULL;
    char value[64];
    if (v->type == INTEGER && v->choices > 0 && (x < 0 || x >= v->choices)) {
        return refuse(c, "parameter %s = %.0f is refused: it must be one of %s", v->name, x, v->choices_text);
    }
    if (v->type == BOOLEAN) return STATUS_OK;
    if (!isfinite(x)) rule = "it must be finite";
    else if (v->rule == POSITIVE && !(x > 0)) rule = "it must be > 0";
    else if (v->rule == NON_NEGATIVE && !(x >= 0)) rule = "it must be >= 0";
    if (!rule) return STATUS_OK;
    if (v->type == INTEGER) return refuse(c, "parameter %s = %.0f is refused: %s", v->name, x, rule);
    format_real(x, value, sizeof value);
    return refuse(c, "parameter %s = %s is refused: %s", v->name, value, rule);
}

/* The first pair of parameters out of order, refused; STATUS_OK if none is. */
static int check_order(Instance *c) {
    int k;
    char first[64], second[64];
    for (k = 0; k < N_ORDERED; k++) {
        double a = c->s.v[ORDERED[k][0]], b = c->s.v[ORDERED[k][1]];
        if (a <= b) continue;
        format_real(a, first, sizeof first);
        format_real(b, second, sizeof second);
        return refuse(c, "parameter %s = %s is refused: it must be >= %s = %s", VARIABLES[ORDERED[k][1]].name, second,
                      VARIABLES[ORDERED[k][0]].name, first);
    }
    return STATUS_OK;
}

/* The first inadmissible parameter, refused; STATUS_OK if all are admissible. */
static int validate(Instance *c) {
    int vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const Variable *v = &VARIABLES[vr];
        if (v->causality == PARAMETER && check(c, v, c->s.v[vr]) != STATUS_OK) return STATUS_ERROR;
    }
    return check_order(c);
}

/* Validate the parameters and compute what they determine, unless that is done. */
static int prepare(Instance *c) {
    char message[1024];
    if (c->prepared) return STATUS_OK;
    if (validate(c) != STATUS_OK) return STATUS_ERROR;
    if (!model_prepare(&c->s, c->derived, message, sizeof message)) return refuse(c, "%s", message);
    c->prepared = 1;
    c->h = 0.0; /* no step is discretised yet */
    return STATUS_OK;
}


static void reset(Instance *c) {
    const int model_exchange = c->s.model_exchange;
    int vr;
    memset(&c->s, 0, sizeof c->s);
    c->s.model_exchange = model_exchange;
    c->s.state = INSTANTIATED;
    c->prepared = 0;
    for (vr = 0; vr < N_VARIABLES; vr++) c->s.v[vr] = VARIABLES[vr].start;
}

Instance *instance_new(const char *name, int model_exchange, Logger log, void (*logger)(void), void *environment) {
    Instance *c = calloc(1, sizeof *c);
    int vr;
    if (!c) return NULL;
    c->derived = calloc(1, DERIVED_SIZE);
    if (!c->derived) {
        free(c);
        return NULL;
    }
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->log = log;
    c->logger = logger;
    c->environment = environment;
    c->s.model_exchange = model_exchange;
    for (vr = 0; vr < N_VARIABLES; vr++)
        if (VARIABLES[vr].causality == INPUT) c->inputs[c->n_inputs++] = vr;
    reset(c);
    return c;
}

void instance_free(Instance *i) {
    size_t k;
    if (!i) return;
    for (k = 0; k < i->saved.n; k++) free(i->saved.items[k]);
    free(i->saved.items);
    free(i->derived);
    free(i);
}

int instance_setup(Instance *i, const char *call, double start_time) {
    char value[64];
    if (!isfinite(start_time)) {
        format_real(start_time, value, sizeof value);
        return refuse(i, "%s is refused: start time %s must be finite", call, value);
    }
    i->s.time = i->s.start_time = start_time;
    return STATUS_OK;
}

int instance_exit_initialization(Instance *i) {
    if (prepare(i) != STATUS_OK) return STATUS_ERROR;
    model_start(&i->s, i->derived);
    i->s.state = i->s.model_exchange ? EVENT_MODE : STEP_MODE;
    return STATUS_OK;
}


void instance_reset(Instance *i) { reset(i); }

double instance_time(const Instance *i) { return i->s.time; }

/* The value references of the continuous states, their derivatives and the event indicators, which follow the
   variables'. */
#define IS_LOCAL_REFERENCE(vr) ((vr) >= N_VARIABLES && (vr) < N_REFERENCES)

/* Whether initialisation has not ended: the instance is Instantiated or in Initialization Mode. */
#define BEFORE_INITIALIZED(c) ((c)->s.state & (INSTANTIATED | INITIALIZATION_MODE))

/* The State that outputs, states and derivatives are of: the instance's, or before initialisation ends, `trial`,
   started from the values set so far.  NULL (a refusal) if the parameters are not admissible. */
static State *evaluated(Instance *c, State *trial) {
    if (prepare(c) != STATUS_OK) return NULL;
    if (!BEFORE_INITIALIZED(c)) return &c->s;
    *trial = c->s;
    model_start(trial, c->derived);
    return trial;
}

/* STATUS_ERROR (and a refusal of `call`) unless every reference names a variable of `kind`. */
static int check_references(Instance *c, const char *call, const unsigned int vr[], size_t n, int kind) {
    size_t k;
    for (k = 0; k < n; k++)
        if (IS_LOCAL_REFERENCE(vr[k]) ? kind != REAL : vr[k] >= N_VARIABLES || VARIABLES[vr[k]].type != kind)
            return refuse(c, "%s is refused: value reference %u is not %s variable of this FMU", call, vr[k],
                          KIND_NAMES[kind]);
    return STATUS_OK;
}

int instance_get(Instance *c, const char *call, const unsigned int vr[], size_t n, double values[], int kind) {
    double out[N_OUTPUTS > 0 ? N_OUTPUTS : 1];
#if N_STATES > 0
    double dx[N_STATES];
    int derivatives = 0;
#endif
#if N_EVENT_INDICATORS > 0
    double z[N_EVENT_INDICATORS];
    int indicators = 0;
#endif
    State trial;
    State *now = NULL; /* what the outputs, states and derivatives are of, once needed */
    size_t k;
    int outputs = 0;
    if (check_references(c, call, vr, n, kind) != STATUS_OK) return STATUS_ERROR;
    for (k = 0; k < n; k++) {
        const unsigned int r = vr[k];
        if (r < N_VARIABLES && VARIABLES[r].causality != OUTPUT) {
            values[k] = c->s.v[r];
            continue;
        }
        if (!now && !(now = evaluated(c, &trial))) return STATUS_ERROR;
        if (r < N_VARIABLES) {
            if (!outputs) model_outputs(now, c->derived, out);
            outputs = 1;
            values[k] = out[VARIABLES[r].output];
        }
#if N_STATES > 0 /* else no reference names a state (check_references) */
        else if (r < N_VARIABLES + N_STATES) {
            values[k] = now->x[r - N_VARIABLES];
        } else if (r < N_VARIABLES + 2 * N_STATES) {
            if (!derivatives) model_derivatives(now, c->derived, dx);
            derivatives = 1;
            values[k] = dx[r - N_VARIABLES - N_STATES];
        }
#endif
#if N_EVENT_INDICATORS > 0
        else {
            if (!indicators) model_event_indicators(now, c->derived, z);
            indicators = 1;
            values[k] = z[r - N_VARIABLES - 2 * N_STATES];
        }
#endif
    }
    return STATUS_OK;
}

int instance_set(Instance *c, const char *call, const unsigned int vr[], size_t n, const double values[], int kind) {
    size_t k;
    char value[64];
    if (check_references(c, call, vr, n, kind) != STATUS_OK) return STATUS_ERROR;
    for (k = 0; k < n; k++) {
        const Variable *v = &VARIABLES[vr[k]];
        if (IS_LOCAL_REFERENCE(vr[k]))
            return refuse(c, "%s is refused: value reference %u is a continuous state, its derivative or an event "
                          "indicator, which cannot be set (Model Exchange sets the states with "
                          "%sSetContinuousStates)", call, vr[k], FMI);
        if (v->causality == OUTPUT) return refuse(c, "output %s cannot be set", v->name);
        if (v->causality == PARAMETER) {
            if (c->s.state == CONTINUOUS_TIME_MODE) /* FMI: only inputs change between events */
                return refuse(c, "%s is refused: parameter %s cannot be set in Continuous-Time Mode, only in Event "
                              "Mode", call, v->name);
            if (!BEFORE_INITIALIZED(c)) { /* checked now: no later call would */
                if (!v->tunable) {
                    format_real(values[k], value, sizeof value);
                    return refuse(c, "parameter %s = %s is refused: %s is fixed once initialisation has ended",
                                  v->name, value, v->name);
                }
                if (check(c, v, values[k]) != STATUS_OK) return STATUS_ERROR;
            } else {
                c->prepared = 0; /* model_prepare reads the fixed parameters */
            }
        }
        c->s.v[vr[k]] = values[k];
    }
    return STATUS_OK;
}

/* The tunable parameters (which may have changed since initialisation) in order, and the inputs finite at t. */
static int check_inputs(Instance *i, double t) {
    char value[64], at[64];
    int k;
    if (check_order(i) != STATUS_OK) return STATUS_ERROR;
    for (k = 0; k < i->n_inputs; k++) {
        const int vr = i->inputs[k];
        if (!isfinite(i->s.v[vr])) {
            format_real(i->s.v[vr], value, sizeof value);
            format_real(t, at, sizeof at);
            return refuse(i, "input %s = %s at t = %s is refused: it must be finite", VARIABLES[vr].name, value, at);
        }
    }
    return STATUS_OK;
}

int instance_step(Instance *i, const char *call, double t, double h) {
    char value[64], at[64];
    /* values are formatted only for a message: Python's repr costs microseconds */
    if (!isfinite(t)) {
        format_real(t, at, sizeof at);
        return refuse(i, "communication point %s is refused: it must be finite", at);
    }
    if (fabs(t - i->s.time) > time_tolerance(t, EDGE_TOLERANCE, i->s.time)) {
        format_real(t, at, sizeof at);
        format_real(i->s.time, value, sizeof value);
        return refuse(i, "communication point %s is refused: the FMU is at t = %s, where its last step ended (or "
                      "its initialisation)", at, value);
    }
    if (!(h > 0) || !isfinite(h)) {
        format_real(h, value, sizeof value);
        return refuse(i, "communication step size %s is refused: it must be > 0", value);
    }
    if (check_inputs(i, t) != STATUS_OK) return STATUS_ERROR;
#ifdef HAS_STEP_CHECK
    {
        char message[1024];
        if (!model_check_step(&i->s, t, h, message, sizeof message)) return refuse(i, "%s", message);
    }
#endif
    if (prepare(i) != STATUS_OK) return STATUS_ERROR; /* after a state was set, again */
    if (h != i->h) {
        if (!model_discretize(&i->s, i->derived, h)) return refuse(i, "out of memory");
        i->h = h;
    }
    model_advance(&i->s, i->derived, h);
    i->s.time = t + h;
    return STATUS_OK;
}

/* -- Directional derivatives ---------------------------------------------------------------------------- */

#define IS_INPUT(vr) ((vr) < N_VARIABLES && VARIABLES[vr].causality == INPUT)
#define IS_OUTPUT(vr) ((vr) < N_VARIABLES && VARIABLES[vr].causality == OUTPUT)
#define IS_STATE(vr) ((vr) >= N_VARIABLES && (vr) < N_VARIABLES + N_STATES)
#define IS_DERIVATIVE(vr) ((vr) >= N_VARIABLES + N_STATES && (vr) < N_VARIABLES + 2 * N_STATES)

int instance_directional_derivative(Instance *i, const char *call, const unsigned int unknowns[], size_t nu,
                                    const unsigned int knowns[], size_t nk, const double seed[],
                                    double sensitivity[]) {
#if IS_LINEAR
    double out[N_OUTPUTS > 0 ? N_OUTPUTS : 1], dx[N_STATES > 0 ? N_STATES : 1] = {0.0};
    char value[64];
    State v, trial;
    const State *now;
    size_t k;
    unsigned int r;
    for (k = 0; k < nk; k++) {
        if (!IS_INPUT(knowns[k]) && !IS_STATE(knowns[k]))
            return refuse(i, "%s is refused: known %u is not an input or a continuous state of this FMU", call,
                          knowns[k]);
        if (!isfinite(seed[k])) {
            format_real(seed[k], value, sizeof value);
            return refuse(i, "%s is refused: seed %zu = %s must be finite", call, k, value);
        }
    }
    for (k = 0; k < nu; k++)
        if (!IS_OUTPUT(unknowns[k]) && !IS_DERIVATIVE(unknowns[k]))
            return refuse(i, "%s is refused: unknown %u is not an output or a state derivative of this FMU", call,
                          unknowns[k]);
    if (!(now = evaluated(i, &trial))) return STATUS_ERROR;
    v = *now;
    for (r = 0; r < N_VARIABLES; r++)
        if (IS_INPUT(r)) v.v[r] = 0.0;
    memset(v.x, 0, sizeof v.x);
    for (k = 0; k < nk; k++) { /* a known named twice takes the sum of its seeds */
        if (IS_INPUT(knowns[k])) v.v[knowns[k]] += seed[k];
        else v.x[knowns[k] - N_VARIABLES] += seed[k];
    }
    model_seed(&v, now);
    model_outputs(&v, i->derived, out);
#if N_STATES > 0
    model_derivatives(&v, i->derived, dx);
#endif
    for (k = 0; k < nu; k++)
        sensitivity[k] = IS_OUTPUT(unknowns[k]) ? out[VARIABLES[unknowns[k]].output]
                                                    : dx[unknowns[k] - N_VARIABLES - N_STATES];
    return STATUS_OK;
#else
    (void)unknowns; (void)nu; (void)knowns; (void)nk; (void)seed; (void)sensitivity;
    return refuse(i, "%s is not supported by this FMU: its outputs and derivatives are not linear", call);
#endif
}

/* -- Model Exchange ------------------------------------------------------------------------------------------ */

/* STATUS_ERROR, and the refusal of `call`, unless it passes n values of the `expected` that the FMU has. */
static int check_count(Instance *i, const char *call, size_t n, size_t expected, const char *what) {
    if (n != expected) return refuse(i, "%s is refused: n = %zu, and this FMU has %zu %s", call, n, expected, what);
    return STATUS_OK;
}

/* The State of a call that reads n values of which the FMU has `expected` (see `evaluated`); NULL if refused. */
static State *counted(Instance *i, const char *call, size_t n, size_t expected, const char *what, State *trial) {
    if (check_count(i, call, n, expected, what) != STATUS_OK) return NULL;
    return evaluated(i, trial); /* after a state was set, prepared again */
}

int instance_set_time(Instance *i, const char *call, double t) {
    char at[64];
    if (!isfinite(t)) {
        format_real(t, at, sizeof at);
        return refuse(i, "%s is refused: time %s must be finite", call, at);
    }
    i->s.time = t;
    return STATUS_OK;
}

int instance_states(Instance *i, const char *call, double x[], size_t n, int set) {
    char value[64];
    size_t k;
    State trial;
    const State *now = counted(i, call, n, N_STATES, "continuous states", &trial);
    if (!now) return STATUS_ERROR;
    for (k = 0; k < n && set; k++) {
        if (!isfinite(x[k])) {
            format_real(x[k], value, sizeof value);
            return refuse(i, "%s is refused: continuous state %zu = %s must be finite", call, k, value);
        }
    }
    for (k = 0; k < n; k++) {
        if (set) i->s.x[k] = x[k]; /* in Continuous-Time Mode alone (the masks), where now is the instance's */
        else x[k] = now->x[k];
    }
    return STATUS_OK;
}

int instance_nominals(Instance *i, const char *call, double x[], size_t n) {
    size_t k;
    if (check_count(i, call, n, N_STATES, "continuous states") != STATUS_OK) return STATUS_ERROR;
    for (k = 0; k < n; k++) x[k] = 1.0;
    return STATUS_OK;
}

int instance_derivatives(Instance *i, const char *call, double dx[], size_t n) {
    State trial, *now = counted(i, call, n, N_STATES, "continuous states", &trial);
    if (!now || check_inputs(i, now->time) != STATUS_OK) return STATUS_ERROR;
#if N_STATES > 0
    model_derivatives(now, i->derived, dx);
#else
    (void)dx;
#endif
    return STATUS_OK;
}

int instance_event_indicators(Instance *i, const char *call, double z[], size_t n) {
    State trial, *now = counted(i, call, n, N_EVENT_INDICATORS, "event indicators", &trial);
    if (!now) return STATUS_ERROR;
#if N_EVENT_INDICATORS > 0
    model_event_indicators(now, i->derived, z);
#else
    (void)z;
#endif
    return STATUS_OK;
}

int instance_event_update(Instance *i, double *next_time) {
    if (prepare(i) != STATUS_OK) return STATUS_ERROR; /* after a state was set, again */
    if (check_inputs(i, i->s.time) != STATUS_OK) return STATUS_ERROR;
#ifdef HAS_STEP_CHECK
    { /* what a step to now would be refused for (a time too far for the noise clock, or too many samples) */
        char message[1024];
        if (!model_check_step(&i->s, i->s.time, 0.0, message, sizeof message)) return refuse(i, "%s", message);
    }
#endif
#if HAS_TIME_EVENTS
    *next_time = model_event(&i->s, i->derived);
#else
    *next_time = INFINITY;
#endif
    return STATUS_OK;
}

static int refuse_state(Instance *c, const char *call) {
    return refuse(c, "%s is refused: the FMU state was not made by this instance (or was freed)", call);
}

int state_get(Instance *i, const char *call, void **state) {
    State *copy;
    NOT_NULL(state, call);
    copy = *state;
    if (copy && !saved_has(&i->saved, copy)) return refuse_state(i, call);
    if (!copy) {
        copy = malloc(sizeof *copy);
        if (!copy || !saved_add(&i->saved, copy)) {
            free(copy);
            return refuse(i, "out of memory");
        }
    }
    *copy = i->s;
    *state = copy;
    return STATUS_OK;
}

int state_set(Instance *i, const char *call, void *state) {
    if (!saved_has(&i->saved, state)) return refuse_state(i, call);
    i->s = *(State *)state;
    i->prepared = 0; /* the state may hold other parameters */
    return STATUS_OK;
}

int state_free(Instance *i, const char *call, void **state) {
    if (!state || !*state) return STATUS_OK;
    if (!saved_has(&i->saved, *state)) return refuse_state(i, call);
    saved_remove(&i->saved, *state);
    free(*state);
    *state = NULL;
    return STATUS_OK;
}

int state_size(Instance *i, const char *call, void *state, size_t *size) {
    NOT_NULL(size, call);
    if (!saved_has(&i->saved, state)) return refuse_state(i, call);
    *size = SERIALIZED_SIZE;
    return STATUS_OK;
}

int state_serialize(Instance *i, const char *call, void *state, unsigned char bytes[], size_t size) {
    uint64_t header[HEADER_WORDS];
    NOT_NULL(bytes, call);
    if (!saved_has(&i->saved, state)) return refuse_state(i, call);
    if (size < SERIALIZED_SIZE) return refuse(i, "serialisation buffer too small");
    header[0] = STATE_MAGIC;
    header[1] = MODEL_DIGEST;
    header[2] = checksum(state, sizeof(State));
    memcpy(bytes, header, sizeof header);
    memcpy(bytes + sizeof header, state, sizeof(State));
    return STATUS_OK;
}

int state_deserialize(Instance *i, const char *call, const unsigned char bytes[], size_t size, void **state) {
    uint64_t header[HEADER_WORDS];
    State *copy;
    NOT_NULL(bytes, call);
    NOT_NULL(state, call);
    if (size < sizeof header) return refuse(i, "the serialised state is truncated (%zu bytes)", size);
    memcpy(header, bytes, sizeof header);
    if (header[0] != STATE_MAGIC) return refuse(i, "the bytes are not a serialised quadcosim FMU state");
    if (header[1] != MODEL_DIGEST)
        return refuse(i, "the serialised state is of another FMU, or of another version of this one");
    if (size != SERIALIZED_SIZE)
        return refuse(i, "the serialised state has %zu bytes, not %zu: it is truncated or corrupt", size,
                      (size_t)SERIALIZED_SIZE);
    if (checksum(bytes + sizeof header, sizeof(State)) != header[2])
        return refuse(i, "the serialised state is corrupt: its checksum does not match");
    {
        State serialised;
        memcpy(&serialised, bytes + sizeof header, sizeof serialised);
        if (!serialised.model_exchange != !i->s.model_exchange)
            return refuse(i, "%s is refused: the serialised state is of an instance for %s, and this one was "
                          "instantiated for %s", call, serialised.model_exchange ? "Model Exchange" : "co-simulation",
                          i->s.model_exchange ? "Model Exchange" : "co-simulation");
    }
    copy = malloc(sizeof *copy);
    if (!copy || !saved_add(&i->saved, copy)) {
        free(copy);
        return refuse(i, "out of memory");
    }
    memcpy(copy, bytes + sizeof header, sizeof *copy);
    *state = copy;
    return STATUS_OK;
}
