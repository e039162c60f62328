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
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "saved_states.h"

/* What this binary and slave.py agree on (INNER_NAME, PYTHON_RUNTIME, NEW_SLAVES and the EXCHANGE_, FLAG_ and
   ANSWER_ bits) comes from fmus/protocol.py as -D definitions: compile with python -m quadcosim.fmus.shim. */
#if !defined(INNER_NAME) || !defined(ANSWER_INITIALIZED) || !defined(SHIM_SOURCE_DIGEST)
#error "compile with the definitions of fmus/protocol.py: python -m quadcosim.fmus.shim"
#endif
/* Which sources this binary was compiled from, for the test that the committed one is current. */
__attribute__((used)) static const char SOURCE_DIGEST[] = "quadcosim shim source " SHIM_SOURCE_DIGEST;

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
    int (*gil_check)(void);
    void *(*save_thread)(void);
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
    PyObject *(*capsule_new)(void *, const char *, void *);
    void *(*capsule_pointer)(PyObject *, const char *);
    int (*sys_set)(const char *, PyObject *);
    void *(*this_thread_state)(void);
    void (*restore_thread)(void *);
    void (*clear_thread_state)(void *);
    void (*delete_current_thread_state)(void);
    int (*is_initialized)(void);
    int (*is_finalizing)(void); /* Py_IsFinalizing from 3.13, _Py_IsFinalizing before */
} py;

/* -- starting Python in a host that has none ----------------------------------------------------------------- */

/* CPython's PyStatus (cpython/initconfig.h; the same from 3.8 on). */
typedef struct {
    int type; /* 0: ok, 1: error, 2: exit */
    const char *func;
    const char *err_msg;
    int exitcode;
} PythonStatus;

/* Room for a PyConfig, which the shim only hands to CPython's functions, never reads: 448 bytes in 3.13 (a test
   holds this to the building Python's sizeof(PyConfig)). */
#define PYCONFIG_ROOM 4096
typedef union {
    void *pointer;
    long double number;
    unsigned char bytes[PYCONFIG_ROOM];
} PythonConfig;

#define MAX_SITES 16
/* What resources/PYTHON_RUNTIME says: one "key value" per line. */
typedef struct {
    char *text; /* the file, split in place */
    const char *library, *executable;
    const char *sites[MAX_SITES];
    int n_sites;
} Runtime;

static char failure[8192]; /* why the FMU cannot be instantiated in this process */

