/*
 * FMI 2.0 status shim for pythonfmu FMUs: the FMU's binary, in five pieces (shim.h lists them).  This one maps
 * statuses and holds the FMI entry points; python.c, pythonfmu.c, fast_path.c and states.c do the rest.
 *
 * pythonfmu's export library can return only fmi2OK, fmi2Discard (a do_step
 * that returns False) or fmi2Fatal (any Python exception, after which the
 * instance is unusable).  An FMU that refuses a bad parameter or input must
 * return fmi2Error instead.  This library is the FMU's binary: it loads
 * pythonfmu's library from the same folder (INNER_NAME), forwards every FMI
 * call to it, and returns fmi2Error from any call during which the Python
 * side logged a message with status fmi2Error.  That must not depend on the
 * host's loggingOn: pythonfmu passes on no message when it is off, so the
 * shim always instantiates pythonfmu with logging on, and passes on to the
 * host every error, and the other messages only while the host has logging
 * on (as the native FMUs do).  A refused step is fmi2Error, never
 * fmi2Discard, which a host may retry forever.
 *
 * It also works around an exit-time use-after-free in pythonfmu's library:
 * its ELF destructor resets a static shared_ptr that the C++ runtime has
 * already destroyed at process exit.  Calling the library's own
 * finalizePythonInterpreter from an exit handler registered after the
 * library is loaded (so it runs first) leaves that pointer empty, and the
 * late destructor then has nothing to free.
 *
 * In a host that is not a Python process, pythonfmu's library cannot load:
 * it expects the Python C-API to be there already.  The shim then starts the
 * Python that built the FMU, as resources/PYTHON_RUNTIME (written at build
 * time) names it: it loads that `library` into the global scope and
 * initialises it with CPython's initialisation configuration API, from an
 * isolated PyConfig whose program is the build's `executable`.  So the
 * interpreter's home, prefix and module paths come from the build, never
 * from PATH, PYTHONHOME or PYTHONPATH; then each `site` folder of the build
 * is added with site.addsitedir.  What is missing (the file, the library,
 * the executable) is named in the fmi2Instantiate failure's log message.
 * The interpreter is never finalised, so no FMU's Python objects are torn
 * down under another FMU that still uses them.  A host thread that calls
 * into Python keeps its Python thread state until it exits:
 * PyGILState_Release would free it after every call, and the next call
 * would allocate it again.
 *
 * Fast path.  Each call through pythonfmu crosses into Python once, with
 * per-call conversions.  The shim keeps the value of every variable of the
 * FMU (Real inputs, outputs and parameters, Integer and Boolean parameters)
 * in C buffers that the Python instance shares (`QuadcosimSlave._shim_*` in
 * fmus/slave.py): its input arrays are views of the Real buffer.  Once
 * initialisation has ended,
 *   - fmi2SetReal of inputs only writes the buffer, and marks the outputs
 *     that depend on an input (feed-through) as stale;
 *   - fmi2DoStep is one Python call that steps and, if the host read an
 *     output after the last step before it set an input, refreshes the
 *     outputs;
 *   - fmi2GetReal, fmi2GetInteger and fmi2GetBoolean read the buffers, after
 *     one Python call that refreshes the stale outputs and, after any call
 *     that was forwarded, the parameters.
 * Every other call is forwarded.  A call naming a variable the buffers do
 * not hold is forwarded, and an instance that does not offer the buffers is
 * forwarded throughout.
 */

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shim.h"

/* Which sources this binary was compiled from, for the test that the committed one is current. */
__attribute__((used)) static const char SOURCE_DIGEST[] = "quadcosim shim source " SHIM_SOURCE_DIGEST;

void log_through(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    if (status == fmi2Error) s->error_logged = 1;
    if (s->host && s->host->logger && (s->host_logging || status >= fmi2Error))
        s->host->logger(s->host->componentEnvironment, name, status, category, "%s", message);
}

fmi2Status settle(Shim *s, fmi2Status status) {
    if (s->error_logged && status < fmi2Error) status = fmi2Error;
    if (status >= fmi2Error) s->state = TERMINATED;
    return status;
}


