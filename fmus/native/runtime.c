/*
 * quadcosim native FMUs: FMI 2.0 co-simulation functions over the generated
 * model (see runtime.h).  Behaviour follows the pythonfmu FMUs: refusals of
 * bad parameters and of non-finite inputs return fmi2Error with a message
 * naming the variable and its value.  Every parameter can be set until
 * initialisation ends, and the tunable ones after it; any step size is taken.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "runtime.h"
#include "saved_states.h"

#define STATE_MAGIC 0x71636f73696d3031ULL

typedef struct {
    State s;
    int terminated; /* fmi2Terminate was called: only fmi2Reset and fmi2FreeInstance remain */
    char name[256];
    const fmi2CallbackFunctions *callbacks;
    SavedStates saved;
    /* model_prepare's results for the parameters in s, while prepared; discretised for step h */
    Derived *derived;
    int prepared;
    double h;
} Instance;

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

static fmi2Status refuse(Instance *c, const char *format, ...);

/* As Reference-FMUs do, every entry point checks its instance, then its pointers, before it reads them: a NULL
   instance is fmi2Error (there is no one to tell), a NULL array of n > 0 values a refusal naming the call. */
#define INSTANCE(c) \
    Instance *i = (Instance *)(c); \
    if (!i) return fmi2Error
#define NOT_NULL(pointer, call) \
    if (!(pointer)) return refuse(i, "%s is refused: its argument %s is NULL", call, #pointer)
#define NOT_TERMINATED(call) \
    if (i->terminated) return refuse(i, "%s is refused: the FMU was terminated (fmi2Reset starts it again)", call)

static fmi2Status refuse(Instance *c, const char *format, ...) {
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (c->callbacks && c->callbacks->logger)
        c->callbacks->logger(c->callbacks->componentEnvironment, c->name, fmi2Error, "logStatusError", "%s",
                             message);
    return fmi2Error;
}

void matvec(int rows, int cols, const double *M, const double *z, double *out) {
    int i, j;
    for (i = 0; i < rows; i++) {
        double sum = 0.0;
        for (j = 0; j < cols; j++) sum += M[i * cols + j] * z[j];
        out[i] = sum;
    }
}

void advance_linear(State *s, int n, const double *step, const int *inputs, int m) {
    double z[N_STATES + N_VARIABLES], next[N_STATES > 0 ? N_STATES : 1];
    int i;
    for (i = 0; i < n; i++) z[i] = s->x[i];
    for (i = 0; i < m; i++) z[n + i] = s->v[inputs[i]];
    matvec(n, n + m, step, z, next);
    memcpy(s->x, next, sizeof(double) * n);
}

/* splitmix64 and the Box-Muller transform: reproducible for a seed, not numpy's stream. */
#define SPLITMIX_GAMMA 0x9e3779b97f4a7c15ULL
#define DRAWS_PER_SAMPLE 6 /* uniforms: three Box-Muller pairs */

static double uniform(State *s) {
    uint64_t z = (s->rng += SPLITMIX_GAMMA);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}

/* A sample: variance[0] on the three position channels, variance[1] on the three attitude ones. */
static void draw(State *s, const double variance[2]) {
    int i;
    for (i = 0; i < 6; i += 2) {
        double r = sqrt(-2.0 * log(uniform(s))), a = 6.283185307179586 * uniform(s);
        s->noise[i] = sqrt(variance[i / 3]) * r * cos(a);
        s->noise[i + 1] = sqrt(variance[(i + 1) / 3]) * r * sin(a);
    }
    for (i = 0; i < 6; i++) {
        if (variance[i / 3] == 0.0) s->noise[i] = 0.0; /* +0, never -0 */
    }
}

void noise_start(State *s, const double variance[2], double sample_time, double seed) {
    s->rng = (uint64_t)(int64_t)seed;
    s->noise_index = 0;
    s->noise_sample_time = sample_time;
    draw(s, variance);
}

/* The index of the noise sample that covers time t (model.MeasurementNoise._index). */
static double noise_index_at(const State *s, double t) {
    const double tolerance = fmin(EDGE_TOLERANCE, 1e-6 * s->noise_sample_time);
    return floor((t - s->start_time + tolerance) / s->noise_sample_time);
}

const double *noise_at(State *s, double t, const double variance[2], double sample_time) {
    int64_t k = (int64_t)noise_index_at(s, t); /* doStep refuses steps that draw too many samples */
    (void)sample_time;
    if (k > s->noise_index) {
        /* splitmix64 advances by a constant per draw: skip the samples between, then draw */
        s->rng += (uint64_t)(k - s->noise_index - 1) * DRAWS_PER_SAMPLE * SPLITMIX_GAMMA;
        s->noise_index = k;
        draw(s, variance);
    }
    return s->noise;
}

/* Parameter v = x, refused unless admissible. */
static fmi2Status check(Instance *c, const Variable *v, double x) {
    const char *rule = NULL;
    char value[64];
    if (v->type == INTEGER && v->choices > 0 && (x < 0 || x >= v->choices)) {
        return refuse(c, "parameter %s = %.0f is refused: it must be one of %s", v->name, x, v->choices_text);
    }
    if (v->type == BOOLEAN) return fmi2OK;
    if (!isfinite(x)) rule = "it must be finite";
    else if (v->rule == POSITIVE && !(x > 0)) rule = "it must be > 0";
    else if (v->rule == NON_NEGATIVE && !(x >= 0)) rule = "it must be >= 0";
    if (!rule) return fmi2OK;
    if (v->type == INTEGER) return refuse(c, "parameter %s = %.0f is refused: %s", v->name, x, rule);
    format_real(x, value, sizeof value);
    return refuse(c, "parameter %s = %s is refused: %s", v->name, value, rule);
}

/* The first pair of parameters out of order, refused; fmi2OK if none is. */
static fmi2Status check_order(Instance *c) {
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
    return fmi2OK;
}

/* The first inadmissible parameter, refused; fmi2OK if all are admissible. */
static fmi2Status validate(Instance *c) {
    int vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const Variable *v = &VARIABLES[vr];
        if (v->causality == PARAMETER && check(c, v, c->s.v[vr]) != fmi2OK) return fmi2Error;
    }
    return check_order(c);
}

