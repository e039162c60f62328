/*
 * FMI 2.0 status shim for pythonfmu FMUs.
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
 * it expects the Python C-API to be there already.  The shim then loads the
 * libpython named on the first line of resources/PYTHON_RUNTIME (written at
 * build time) into the global scope, initialises the interpreter and runs
 * the second line, which puts the builder's site-packages on sys.path.  The
 * interpreter is never finalised, so no FMU's Python objects are torn down
 * under another FMU that still uses them.
 *
 * Fast path.  Each call through pythonfmu crosses into Python once, with
 * per-call conversions.  The shim keeps the FMU's Real inputs and outputs in
 * two C buffers that the Python instance shares (`QuadcosimSlave._shim_*` in
 * fmus/slave.py): its input arrays are views of the input buffer.  Once
 * initialisation has ended,
 *   - fmi2SetReal of inputs only writes the input buffer;
 *   - fmi2DoStep is one Python call that steps and, for an FMU with outputs
 *     that depend on no input, refreshes the output buffer;
 *   - fmi2GetReal of outputs reads the output buffer, after one Python call
 *     to refresh it if inputs were set since.
 * Every other call is forwarded.  An instance that does not offer the
 * buffers is forwarded throughout.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "saved_states.h"

#define INNER_NAME "pythonfmu-export.so"
#define PYTHON_RUNTIME "python-runtime.txt"

#define FMI2_API(X)                                                            \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance)              \
    X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)                      \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset)               \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString)        \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString)        \
    X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate)                  \
    X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)                     \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative)                 \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives)             \
    X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus)      \
    X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

static struct {
#define MEMBER(name) name##TYPE *name;
    FMI2_API(MEMBER)
#undef MEMBER
} inner;

/* The Python C-API functions the fast path uses, looked up at run time. */
typedef void PyObject;
static struct {
    int (*gil_ensure)(void);
    void (*gil_release)(int);
    PyObject *(*sys_get)(const char *);
    unsigned long (*thread_ident)(void);
    PyObject *none;
    PyObject *(*call_method)(PyObject *, const char *, const char *, ...);
    PyObject *(*call_function)(PyObject *, const char *, ...);
    PyObject *(*get_attribute)(PyObject *, const char *);
    char *(*bytes_data)(PyObject *);
    long (*bytes_size)(PyObject *);
    PyObject *(*memory_view)(char *, long, int); /* PyMemoryView_FromMemory */
    long (*as_long)(PyObject *);
    void (*decref)(PyObject *);
    void (*print_error)(void);
} py;

/* sys attribute where QuadcosimSlave.__init__ files each new instance under its thread's ident */
#define NEW_SLAVES "_quadcosim_new_slaves"
#define PYBUF_READ 0x100
#define PYBUF_WRITE 0x200
/* What `QuadcosimSlave._shim_exchange` is asked to do. */
enum { EXCHANGE_STATUS = 1, EXCHANGE_OUTPUTS = 2, EXCHANGE_STEP = 3 };
/* What it is told: the inputs are all finite. */
enum { FLAG_INPUTS_FINITE = 2 };
/* Bits of its answer. */
enum { ANSWER_REFUSED = 1, ANSWER_LOGGED = 2, ANSWER_INITIALIZED = 4, ANSWER_OUTPUTS_STALE = 8 };

typedef struct {
    PyObject *slave;    /* the Python instance; NULL: every call is forwarded */
    PyObject *exchange; /* its bound method _shim_exchange */
    int *slot;          /* by value reference: input i as i + 1, output i as -(i + 1), else 0 */
    size_t n_slots;
    size_t n_inputs;
    double *inputs, *outputs;
    int stepping;       /* initialisation has ended: the buffers are in use */
    int outputs_valid;  /* the output buffer holds the current outputs */
} Fast;

typedef struct {
    fmi2Component component;
    const fmi2CallbackFunctions *host;
    fmi2CallbackFunctions callbacks;
    int error_logged;
    int host_logging; /* the host's loggingOn, as last set */
    Fast fast;
    SavedStates saved; /* the FMU states pythonfmu made for this instance */
    char name[256];
} Shim;

static void (*inner_finalize)(void);

static void finalize_inner(void) {
    if (inner_finalize) inner_finalize();
}