static int fail(const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(failure, sizeof failure, format, args);
    va_end(args);
    return 0;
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

static int read_runtime(const char *resources, Runtime *r) {
    char path[4096];
    FILE *file;
    long size;
    char *line, *next;
    memset(r, 0, sizeof *r);
    uri_to_path(resources ? resources : "", path, sizeof path - sizeof PYTHON_RUNTIME - 1);
    strcat(path, "/" PYTHON_RUNTIME);
    file = fopen(path, "rb");
    if (!file) return fail("the host has no Python, and %s, which names the Python that built this FMU, "
                                  "cannot be read: %s", path, strerror(errno));
    if (fseek(file, 0, SEEK_END) != 0 || (size = ftell(file)) < 0 || fseek(file, 0, SEEK_SET) != 0
        || !(r->text = calloc((size_t)size + 1, 1)) || fread(r->text, 1, (size_t)size, file) != (size_t)size) {
        fclose(file);
        return fail("%s cannot be read", path);
    }
    fclose(file);
    for (line = r->text; line && *line; line = next) {
        char *value;
        next = strchr(line, '\n');
        if (next) *next++ = '\0';
        value = strchr(line, ' ');
        if (!value) continue;
        *value++ = '\0';
        if (strcmp(line, "library") == 0) r->library = value;
        else if (strcmp(line, "executable") == 0) r->executable = value;
        else if (strcmp(line, "site") == 0 && r->n_sites < MAX_SITES) r->sites[r->n_sites++] = value;
    }
    if (!r->library || !*r->library)
        return fail("%s names no Python library: the FMU was built by a Python without a shared libpython, "
                           "which a host that is not a Python process cannot load", path);
    if (!r->executable || !*r->executable) return fail("%s names no Python executable", path);
    return 1;
}

/* Find the C-API function `name` of `library` into *function; 0 and a reason if it lacks it. */
static int find_python(void *library, const char *name, void **function, const char *library_name) {
    *function = dlsym(library, name);
    if (*function) return 1;
    return fail("the Python library %s lacks %s: it is not CPython 3.10 or later", library_name, name);
}

/* Initialise the interpreter of `library` as the build's Python, isolated from the environment. */
static int configure_python(void *library, const Runtime *r) {
    void (*init_isolated)(PythonConfig *);
    PythonStatus (*set_argv)(PythonConfig *, ssize_t, char *const *);
    PythonStatus (*initialize)(const PythonConfig *);
    void (*clear)(PythonConfig *);
    PyObject *(*import)(const char *);
    PythonConfig config;
    PythonStatus status;
    char *argv[1];
    PyObject *site;
    int i;
    if (!find_python(library, "PyConfig_InitIsolatedConfig", (void **)&init_isolated, r->library)
        || !find_python(library, "PyConfig_SetBytesArgv", (void **)&set_argv, r->library)
        || !find_python(library, "Py_InitializeFromConfig", (void **)&initialize, r->library)
        || !find_python(library, "PyConfig_Clear", (void **)&clear, r->library)
        || !find_python(library, "PyImport_ImportModule", (void **)&import, r->library))
        return 0;
    if (access(r->executable, X_OK) != 0)
        return fail("the Python that built this FMU is missing: %s (%s)", r->executable, strerror(errno));
    /* Isolated: no environment variable and no user site.  The program, with its path, fixes the prefix. */
    init_isolated(&config);
    argv[0] = (char *)r->executable;
    status = set_argv(&config, 1, argv);
    if (status.type == 0) status = initialize(&config);
    clear(&config);
    if (status.type != 0)
        return fail("Python %s (library %s) did not start: %s%s%s", r->executable, r->library,
                           status.func ? status.func : "", status.func ? ": " : "",
                           status.err_msg ? status.err_msg : "exit");
    site = import("site");
    for (i = 0; site && i < r->n_sites; i++) {
        PyObject *done = py.call_method(site, "addsitedir", "s", r->sites[i]);
        if (done) py.decref(done);
        else py.print_error();
    }
    if (site) py.decref(site);
    else py.print_error();
    py.save_thread(); /* release the GIL: each call takes it (python_enter) */
    return 1;
}

/* Find the C-API functions the shim calls (py) in `library`; 0 if it lacks one. */
static int load_python_api(void *library) {
    int loaded = 1;
#define FIND(member, symbol) *(void **)&py.member = dlsym(library, symbol); if (!py.member) loaded = 0;
    FIND(gil_ensure, "PyGILState_Ensure") FIND(gil_release, "PyGILState_Release") FIND(gil_check, "PyGILState_Check")
    FIND(save_thread, "PyEval_SaveThread")
    FIND(sys_get, "PySys_GetObject") FIND(thread_ident, "PyThread_get_thread_ident") FIND(none, "_Py_NoneStruct")
    FIND(call_method, "PyObject_CallMethod") FIND(call_function, "PyObject_CallFunction")
    FIND(get_attribute, "PyObject_GetAttrString") FIND(bytes_data, "PyBytes_AsString")
    FIND(bytes_size, "PyBytes_Size") FIND(memory_view, "PyMemoryView_FromMemory")
    FIND(as_long, "PyLong_AsLong") FIND(decref, "Py_DecRef")
    FIND(print_error, "PyErr_Print") FIND(capsule_new, "PyCapsule_New")
    FIND(capsule_pointer, "PyCapsule_GetPointer") FIND(sys_set, "PySys_SetObject")
    FIND(this_thread_state, "PyGILState_GetThisThreadState") FIND(restore_thread, "PyEval_RestoreThread")
    FIND(clear_thread_state, "PyThreadState_Clear") FIND(delete_current_thread_state, "PyThreadState_DeleteCurrent")
    FIND(is_initialized, "Py_IsInitialized")
#undef FIND
    *(void **)&py.is_finalizing = dlsym(library, "Py_IsFinalizing");
    if (!py.is_finalizing) *(void **)&py.is_finalizing = dlsym(library, "_Py_IsFinalizing");
    return loaded && py.is_finalizing;
}

/* Make the Python C-API available in a host that does not have it; 0 and `failure` if it cannot be. */
static int ensure_python(const char *resources) {
    static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    static int done = 0; /* 1: Python runs, -1: it cannot be started */
    int (*is_initialized)(void);
    Runtime runtime = {0};
    void *library;
    pthread_mutex_lock(&lock);
    if (done) goto out;
    done = -1;
    *(void **)&is_initialized = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_initialized) { /* a Python host, or one where another FMU has started Python */
        if (!load_python_api(RTLD_DEFAULT)) fail("the Python library of this process lacks the C-API");
        else if (is_initialized()) done = 1;
        else fail("the Python library of this process is not running: another FMU could not start it (its log "
                  "says why), or the host loaded it without starting it");
        goto out;
    }
    if (!read_runtime(resources, &runtime)) goto out;
    library = dlopen(runtime.library, RTLD_NOW | RTLD_GLOBAL);
    if (!library) fail("the Python library that built this FMU cannot be loaded: %s", dlerror());
    else if (!load_python_api(library)) fail("the Python library %s lacks the C-API", runtime.library);
    else if (configure_python(library, &runtime)) done = 1;
out:
    free(runtime.text);
    pthread_mutex_unlock(&lock);
    return done > 0;
}