fmi2Status refuse(Shim *s, const char *format, ...) {
    char message[512];
    va_list arguments;
    va_start(arguments, format);
    vsnprintf(message, sizeof message, format, arguments);
    va_end(arguments);
    log_through(s, s->name, fmi2Error, "logStatusError", message);
    s->state = TERMINATED;
    return fmi2Error;
}

/* 1 (and the refusal) unless the instance's state is one of `mask`'s, the states `call` is allowed in (the
   masks of fmi_states.h, the native FMUs' own).  The FMU state functions are allowed in every state. */
static int refused_call(Shim *s, const char *call, int mask) {
    char message[512];
    if (!state_refusal(s->state, 0, "fmi2", call, mask, message, sizeof message)) return 0;
    refuse(s, "%s", message);
    return 1;
}
#define ALLOWED(name) \
    if (refused_call(s, #name, MASK_##name)) return fmi2Error


/* 1 (and a refusal) unless every reference names a variable of one of `groups` (bits 1 << SERVED_*), the
   variables of the call's type: pythonfmu turns an unknown reference into fmi2Fatal, and after a few of them
   crashes the host.  An instance that does not offer the buffers is not checked here. */
static int refused_references(Shim *s, const char *call, const fmi2ValueReference vr[], size_t n,
                              const void *values, unsigned int groups, const char *type) {
    const Fast *f = &s->fast;
    size_t i;
    if (!f->slave || n == 0) return 0;
    if (!vr || !values) {
        refuse(s, "%s is refused: its argument %s is NULL", call, vr ? "value" : "vr");
        return 1;
    }
    for (i = 0; i < n; i++) {
        if (vr[i] >= f->n_slots || !(groups & (1u << f->slot[vr[i]].group))) {
            refuse(s, "%s is refused: value reference %u is not a%s %s variable of this FMU", call, vr[i],
                   type[0] == 'I' ? "n" : "", type);
            return 1;
        }
    }
    return 0;
}


/* The GUID of the model description beside `resources` (the FMU's unzipped folder), into guid; 0 if it cannot
   be read, and then nothing is checked. */
static int own_guid(const char *resources, char *guid, size_t size) {
    char path[4096], text[4096];
    const char *start, *end;
    char *slash;
    size_t n;
    FILE *file;
    uri_to_path(resources ? resources : "", path, sizeof path - sizeof "/modelDescription.xml");
    while ((slash = strrchr(path, '/')) && slash[1] == '\0') *slash = '\0'; /* "resources/" */
    slash = strrchr(path, '/');
    if (!slash) return 0;
    strcpy(slash, "/modelDescription.xml");
    file = fopen(path, "rb");
    if (!file) return 0;
    n = fread(text, 1, sizeof text - 1, file); /* the root element's attributes come first */
    fclose(file);
    text[n] = '\0';
    start = strstr(text, " guid=\"");
    if (!start) return 0;
    start += 7;
    end = strchr(start, '"');
    if (!end || (size_t)(end - start) >= size) return 0;
    memcpy(guid, start, (size_t)(end - start));
    guid[end - start] = '\0';
    return 1;
}


const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Shim *s;
    char expected[128];
    if (own_guid(resources, expected, sizeof expected) && (!guid || strcmp(guid, expected) != 0)) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate is refused: GUID %s is not this FMU's, %s", guid ? guid : "NULL",
                              expected);
        return NULL;
    }
    if (!ensure_python(resources) || !load_inner()) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "fmi2Instantiate failed: %s", failure);
        return NULL;
    }
    s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->host = functions;
    s->host_logging = loggingOn;
    s->state = INSTANTIATED;
    snprintf(s->name, sizeof s->name, "%s", instanceName ? instanceName : "");
    if (functions) s->callbacks = *functions;
    s->callbacks.logger = log_through;
    s->callbacks.componentEnvironment = s;
    fast_expect();
    s->component = inner.fmi2Instantiate(instanceName, fmuType, guid, resources, &s->callbacks,
                                         visible, fmi2True);
    if (!s->component) {
        free(s);
        return NULL;
    }
    fast_attach(&s->fast);
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Shim *s = (Shim *)c;
    if (!s) return;
    inner.fmi2FreeInstance(s->component);
    fast_detach(&s->fast); /* after: the Python instance's input arrays are views of its buffer */
    free(s->saved.items);
    free(s);
}