/* The folder of a file: URI, percent-decoded, into out. */
static void uri_to_path(const char *uri, char *out, size_t size) {
    size_t n = 0;
    if (strncmp(uri, "file://", 7) == 0) uri += 7;
    else if (strncmp(uri, "file:", 5) == 0) uri += 5;
    for (; *uri && n + 1 < size; uri++) {
        unsigned int byte;
        if (uri[0] == '%' && sscanf(uri + 1, "%2x", &byte) == 1) {
            out[n++] = (char)byte;
            uri += 2;
        } else {
            out[n++] = *uri;
        }
    }
    out[n] = '\0';
}

/* Make the Python C-API available in a host that does not have it; 0 and a reason on failure. */
static int ensure_python(const char *resources, const char **reason) {
    char path[4096], library[4096], *statement = NULL;
    size_t capacity = 0;
    FILE *file;
    void *python;
    int (*is_initialized)(void);
    void (*initialize)(int);
    int (*run)(const char *);
    void *(*save_thread)(void);

    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) return 1;
    uri_to_path(resources, path, sizeof path - sizeof PYTHON_RUNTIME - 1);
    strcat(path, "/" PYTHON_RUNTIME);
    file = fopen(path, "r");
    if (!file || !fgets(library, sizeof library, file)) {
        if (file) fclose(file);
        *reason = "the host has no Python C-API and resources/" PYTHON_RUNTIME " names no libpython";
        return 0;
    }
    library[strcspn(library, "\n")] = '\0';
    python = dlopen(library, RTLD_NOW | RTLD_GLOBAL);
    if (!python) {
        fclose(file);
        *reason = dlerror();
        return 0;
    }
    *(void **)&is_initialized = dlsym(python, "Py_IsInitialized");
    *(void **)&initialize = dlsym(python, "Py_InitializeEx");
    *(void **)&run = dlsym(python, "PyRun_SimpleString");
    *(void **)&save_thread = dlsym(python, "PyEval_SaveThread");
    if (!is_initialized || !initialize || !run || !save_thread) {
        fclose(file);
        *reason = "the libpython named in resources/" PYTHON_RUNTIME " lacks the C-API";
        return 0;
    }
    if (!is_initialized()) {
        initialize(0);
        if (getline(&statement, &capacity, file) > 0) run(statement);
        free(statement);
        save_thread();  /* release the GIL: pythonfmu takes it per call */
    }
    fclose(file);
    return 1;
}

static int load_inner(void) {
    static void *library = NULL;
    Dl_info self;
    char path[4096];
    char *slash;
    if (library) return 1;
    if (!dladdr((void *)&load_inner, &self) || !self.dli_fname) return 0;
    strncpy(path, self.dli_fname, sizeof path - sizeof INNER_NAME - 1);
    path[sizeof path - sizeof INNER_NAME - 1] = '\0';
    slash = strrchr(path, '/');
    strcpy(slash ? slash + 1 : path, INNER_NAME);
    library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) return 0;
#define BIND(name) *(void **)&inner.name = dlsym(library, #name); if (!inner.name) return 0;
    FMI2_API(BIND)
#undef BIND
    *(void **)&inner_finalize = dlsym(library, "finalizePythonInterpreter");
    if (inner_finalize) atexit(finalize_inner);
    return 1;
}

static void log_through(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    if (status == fmi2Error) s->error_logged = 1;
    if (s->host && s->host->logger && (s->host_logging || status >= fmi2Error))
        s->host->logger(s->host->componentEnvironment, name, status, category, "%s", message);
}

static fmi2Status settle(Shim *s, fmi2Status status) {
    if (s->error_logged && status < fmi2Error) return fmi2Error;
    return status;
}

static int load_python_api(void) {
    static int loaded = 0;
    if (loaded) return loaded > 0;
#define FIND(member, symbol) *(void **)&py.member = dlsym(RTLD_DEFAULT, symbol); if (!py.member) loaded = -1;
    FIND(gil_ensure, "PyGILState_Ensure") FIND(gil_release, "PyGILState_Release")
    FIND(sys_get, "PySys_GetObject") FIND(thread_ident, "PyThread_get_thread_ident") FIND(none, "_Py_NoneStruct")
    FIND(call_method, "PyObject_CallMethod") FIND(call_function, "PyObject_CallFunction")
    FIND(get_attribute, "PyObject_GetAttrString") FIND(bytes_data, "PyBytes_AsString")
    FIND(bytes_size, "PyBytes_Size") FIND(memory_view, "PyMemoryView_FromMemory")
    FIND(as_long, "PyLong_AsLong") FIND(decref, "Py_DecRef")
    FIND(print_error, "PyErr_Print")
#undef FIND
    if (!loaded) loaded = 1;
    return loaded > 0;
}