/* Host threads take turns to call into Python: a thread that finds another's call under way spins, yielding its
   processor now and then, instead of sleeping on the GIL, which would cost two trips through the kernel per call
   (ecos steps its FMUs on a thread pool).  Every FMU's binary is its own copy of this library, so the turn is
   shared through sys (TURN); until an instance is attached, calls take no turn. */
#define TURN "_quadcosim_python_turn"
static int *turn;

typedef struct {
    int gil;   /* PyGILState_Ensure's answer */
    int *turn; /* the turn taken, if any */
} PythonCall;

/* glibc's registration of a thread's exit handlers, which C++ thread_local destructors use.  They run before the
   thread's pthread keys are destroyed, CPython's among them, and the shim stays loaded until they have run. */
extern int __cxa_thread_atexit_impl(void (*handler)(void *), void *argument, void *dso);
extern void *__dso_handle;

/* At the exit of a host thread: free the Python thread state it kept (keep_thread_state), unless Python is gone or
   going, or the state is not this thread's any more. */
static void free_kept_thread_state(void *state) {
    if (!py.is_initialized() || py.is_finalizing() || py.this_thread_state() != state) return;
    py.restore_thread(state); /* takes the GIL */
    py.clear_thread_state(state);
    py.delete_current_thread_state(); /* and releases it */
}

/* Give a host thread that has no Python thread state one, to keep until the thread exits. */
static void keep_thread_state(void) {
    py.gil_ensure(); /* never released: the state outlives each call's Release */
    __cxa_thread_atexit_impl(free_kept_thread_state, py.this_thread_state(), &__dso_handle);
    py.save_thread();
}

/* Take the turn and the GIL; python_leave gives them back. */
static PythonCall python_enter(void) {
    PythonCall call = {0, NULL};
    unsigned int spins = 0;
    if (py.gil_check()) { /* called with the GIL held: waiting for a turn could deadlock */
        call.gil = py.gil_ensure();
        return call;
    }
    if (!py.this_thread_state()) keep_thread_state();
    call.turn = __atomic_load_n(&turn, __ATOMIC_ACQUIRE);
    while (call.turn && __atomic_exchange_n(call.turn, 1, __ATOMIC_ACQUIRE))
        if (++spins % 64 == 0) sched_yield();
    call.gil = py.gil_ensure();
    return call;
}

static void python_leave(PythonCall call) {
    py.gil_release(call.gil);
    if (call.turn) __atomic_store_n(call.turn, 0, __ATOMIC_RELEASE);
}

/* With the GIL: find the process's turn in sys, or make it.  Without one (memory is short), calls take none.
   Other threads read `turn` without the GIL, so it is published atomically. */
static void find_turn(void) {
    PyObject *shared = py.sys_get(TURN);
    int *found = NULL;
    char *name;
    if (shared) {
        if (!(found = py.capsule_pointer(shared, TURN))) py.print_error();
    } else if ((name = strdup(TURN)) && (found = calloc(1, sizeof *found))) {
        /* the capsule outlives this copy of the library, which a host may unload: so must its name */
        shared = py.capsule_new(found, name, NULL);
        if (!shared || py.sys_set(TURN, shared) != 0) {
            found = NULL;
            py.print_error();
        }
        if (shared) py.decref(shared);
    }
    __atomic_store_n(&turn, found, __ATOMIC_RELEASE);
}