/* fn: forward the FMI call `name` to pythonfmu, after `check`. */
#define FORWARD_AS(fn, name, params, args, check)                               \
    fn params {                                                                \
        Shim *s = (Shim *)c;                                                   \
        if (!s) return fmi2Error;                                              \
        check;                                                                 \
        s->error_logged = 0;                                                   \
        fast_leave(s);                                                         \
        return settle(s, inner.name args);                                     \
    }
#define FORWARD(name, params, args) FORWARD_AS(fmi2Status name, name, params, args, ALLOWED(name))
/* For the calls that stand in front of them, the forwarding function is `forward_<name>`: each checks the state
   itself. */
#define FORWARD_STATIC(name, params, args) FORWARD_AS(fmi2Status forward_##name, name, params, args, (void)0)

/* Filtered here (see log_through): pythonfmu keeps logging on, for every category. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)n;
    (void)categories;
    if (!c) return fmi2Error;
    ((Shim *)c)->host_logging = on; /* in any state (MASK_fmi2SetDebugLogging) */
    return fmi2OK;
}
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                              fmi2Boolean stopDefined, fmi2Real stop),
        (s->component, tolDefined, tol, start, stopDefined, stop))
FORWARD_STATIC(fmi2EnterInitializationMode, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2ExitInitializationMode, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2Terminate, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2Reset, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (s->component, state))
FORWARD_STATIC(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (s->component, state))
FORWARD_STATIC(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (s->component, state))
FORWARD_STATIC(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size),
        (s->component, state, size))
FORWARD_STATIC(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (s->component, state, bytes, size))
FORWARD_STATIC(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),
        (s->component, bytes, size, state))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                       const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                       fmi2Real dz[]),
        (s->component, u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer order[], const fmi2Real v[]),
        (s->component, vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], fmi2Real v[]),
        (s->component, vr, n, order, v))
FORWARD_STATIC(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior),
        (s->component, t, h, noSetPrior))
FORWARD(fmi2CancelStep, (fmi2Component c), (s->component))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (s->component, k, v))

/* The other status inquiries, answered as the native FMUs answer them: the FMU never asks to terminate, and every
   other inquiry is of a step pending or discarded, which no step is, so fmi2Discard (FMI 2.0, section 4.2.3). */
#define NOT_AVAILABLE(name, value_type)                                                                   \
    fmi2Status name(fmi2Component c, const fmi2StatusKind k, value_type *v) {                             \
        Shim *s = (Shim *)c;                                                                             \
        (void)k; (void)v;                                                                                \
        if (!s) return fmi2Error;                                                                        \
        ALLOWED(name);                                                                                   \
        return fmi2Discard;                                                                              \
    }
NOT_AVAILABLE(fmi2GetStatus, fmi2Status)
NOT_AVAILABLE(fmi2GetIntegerStatus, fmi2Integer)
NOT_AVAILABLE(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    Shim *s = (Shim *)c;
    if (!s) return fmi2Error;
    ALLOWED(fmi2GetBooleanStatus);
    if (!v) return refuse(s, "fmi2GetBooleanStatus is refused: its argument value is NULL");
    if (k != fmi2Terminated) return fmi2Discard;
    *v = fmi2False;
    return fmi2OK;
}