static void fast_detach(Fast *f) {
    if (f->slave) {
        int gil = py.gil_ensure();
        if (f->exchange) py.decref(f->exchange);
        py.decref(f->slave);
        py.gil_release(gil);
    }
    free(f->slot);
    free(f->inputs);
    free(f->outputs);
    memset(f, 0, sizeof *f);
}

/* The instance last created in this thread, removed from NEW_SLAVES; a new reference or NULL. */
static PyObject *take_new_slave(void) {
    PyObject *slaves = py.sys_get(NEW_SLAVES), *slave;
    if (!slaves) return NULL;
    slave = py.call_method(slaves, "pop", "(kO)", py.thread_ident(), py.none);
    if (slave == py.none) {
        py.decref(slave);
        return NULL;
    }
    return slave;
}

/* Before pythonfmu creates an instance: no earlier one may be taken for it. */
static void fast_expect(void) {
    PyObject *stale;
    int gil;
    if (!load_python_api()) return;
    gil = py.gil_ensure();
    stale = take_new_slave();
    if (stale) py.decref(stale);
    py.gil_release(gil);
}

/* Take the instance pythonfmu just created and share the value buffers with it. */
static void fast_attach(Fast *f) {
    PyObject *slave, *layout = NULL, *inputs = NULL, *outputs = NULL, *done = NULL;
    const unsigned int *refs;
    size_t n_in, n_out, i;
    int gil, failed = 0;
    if (!load_python_api()) return;
    gil = py.gil_ensure();
    slave = take_new_slave();
    if (!slave) goto out;
    f->slave = slave;
    layout = py.call_method(slave, "_shim_layout", NULL);
    if (!layout) goto fail;
    refs = (const unsigned int *)py.bytes_data(layout);
    if (!refs || py.bytes_size(layout) < 8) goto fail;
    n_in = refs[0];
    n_out = refs[1];
    if ((size_t)py.bytes_size(layout) != (2 + n_in + n_out) * sizeof *refs) goto fail;
    for (i = 2; i < 2 + n_in + n_out; i++)
        if (refs[i] + 1 > f->n_slots) f->n_slots = refs[i] + 1;
    f->slot = calloc(f->n_slots ? f->n_slots : 1, sizeof *f->slot);
    f->inputs = calloc(n_in ? n_in : 1, sizeof *f->inputs);
    f->outputs = calloc(n_out ? n_out : 1, sizeof *f->outputs);
    if (!f->slot || !f->inputs || !f->outputs) goto fail;
    f->n_inputs = n_in;
    for (i = 0; i < n_in; i++) f->slot[refs[2 + i]] = (int)i + 1;
    for (i = 0; i < n_out; i++) f->slot[refs[2 + n_in + i]] = -(int)i - 1;
    inputs = py.memory_view((char *)f->inputs, (long)(n_in * sizeof(double)), PYBUF_WRITE);
    outputs = py.memory_view((char *)f->outputs, (long)(n_out * sizeof(double)), PYBUF_WRITE);
    if (!inputs || !outputs) goto fail;
    done = py.call_method(slave, "_shim_attach", "(OO)", inputs, outputs);
    if (!done) goto fail;
    f->exchange = py.get_attribute(slave, "_shim_exchange");
    if (!f->exchange) goto fail;
    goto out;
fail:
    py.print_error();
    failed = 1;
out:
    if (done) py.decref(done);
    if (inputs) py.decref(inputs);
    if (outputs) py.decref(outputs);
    if (layout) py.decref(layout);
    py.gil_release(gil);
    if (failed) fast_detach(f);
}

