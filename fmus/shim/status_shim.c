/*
 * FMI 2.0 status shim for pythonfmu FMUs.
 *
 * pythonfmu's export library can return only fmi2OK, fmi2Discard (a do_step
 * that returns False) or fmi2Fatal (any Python exception, after which the
 * instance is unusable).  An FMU that refuses a bad parameter or input must
 * return fmi2Error instead.  This library is the FMU's binary: it loads
 * pythonfmu's library from the same folder (INNER_NAME), forwards every FMI
 * call to it, and returns fmi2Error from any call during which the Python
 * side logged a message with status fmi2Error.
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
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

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

typedef struct {
    fmi2Component component;
    const fmi2CallbackFunctions *host;
    fmi2CallbackFunctions callbacks;
    int error_logged;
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
    if (s->host && s->host->logger)
        s->host->logger(s->host->componentEnvironment, name, status, category, "%s", message);
}

static fmi2Status settle(Shim *s, fmi2Status status) {
    if (s->error_logged && status < fmi2Error) return fmi2Error;
    return status;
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
    if (functions) s->callbacks = *functions;
    s->callbacks.logger = log_through;
    s->callbacks.componentEnvironment = s;
    s->component = inner.fmi2Instantiate(instanceName, fmuType, guid, resources, &s->callbacks,
                                         visible, loggingOn);
    if (!s->component) {
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Shim *s = (Shim *)c;
    if (!s) return;
    inner.fmi2FreeInstance(s->component);
    free(s);
}

#define FORWARD(name, params, args)                                             \
    fmi2Status name params {                                                   \
        Shim *s = (Shim *)c;                                                   \
        if (!s) return fmi2Error;                                              \
        s->error_logged = 0;                                                   \
        return settle(s, inner.name args);                                     \
    }

FORWARD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]),
        (s->component, on, n, categories))
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                              fmi2Boolean stopDefined, fmi2Real stop),
        (s->component, tolDefined, tol, start, stopDefined, stop))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (s->component))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (s->component))
FORWARD(fmi2Terminate, (fmi2Component c), (s->component))
FORWARD(fmi2Reset, (fmi2Component c), (s->component))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (s->component, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (s->component, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (s->component, state))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (s->component, state))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (s->component, state))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size),
        (s->component, state, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (s->component, state, bytes, size))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),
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
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior),
        (s->component, t, h, noSetPrior))
FORWARD(fmi2CancelStep, (fmi2Component c), (s->component))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (s->component, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (s->component, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (s->component, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (s->component, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (s->component, k, v))