/* The transitions of the state machine: each call is forwarded, and on success, the instance is in its state. */
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!s) return fmi2Error;
    ALLOWED(fmi2EnterInitializationMode);
    status = forward_fmi2EnterInitializationMode(c);
    if (status <= fmi2Warning) s->state = INITIALIZATION_MODE;
    return status;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!s) return fmi2Error;
    ALLOWED(fmi2ExitInitializationMode);
    status = forward_fmi2ExitInitializationMode(c);
    if (status <= fmi2Warning) {
        s->state = STEP_MODE;
        fast_follow_state(s);
    }
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!s) return fmi2Error;
    ALLOWED(fmi2Terminate);
    status = forward_fmi2Terminate(c);
    s->fast.stepping = 0;
    s->state = TERMINATED;
    return status;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!s) return fmi2Error; /* allowed in every state (MASK_fmi2Reset) */
    fast_expect();
    status = forward_fmi2Reset(c);
    /* pythonfmu made a new Python instance */
    fast_detach(&s->fast);
    fast_attach(&s->fast);
    if (status <= fmi2Warning) s->state = INSTANTIATED;
    return status;
}


fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Shim *s = (Shim *)c;
    size_t i;
    if (!s) return fmi2Error;
    ALLOWED(fmi2SetReal);
    if (refused_references(s, "fmi2SetReal", vr, n, v, READS_REAL, "Real")) return fmi2Error;
    if (fast_needs(&s->fast, vr, n, 1u << SERVED_INPUT) < 0) return forward_fmi2SetReal(c, vr, n, v);
    for (i = 0; i < n; i++) s->fast.reals[s->fast.slot[vr[i]].index] = v[i];
    s->fast.through_valid = 0;
    if (s->fast.after_step) {
        s->fast.eager = 0;
        s->fast.after_step = 0;
    }
    return fmi2OK;
}

/* The getters the buffers serve: the state, the references, then the buffer or Python. */
#define GETTER(name, value_type, groups, type, buffer)                                                      \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, value_type v[]) {              \
        Shim *s = (Shim *)c;                                                                                 \
        fmi2Status status;                                                                                   \
        if (!s) return fmi2Error;                                                                            \
        ALLOWED(name);                                                                                       \
        if (refused_references(s, #name, vr, n, v, groups, type)) return fmi2Error;                          \
        if (fast_read(s, vr, n, groups, s->fast.buffer, sizeof *v, v, &status)) return settle(s, status);   \
        return forward_##name(c, vr, n, v);                                                                  \
    }
GETTER(fmi2GetReal, fmi2Real, READS_REAL, "Real", reals)
GETTER(fmi2GetInteger, fmi2Integer, 1u << SERVED_INTEGER, "Integer", integers)
GETTER(fmi2GetBoolean, fmi2Boolean, 1u << SERVED_BOOLEAN, "Boolean", booleans)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Shim *s = (Shim *)c;
    int bits;
    if (!s) return fmi2Error;
    ALLOWED(fmi2DoStep);
    if (!s->fast.stepping) return forward_fmi2DoStep(c, t, h, noSetPrior);
    s->error_logged = 0;
    s->fast.direct_valid = s->fast.through_valid = 0;
    bits = fast_exchange(s, EXCHANGE_STEP | (s->fast.eager ? EXCHANGE_OUTPUTS : 0), t, h);
    if (bits < 0) return fmi2Fatal;
    /* Python refreshed the outputs if it was asked to, unless it refused the step */
    s->fast.direct_valid = s->fast.through_valid = s->fast.eager && !(bits & ANSWER_REFUSED);
    s->fast.after_step = 1;
    return settle(s, (bits & ANSWER_REFUSED) ? fmi2Error : fmi2OK);
}

/* The calls that only the references' check stands in front of. */
#define CHECKED(name, value_type, groups, type)                                                         \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, value_type v[]) {          \
        Shim *s = (Shim *)c;                                                                           \
        if (!s) return fmi2Error;                                                                      \
        ALLOWED(name);                                                                                 \
        if (refused_references(s, #name, vr, n, v, groups, type)) return fmi2Error;                    \
        return forward_##name(c, vr, n, v);                                                            \
    }
CHECKED(fmi2SetInteger, const fmi2Integer, 1u << SERVED_INTEGER, "Integer")
CHECKED(fmi2SetBoolean, const fmi2Boolean, 1u << SERVED_BOOLEAN, "Boolean")
CHECKED(fmi2GetString, fmi2String, 0, "String") /* the FMUs have no String variable */
CHECKED(fmi2SetString, const fmi2String, 0, "String")