/* One call of _shim_exchange; its answer bits, or -1 after a Python exception. */
static int fast_exchange(Shim *s, int what, double t, double h) {
    Fast *f = &s->fast;
    PyObject *answer;
    long bits;
    int gil, flags = 0;
    size_t i;
    if (what == EXCHANGE_STEP) { /* only a step checks its inputs */
        for (i = 0; i < f->n_inputs && isfinite(f->inputs[i]); i++) continue;
        if (i == f->n_inputs) flags |= FLAG_INPUTS_FINITE;
    }
    gil = py.gil_ensure();
    answer = py.call_function(f->exchange, "(iddi)", what, t, h, flags);
    if (!answer) {
        py.print_error();
        py.gil_release(gil);
        return -1;
    }
    bits = py.as_long(answer);
    py.decref(answer);
    py.gil_release(gil);
    /* pythonfmu passes the messages Python logged on to the host at the end of each of its calls */
    if (bits & ANSWER_LOGGED) inner.fmi2GetReal(s->component, NULL, 0, NULL);
    return (int)bits;
}

/* Before a call that is forwarded: it may change what the outputs are. */
static void fast_leave(Shim *s) {
    s->fast.outputs_valid = 0;
}

/* Start (or stop) using the buffers, as Python's own state says. */
static void fast_follow_state(Shim *s) {
    int bits;
    s->fast.stepping = 0;
    if (!s->fast.slave) return;
    bits = fast_exchange(s, EXCHANGE_STATUS, 0.0, 0.0);
    s->fast.stepping = bits >= 0 && (bits & ANSWER_INITIALIZED);
    s->fast.outputs_valid = 0;
}

/* Whether every reference is an input (sign 1) or every one an output (sign -1). */
static int all_slots(const Fast *f, const fmi2ValueReference vr[], size_t n, int sign) {
    size_t i;
    if (!f->stepping) return 0;
    for (i = 0; i < n; i++)
        if (vr[i] >= f->n_slots || f->slot[vr[i]] * sign <= 0) return 0;
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Shim *s;
    const char *reason = NULL;
    if (!ensure_python(resources, &reason) || !load_inner()) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "cannot load " INNER_NAME " beside the FMU binary: %s", reason ? reason : dlerror());
        return NULL;
    }
    s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->host = functions;
    s->host_logging = loggingOn;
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

/* fn: forward the FMI call `name` to pythonfmu. */
#define FORWARD_AS(fn, name, params, args)                                      \
    fn params {                                                                \
        Shim *s = (Shim *)c;                                                   \
        if (!s) return fmi2Error;                                              \
        s->error_logged = 0;                                                   \
        fast_leave(s);                                                         \
        return settle(s, inner.name args);                                     \
    }
#define FORWARD(name, params, args) FORWARD_AS(fmi2Status name, name, params, args)
/* For the calls the fast path handles, the forwarding function is `forward_<name>`. */
#define FORWARD_STATIC(name, params, args) FORWARD_AS(static fmi2Status forward_##name, name, params, args)

/* Filtered here (see log_through): pythonfmu keeps logging on, for every category. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)n;
    (void)categories;
    if (!c) return fmi2Error;
    ((Shim *)c)->host_logging = on;
    return fmi2OK;
}
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                              fmi2Boolean stopDefined, fmi2Real stop),
        (s->component, tolDefined, tol, start, stopDefined, stop))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2ExitInitializationMode, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2Terminate, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2Reset, (fmi2Component c), (s->component))
FORWARD_STATIC(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (s->component, vr, n, v))
FORWARD_STATIC(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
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
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (s->component, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (s->component, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (s->component, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (s->component, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (s->component, k, v))

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fmi2Status status = forward_fmi2ExitInitializationMode(c);
    if (c && status <= fmi2Warning) fast_follow_state((Shim *)c);
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    fmi2Status status = forward_fmi2Terminate(c);
    if (c) ((Shim *)c)->fast.stepping = 0;
    return status;
}

fmi2Status fmi2Reset(fmi2Component c) {
    fmi2Status status;
    fast_expect();
    status = forward_fmi2Reset(c);
    if (c) { /* pythonfmu made a new Python instance */
        fast_detach(&((Shim *)c)->fast);
        fast_attach(&((Shim *)c)->fast);
    }
    return status;
}

/* States are checked against the instance's own (saved_states.h): pythonfmu would take any pointer for a
   Python object. */