/* -- pythonfmu's library ---------------------------------------------------------------------------------------- */

static void *inner_library;
static void (*inner_finalize)(void);

/* Once: at process exit (atexit, see the top) and again when this copy is unloaded. */
static void finalize_inner(void) {
    void (*finalize)(void) = inner_finalize;
    inner_finalize = NULL;
    if (finalize) finalize();
}

/* pythonfmu's library goes with this copy of the shim.  A host unloads the shim with each FMU it frees (fmpy
   does), and loads it again from each FMU it unpacks: pythonfmu's library would otherwise stay loaded, one copy
   for each (280 kB of memory an instance). */
__attribute__((destructor)) static void unload_inner(void) {
    finalize_inner();
    if (inner_library) dlclose(inner_library);
    inner_library = NULL;
}

static int load_inner(void) {
    void *library;
    Dl_info self;
    char path[4096];
    char *slash;
    if (inner_library) return 1;
    if (!dladdr((void *)&load_inner, &self) || !self.dli_fname) return fail("the shim cannot find itself");
    strncpy(path, self.dli_fname, sizeof path - sizeof INNER_NAME - 1);
    path[sizeof path - sizeof INNER_NAME - 1] = '\0';
    slash = strrchr(path, '/');
    strcpy(slash ? slash + 1 : path, INNER_NAME);
    library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) return fail("cannot load " INNER_NAME " beside the FMU binary: %s", dlerror());