/* Validate the parameters and compute what they determine, unless that is done. */
static fmi2Status prepare(Instance *c) {
    char message[1024];
    if (c->prepared) return fmi2OK;
    if (validate(c) != fmi2OK) return fmi2Error;
    if (!model_prepare(&c->s, c->derived, message, sizeof message)) return refuse(c, "%s", message);
    c->prepared = 1;
    c->h = 0.0; /* no step is discretised yet */
    return fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    INSTANCE(c);
    (void)on;
    if (n > 0) NOT_NULL(categories, "fmi2SetDebugLogging");
    return fmi2OK;
}

static void reset(Instance *c) {
    int vr;
    memset(&c->s, 0, sizeof c->s);
    c->prepared = c->terminated = 0;
    for (vr = 0; vr < N_VARIABLES; vr++) c->s.v[vr] = VARIABLES[vr].start;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *callbacks, fmi2Boolean visible, fmi2Boolean logging) {
    Instance *c;
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    if (!guid || strcmp(guid, MODEL_GUID) != 0) { /* the model description of another FMU, or of another build */
        if (callbacks && callbacks->logger)
            callbacks->logger(callbacks->componentEnvironment, name, fmi2Error, "logStatusError",
                              "fmi2Instantiate is refused: GUID %s is not this FMU's, %s", guid ? guid : "NULL",
                              MODEL_GUID);
        return NULL;
    }
    c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->derived = calloc(1, DERIVED_SIZE);
    if (!c->derived) {
        free(c);
        return NULL;
    }
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->callbacks = callbacks;
    reset(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *i = c;
    size_t k;
    if (!i) return;
    for (k = 0; k < i->saved.n; k++) free(i->saved.items[k]);
    free(i->saved.items);
    free(i->derived);
    free(i);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    INSTANCE(c);
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    NOT_TERMINATED("fmi2SetupExperiment");
    if (i->s.initialized) return refuse(i, "fmi2SetupExperiment is refused: initialisation has already ended");
    i->s.time = i->s.start_time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE(c);
    NOT_TERMINATED("fmi2EnterInitializationMode");
    if (i->s.initialized) return refuse(i, "fmi2EnterInitializationMode is refused: initialisation has already ended");
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE(c);
    NOT_TERMINATED("fmi2ExitInitializationMode");
    if (i->s.initialized) return refuse(i, "fmi2ExitInitializationMode is refused: initialisation has already ended");
    if (prepare(i) != fmi2OK) return fmi2Error;
    model_start(&i->s, i->derived);
    i->s.initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE(c);
    i->terminated = 1;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE(c);
    reset(i);
    return fmi2OK;
}

/* The checks that every fmi2Get and fmi2Set function of variables of `type` makes before it reads its
   arguments. */
#define ARGUMENTS_CALL(call) \
    INSTANCE(c); \
    if (n > 0) { \
        NOT_NULL(vr, call); \
        NOT_NULL(values, call); \
    }
#define VALUES_CALL(call, type) \
    ARGUMENTS_CALL(call) \
    if (check_references(i, call, vr, n, type) != fmi2OK) return fmi2Error

/* fmi2Error (and a refusal of `call`) unless every reference names a variable of the call's `type`. */
static fmi2Status check_references(Instance *c, const char *call, const fmi2ValueReference vr[], size_t n,
                                   int type) {
    static const char *const names[] = {[REAL] = "a Real", [INTEGER] = "an Integer", [BOOLEAN] = "a Boolean"};
    size_t k;
    for (k = 0; k < n; k++)
        if (vr[k] >= N_VARIABLES || VARIABLES[vr[k]].type != type)
            return refuse(c, "%s is refused: value reference %u is not %s variable of this FMU", call, vr[k],
                          names[type]);
    return fmi2OK;
}

static fmi2Status get(Instance *c, const fmi2ValueReference vr[], size_t n, double *values) {
    double out[N_OUTPUTS > 0 ? N_OUTPUTS : 1];
    size_t k;
    int computed = 0;
    for (k = 0; k < n; k++) {
        if (VARIABLES[vr[k]].causality == OUTPUT && !computed) {
            if (prepare(c) != fmi2OK) return fmi2Error;
            if (c->s.initialized) {
                model_outputs(&c->s, c->derived, out);
            } else {
                /* before initialisation ends, outputs follow the values set so far */
                State trial = c->s;
                model_start(&trial, c->derived);
                model_outputs(&trial, c->derived, out);
            }
            computed = 1;
        }
        values[k] = VARIABLES[vr[k]].causality == OUTPUT ? out[VARIABLES[vr[k]].output] : c->s.v[vr[k]];
    }
    return fmi2OK;
}

static fmi2Status set(Instance *c, const fmi2ValueReference vr[], size_t n, const double *values) {
    size_t k;
    char value[64];
    if (c->terminated) return refuse(c, "a set is refused: the FMU was terminated (fmi2Reset starts it again)");
    for (k = 0; k < n; k++) {
        const Variable *v = &VARIABLES[vr[k]];
        if (v->causality == OUTPUT) return refuse(c, "output %s cannot be set", v->name);
        if (v->causality == PARAMETER) {
            if (c->s.initialized) { /* checked now: no later call would */
                if (!v->tunable) {
                    format_real(values[k], value, sizeof value);
                    return refuse(c, "parameter %s = %s is refused: %s is fixed once initialisation has ended",
                                  v->name, value, v->name);
                }
                if (check(c, v, values[k]) != fmi2OK) return fmi2Error;
            } else {
                c->prepared = 0; /* model_prepare reads the fixed parameters */
            }
        }
        c->s.v[vr[k]] = values[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real values[]) {
    VALUES_CALL("fmi2GetReal", REAL);
    return get(i, vr, n, values);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real values[]) {
    VALUES_CALL("fmi2SetReal", REAL);
    return set(i, vr, n, values);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer values[]) {
    size_t k;
    VALUES_CALL("fmi2GetInteger", INTEGER);
    for (k = 0; k < n; k++) {
        double x;
        if (get(i, &vr[k], 1, &x) != fmi2OK) return fmi2Error;
        values[k] = (fmi2Integer)x;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer values[]) {
    size_t k;
    VALUES_CALL("fmi2SetInteger", INTEGER);
    for (k = 0; k < n; k++) {
        double x = values[k];
        if (set(i, &vr[k], 1, &x) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean values[]) {
    size_t k;
    VALUES_CALL("fmi2GetBoolean", BOOLEAN);
    for (k = 0; k < n; k++) {
        double x;
        if (get(i, &vr[k], 1, &x) != fmi2OK) return fmi2Error;
        values[k] = x != 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean values[]) {
    size_t k;
    VALUES_CALL("fmi2SetBoolean", BOOLEAN);
    for (k = 0; k < n; k++) {
        double x = values[k] ? 1.0 : 0.0;
        if (set(i, &vr[k], 1, &x) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String values[]) {
    ARGUMENTS_CALL("fmi2GetString");
    return n ? refuse(i, "this FMU has no String variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String values[]) {
    ARGUMENTS_CALL("fmi2SetString");
    return n ? refuse(i, "this FMU has no String variables") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    char value[64], at[64];
    int vr;
    INSTANCE(c);
    (void)noSetPrior;
    NOT_TERMINATED("fmi2DoStep");
    if (!i->s.initialized) return refuse(i, "cannot step: initialisation did not complete");
    /* values are formatted only for a message: Python's repr costs microseconds */
    if (!isfinite(t)) {
        format_real(t, at, sizeof at);
        return refuse(i, "communication point %s is refused: it must be finite", at);
    }
    if (!(h > 0) || !isfinite(h)) {
        format_real(h, value, sizeof value);
        return refuse(i, "communication step size %s is refused: it must be > 0", value);
    }
    if (check_order(i) != fmi2OK) return fmi2Error; /* tunable parameters may have changed since initialisation */
    for (vr = 0; vr < N_VARIABLES; vr++) {
        if (VARIABLES[vr].causality == INPUT && !isfinite(i->s.v[vr])) {
            format_real(i->s.v[vr], value, sizeof value);
            format_real(t, at, sizeof at);
            return refuse(i, "input %s = %s at t = %s is refused: it must be finite", VARIABLES[vr].name, value, at);
        }
    }
    if (i->s.noise_sample_time > 0) {
        double samples = noise_index_at(&i->s, t + h) - (double)i->s.noise_index;
        if (samples > MAX_NOISE_SAMPLES_PER_STEP) {
            format_real(t + h, at, sizeof at);
            format_real(i->s.noise_sample_time, value, sizeof value);
            return refuse(i, "a step to t = %s would draw %.0f noise samples, more than %d in one step: "
                          "noise_sample_time = %s s is too short for this step, or the communication point jumped",
                          at, samples, MAX_NOISE_SAMPLES_PER_STEP, value);
        }
    }
    if (prepare(i) != fmi2OK) return fmi2Error; /* after fmi2SetFMUstate, again */
    if (h != i->h) {
        if (!model_discretize(&i->s, i->derived, h)) return refuse(i, "out of memory");
        i->h = h;
    }
    model_advance(&i->s, i->derived, h);
    i->s.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    INSTANCE(c);
    return refuse(i, "fmi2CancelStep is not supported");
}

static fmi2Status refuse_state(Instance *c, const char *call) {
    return refuse(c, "%s is refused: the FMU state was not made by this instance (or was freed)", call);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    State *copy;
    INSTANCE(c);
    NOT_NULL(state, "fmi2GetFMUstate");
    copy = *state;
    if (copy && !saved_has(&i->saved, copy)) return refuse_state(i, "fmi2GetFMUstate");
    if (!copy) {
        copy = malloc(sizeof *copy);
        if (!copy || !saved_add(&i->saved, copy)) {
            free(copy);
            return refuse(i, "out of memory");
        }
    }
    *copy = i->s;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    INSTANCE(c);
    if (!saved_has(&i->saved, state)) return refuse_state(i, "fmi2SetFMUstate");
    i->s = *(State *)state;
    i->prepared = 0; /* the state may hold other parameters */
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    INSTANCE(c);
    if (!state || !*state) return fmi2OK;
    if (!saved_has(&i->saved, *state)) return refuse_state(i, "fmi2FreeFMUstate");
    saved_remove(&i->saved, *state);
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    INSTANCE(c);
    NOT_NULL(size, "fmi2SerializedFMUstateSize");
    if (!saved_has(&i->saved, state)) return refuse_state(i, "fmi2SerializedFMUstateSize");
    *size = SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    uint64_t header[HEADER_WORDS];
    INSTANCE(c);
    NOT_NULL(bytes, "fmi2SerializeFMUstate");
    if (!saved_has(&i->saved, state)) return refuse_state(i, "fmi2SerializeFMUstate");
    if (size < SERIALIZED_SIZE) return refuse(i, "serialisation buffer too small");
    header[0] = STATE_MAGIC;
    header[1] = MODEL_DIGEST;
    header[2] = checksum(state, sizeof(State));
    memcpy(bytes, header, sizeof header);
    memcpy(bytes + sizeof header, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    uint64_t header[HEADER_WORDS];
    State *copy;
    INSTANCE(c);
    NOT_NULL(bytes, "fmi2DeSerializeFMUstate");
    NOT_NULL(state, "fmi2DeSerializeFMUstate");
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
    copy = malloc(sizeof *copy);
    if (!copy || !saved_add(&i->saved, copy)) {
        free(copy);
        return refuse(i, "out of memory");
    }
    memcpy(copy, bytes + sizeof header, sizeof *copy);
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    INSTANCE(c);
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return refuse(i, "fmi2GetDirectionalDerivative is not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real values[]) {
    INSTANCE(c);
    (void)vr; (void)n; (void)order; (void)values;
    return refuse(i, "fmi2SetRealInputDerivatives is not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real values[]) {
    INSTANCE(c);
    (void)vr; (void)n; (void)order; (void)values;
    return refuse(i, "fmi2GetRealOutputDerivatives is not supported");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE(c);
    (void)s; (void)value;
    return refuse(i, "fmi2GetStatus is not supported");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(c);
    NOT_NULL(value, "fmi2GetRealStatus");
    if (s != fmi2LastSuccessfulTime) return refuse(i, "fmi2GetRealStatus supports fmi2LastSuccessfulTime only");
    *value = i->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    INSTANCE(c);
    (void)s; (void)value;
    return refuse(i, "fmi2GetIntegerStatus is not supported");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(c);
    (void)s; (void)value;
    return refuse(i, "fmi2GetBooleanStatus is not supported");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    INSTANCE(c);
    (void)s; (void)value;
    return refuse(i, "fmi2GetStringStatus is not supported");
}