static fmi2Status refuse_state(Shim *s, const char *call) {
    char message[256];
    snprintf(message, sizeof message, "%s is refused: the FMU state was not made by this instance (or was freed)",
             call);
    log_through(s, s->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    fmi2FMUstate given;
    fmi2Status status;
    if (!s) return fmi2Error;
    given = *state;
    if (given && !saved_has(&s->saved, given)) return refuse_state(s, "fmi2GetFMUstate");
    status = forward_fmi2GetFMUstate(c, state);
    if (status <= fmi2Warning && *state != given && !saved_add(&s->saved, *state)) return fmi2Error;
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    if (!s) return fmi2Error;
    if (!*state) return fmi2OK;
    if (!saved_has(&s->saved, *state)) return refuse_state(s, "fmi2FreeFMUstate");
    saved_remove(&s->saved, *state);
    return forward_fmi2FreeFMUstate(c, state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    if (!c) return fmi2Error;
    if (!saved_has(&((Shim *)c)->saved, state)) return refuse_state((Shim *)c, "fmi2SerializedFMUstateSize");
    return forward_fmi2SerializedFMUstateSize(c, state, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    if (!c) return fmi2Error;
    if (!saved_has(&((Shim *)c)->saved, state)) return refuse_state((Shim *)c, "fmi2SerializeFMUstate");
    return forward_fmi2SerializeFMUstate(c, state, bytes, size);
}

/* Python checks the bytes first (`QuadcosimSlave._shim_check_state`): an exception while pythonfmu decodes
   them would be fmi2Fatal. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!s) return fmi2Error;
    if (s->fast.slave) {
        PyObject *view, *answer = NULL;
        long refused = 1;
        int gil = py.gil_ensure();
        view = py.memory_view((char *)bytes, (long)size, PYBUF_READ);
        if (view) answer = py.call_method(s->fast.slave, "_shim_check_state", "(O)", view);
        if (answer) {
            refused = py.as_long(answer);
            py.decref(answer);
        } else {
            py.print_error();
        }
        if (view) py.decref(view);
        py.gil_release(gil);
        inner.fmi2GetReal(s->component, NULL, 0, NULL); /* pass on what Python logged */
        if (refused) return fmi2Error;
    }
    status = forward_fmi2DeSerializeFMUstate(c, bytes, size, state);
    if (status <= fmi2Warning && !saved_add(&s->saved, *state)) return fmi2Error;
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    fmi2Status status;
    if (!c) return fmi2Error;
    if (!saved_has(&((Shim *)c)->saved, state)) return refuse_state((Shim *)c, "fmi2SetFMUstate");
    status = forward_fmi2SetFMUstate(c, state);
    if (c && ((Shim *)c)->fast.stepping) fast_follow_state((Shim *)c);
    return status;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Shim *s = (Shim *)c;
    size_t i;
    if (!s || !all_slots(&s->fast, vr, n, 1)) return forward_fmi2SetReal(c, vr, n, v);
    for (i = 0; i < n; i++) s->fast.inputs[s->fast.slot[vr[i]] - 1] = v[i];
    s->fast.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Shim *s = (Shim *)c;
    size_t i;
    if (!s || !all_slots(&s->fast, vr, n, -1)) return forward_fmi2GetReal(c, vr, n, v);
    s->error_logged = 0;
    if (!s->fast.outputs_valid) {
        int bits = fast_exchange(s, EXCHANGE_OUTPUTS, 0.0, 0.0);
        if (bits < 0) return fmi2Fatal;
        s->fast.outputs_valid = 1;
    }
    for (i = 0; i < n; i++) v[i] = s->fast.outputs[-s->fast.slot[vr[i]] - 1];
    return settle(s, fmi2OK);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Shim *s = (Shim *)c;
    int bits;
    if (!s || !s->fast.stepping) return forward_fmi2DoStep(c, t, h, noSetPrior);
    s->error_logged = 0;
    s->fast.outputs_valid = 0;
    bits = fast_exchange(s, EXCHANGE_STEP, t, h);
    if (bits < 0) return fmi2Fatal;
    /* Python refreshed the outputs, unless it refused the step or they depend on inputs */
    s->fast.outputs_valid = !(bits & (ANSWER_REFUSED | ANSWER_OUTPUTS_STALE));
    return settle(s, (bits & ANSWER_REFUSED) ? fmi2Error : fmi2OK);
}