#define BIND(name) *(void **)&inner.name = dlsym(library, #name); \
    if (!inner.name) { dlclose(library); return fail(INNER_NAME " lacks " #name); }
    FMI2_API(BIND)
#undef BIND
    inner_library = library;
    *(void **)&inner_finalize = dlsym(library, "finalizePythonInterpreter");
    if (inner_finalize) atexit(finalize_inner);
    return 1;
}

/* -- the fast path ------------------------------------------------------------------------------------------------ */

#define PYBUF_READ 0x100
#define PYBUF_WRITE 0x200

/* The groups of `QuadcosimSlave._shim_groups`, in its order; a variable the buffers do not hold is SERVED_NOT. */
enum { SERVED_NOT, SERVED_INPUT, SERVED_OUTPUT, SERVED_REAL_PARAMETER, SERVED_INTEGER, SERVED_BOOLEAN, GROUPS = 5 };
#define READS_REAL ((1u << SERVED_INPUT) | (1u << SERVED_OUTPUT) | (1u << SERVED_REAL_PARAMETER))

typedef struct {
    unsigned char group;
    unsigned char feedthrough; /* an output that depends on an input */
    unsigned int index;        /* in the buffer of its type */
} Slot;

typedef struct {
    PyObject *slave;    /* the Python instance; NULL: every call is forwarded */
    PyObject *exchange; /* its bound method _shim_exchange */
    Slot *slot;         /* by value reference */
    size_t n_slots;
    size_t n_inputs;
    fmi2Real *reals;    /* inputs, outputs, then Real parameters */
    fmi2Integer *integers;
    fmi2Boolean *booleans;
    int stepping;       /* initialisation has ended: the buffers are in use */
    int direct_valid;   /* the buffer holds the current outputs that depend on no input */
    int through_valid;  /* ... and those that depend on one */
    int parameters_valid;
    /* A step refreshes the outputs if the host, after the last step, read an output before it set an input (a
       Jacobi host does; an ordered one sets the inputs of a feed-through FMU first). */
    int eager;
    int after_step;     /* since the last step, the host has neither read an output nor set an input */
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

static void fast_detach(Fast *f) {
    if (f->slave) {
        PythonCall call = python_enter();
        if (f->exchange) py.decref(f->exchange);
        py.decref(f->slave);
        python_leave(call);
    }
    free(f->slot);
    free(f->reals);
    free(f->integers);
    free(f->booleans);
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
    PythonCall call = python_enter();
    stale = take_new_slave();
    if (stale) py.decref(stale);
    python_leave(call);
}

/* Lay out the buffers as `QuadcosimSlave._shim_layout` says; 0 if it says nonsense or memory is short. */
static int fast_lay_out(Fast *f, const unsigned int *refs, size_t n_refs) {
    size_t size[GROUPS], offset[GROUPS] = {0}, total = 0, g, i, k = GROUPS;
    if (n_refs < GROUPS) return 0;
    for (g = 0; g < GROUPS; g++) total += size[g] = refs[g];
    if (n_refs != GROUPS + total + size[1]) return 0;
    f->eager = 1;
    for (i = GROUPS; i < GROUPS + total; i++)
        if (refs[i] + 1 > f->n_slots) f->n_slots = refs[i] + 1;
    offset[1] = size[0];
    offset[2] = size[0] + size[1]; /* the Real groups share one buffer */
    f->slot = calloc(f->n_slots ? f->n_slots : 1, sizeof *f->slot);
    f->reals = calloc(offset[2] + size[2] + 1, sizeof *f->reals);
    f->integers = calloc(size[3] + 1, sizeof *f->integers);
    f->booleans = calloc(size[4] + 1, sizeof *f->booleans);
    if (!f->slot || !f->reals || !f->integers || !f->booleans) return 0;
    f->n_inputs = size[0];
    for (g = 0; g < GROUPS; g++)
        for (i = 0; i < size[g]; i++, k++) {
            Slot *slot = &f->slot[refs[k]];
            slot->group = (unsigned char)(g + 1);
            slot->index = (unsigned int)(offset[g] + i);
            if (g == 1) slot->feedthrough = refs[GROUPS + total + i] != 0;
        }
    return 1;
}

/* Take the instance pythonfmu just created and share the value buffers with it. */
static void fast_attach(Fast *f) {
    PyObject *slave, *layout = NULL, *reals = NULL, *integers = NULL, *booleans = NULL, *done = NULL;
    long bytes;
    size_t n_reals, n_integers, n_booleans;
    const unsigned int *refs;
    PythonCall call = python_enter();
    int failed = 0;
    slave = take_new_slave();
    if (!slave) goto out;
    f->slave = slave;
    if (!__atomic_load_n(&turn, __ATOMIC_ACQUIRE)) find_turn();
    layout = py.call_method(slave, "_shim_layout", NULL);
    if (!layout) goto fail;
    refs = (const unsigned int *)py.bytes_data(layout);
    bytes = py.bytes_size(layout);
    if (!refs || bytes < 0 || !fast_lay_out(f, refs, (size_t)bytes / sizeof *refs)) goto fail;
    n_reals = (size_t)refs[0] + refs[1] + refs[2];
    n_integers = refs[3];
    n_booleans = refs[4];
    reals = py.memory_view((char *)f->reals, (long)(n_reals * sizeof *f->reals), PYBUF_WRITE);
    integers = py.memory_view((char *)f->integers, (long)(n_integers * sizeof *f->integers), PYBUF_WRITE);
    booleans = py.memory_view((char *)f->booleans, (long)(n_booleans * sizeof *f->booleans), PYBUF_WRITE);
    if (!reals || !integers || !booleans) goto fail;
    done = py.call_method(slave, "_shim_attach", "(OOO)", reals, integers, booleans);
    if (!done) goto fail;
    f->exchange = py.get_attribute(slave, "_shim_exchange");
    if (!f->exchange) goto fail;
    goto out;
fail:
    py.print_error();
    failed = 1;
out:
    if (done) py.decref(done);
    if (reals) py.decref(reals);
    if (integers) py.decref(integers);
    if (booleans) py.decref(booleans);
    if (layout) py.decref(layout);
    python_leave(call);
    if (failed) fast_detach(f);
}

/* One call of _shim_exchange; its answer bits, or -1 after a Python exception. */
static int fast_exchange(Shim *s, int what, double t, double h) {
    Fast *f = &s->fast;
    PyObject *answer;
    long bits;
    PythonCall call;
    int flags = 0;
    size_t i;
    if (what & EXCHANGE_STEP) { /* only a step checks its inputs */
        for (i = 0; i < f->n_inputs && isfinite(f->reals[i]); i++) continue;
        if (i == f->n_inputs) flags |= FLAG_INPUTS_FINITE;
    }
    call = python_enter();
    answer = py.call_function(f->exchange, "(iddi)", what, t, h, flags);
    if (!answer) {
        py.print_error();
        python_leave(call);
        return -1;
    }
    bits = py.as_long(answer);
    py.decref(answer);
    python_leave(call);
    /* pythonfmu passes the messages Python logged on to the host at the end of each of its calls */
    if (bits & ANSWER_LOGGED) inner.fmi2GetReal(s->component, NULL, 0, NULL);
    return (int)bits;
}

/* Before a call that is forwarded: it may change any value. */
static void fast_leave(Shim *s) {
    s->fast.direct_valid = s->fast.through_valid = s->fast.parameters_valid = 0;
}

/* Start (or stop) using the buffers, as Python's own state says. */
static void fast_follow_state(Shim *s) {
    int bits;
    s->fast.stepping = 0;
    if (!s->fast.slave) return;
    bits = fast_exchange(s, 0, 0.0, 0.0);
    s->fast.stepping = bits >= 0 && (bits & ANSWER_INITIALIZED);
    fast_leave(s);
}

/* A bit of what fast_needs finds besides: an output is among the references. */
#define NAMES_OUTPUT 8

/* What must be refreshed before the buffers can serve these references (EXCHANGE_OUTPUTS, EXCHANGE_PARAMETERS;
   and NAMES_OUTPUT), or -1 if they cannot: a reference is not of a group in `groups` (bits 1 << SERVED_*). */
static int fast_needs(const Fast *f, const fmi2ValueReference vr[], size_t n, unsigned int groups) {
    int needs = 0;
    size_t i;
    if (!f->stepping) return -1;
    for (i = 0; i < n; i++) {
        const Slot *slot;
        if (vr[i] >= f->n_slots) return -1;
        slot = &f->slot[vr[i]];
        if (!(groups & (1u << slot->group))) return -1;
        if (slot->group == SERVED_OUTPUT)
            needs |= NAMES_OUTPUT | ((slot->feedthrough ? f->through_valid : f->direct_valid) ? 0 : EXCHANGE_OUTPUTS);
        else if (slot->group >= SERVED_REAL_PARAMETER && !f->parameters_valid)
            needs |= EXCHANGE_PARAMETERS;
    }
    return needs;
}

/* Serve a read of `size`-byte values from `buffer`: 1 and *status, or 0 if the call must be forwarded. */
static int fast_read(Shim *s, const fmi2ValueReference vr[], size_t n, unsigned int groups, const void *buffer,
                     size_t size, void *values, fmi2Status *status) {
    Fast *f = &s->fast;
    int needs = fast_needs(f, vr, n, groups);
    size_t i;
    if (needs < 0) return 0;
    s->error_logged = 0;
    if (f->after_step && (needs & NAMES_OUTPUT)) {
        f->eager = 1;
        f->after_step = 0;
    }
    needs &= ~NAMES_OUTPUT;
    if (needs) {
        if (fast_exchange(s, needs, 0.0, 0.0) < 0) {
            *status = fmi2Fatal;
            return 1;
        }
        if (needs & EXCHANGE_OUTPUTS) f->direct_valid = f->through_valid = 1;
        if (needs & EXCHANGE_PARAMETERS) f->parameters_valid = 1;
    }
    for (i = 0; i < n; i++)
        memcpy((char *)values + i * size, (const char *)buffer + f->slot[vr[i]].index * size, size);
    *status = settle(s, fmi2OK);
    return 1;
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

/* Log a refusal of the current call and return fmi2Error. */
static fmi2Status refuse(Shim *s, const char *format, ...) {
    char message[512];
    va_list arguments;
    va_start(arguments, format);
    vsnprintf(message, sizeof message, format, arguments);
    va_end(arguments);
    log_through(s, s->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

/* States are checked against the instance's own (saved_states.h): pythonfmu would take any pointer for a
   Python object. */
static fmi2Status refuse_state(Shim *s, const char *call) {
    return refuse(s, "%s is refused: the FMU state was not made by this instance (or was freed)", call);
}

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

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    fmi2FMUstate given;
    fmi2Status status;
    if (!s) return fmi2Error;
    if (!state) return refuse(s, "fmi2GetFMUstate is refused: its argument FMUstate is NULL");
    given = *state;
    if (given && !saved_has(&s->saved, given)) return refuse_state(s, "fmi2GetFMUstate");
    status = forward_fmi2GetFMUstate(c, state);
    if (status > fmi2Warning || *state == given) return status;
    if (given) { /* pythonfmu made a new state rather than fill the one given: the old one is freed */
        saved_remove(&s->saved, given);
        inner.fmi2FreeFMUstate(s->component, &given);
    }
    if (!saved_add(&s->saved, *state)) return fmi2Error;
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

/* pythonfmu copies `size` bytes whatever the state's length: it is given the length alone, once the buffer is
   known to hold it. */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Shim *s = (Shim *)c;
    size_t needed = 0;
    fmi2Status status;
    if (!s) return fmi2Error;
    if (!saved_has(&s->saved, state)) return refuse_state(s, "fmi2SerializeFMUstate");
    if (!bytes) return refuse(s, "fmi2SerializeFMUstate is refused: its argument serializedState is NULL");
    status = forward_fmi2SerializedFMUstateSize(c, state, &needed);
    if (status > fmi2Warning) return status;
    if (size < needed)
        return refuse(s, "fmi2SerializeFMUstate is refused: the buffer holds %zu bytes, and the state needs %zu "
                      "(fmi2SerializedFMUstateSize)", size, needed);
    return forward_fmi2SerializeFMUstate(c, state, bytes, needed);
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
        PythonCall call = python_enter();
        view = py.memory_view((char *)bytes, (long)size, PYBUF_READ);
        if (view) answer = py.call_method(s->fast.slave, "_shim_check_state", "(O)", view);
        if (answer) {
            refused = py.as_long(answer);
            py.decref(answer);
        } else {
            py.print_error();
        }
        if (view) py.decref(view);
        python_leave(call);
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
    if (s && refused_references(s, "fmi2SetReal", vr, n, v, READS_REAL, "Real")) return fmi2Error;
    if (!s || fast_needs(&s->fast, vr, n, 1u << SERVED_INPUT) < 0) return forward_fmi2SetReal(c, vr, n, v);
    for (i = 0; i < n; i++) s->fast.reals[s->fast.slot[vr[i]].index] = v[i];
    s->fast.through_valid = 0;
    if (s->fast.after_step) {
        s->fast.eager = 0;
        s->fast.after_step = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    fmi2Status status;
    if (c && refused_references((Shim *)c, "fmi2GetReal", vr, n, v, READS_REAL, "Real")) return fmi2Error;
    if (c && fast_read((Shim *)c, vr, n, READS_REAL, ((Shim *)c)->fast.reals, sizeof *v, v, &status)) return status;
    return forward_fmi2GetReal(c, vr, n, v);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    fmi2Status status;
    if (c && refused_references((Shim *)c, "fmi2GetInteger", vr, n, v, 1u << SERVED_INTEGER, "Integer"))
        return fmi2Error;
    if (c && fast_read((Shim *)c, vr, n, 1u << SERVED_INTEGER, ((Shim *)c)->fast.integers, sizeof *v, v, &status))
        return status;
    return forward_fmi2GetInteger(c, vr, n, v);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    fmi2Status status;
    if (c && refused_references((Shim *)c, "fmi2GetBoolean", vr, n, v, 1u << SERVED_BOOLEAN, "Boolean"))
        return fmi2Error;
    if (c && fast_read((Shim *)c, vr, n, 1u << SERVED_BOOLEAN, ((Shim *)c)->fast.booleans, sizeof *v, v, &status))
        return status;
    return forward_fmi2GetBoolean(c, vr, n, v);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Shim *s = (Shim *)c;
    int bits;
    if (!s || !s->fast.stepping) return forward_fmi2DoStep(c, t, h, noSetPrior);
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
        if (c && refused_references((Shim *)c, #name, vr, n, v, groups, type)) return fmi2Error;        \
        return forward_##name(c, vr, n, v);                                                            \
    }
CHECKED(fmi2SetInteger, const fmi2Integer, 1u << SERVED_INTEGER, "Integer")
CHECKED(fmi2SetBoolean, const fmi2Boolean, 1u << SERVED_BOOLEAN, "Boolean")
CHECKED(fmi2GetString, fmi2String, 0, "String") /* the FMUs have no String variable */
CHECKED(fmi2SetString, const fmi2String, 0, "String")
