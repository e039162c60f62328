/*
 * The pythonfmu FMUs' binary: the Python it starts in a host that is not a Python process, from what the FMU's
 * resources/PYTHON_RUNTIME says (see status_shim.c), and the host threads' calls into it.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

#include "shim.h"

PythonApi py;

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

char failure[8192];

int fail(const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(failure, sizeof failure, format, args);
    va_end(args);
    return 0;
}

/* The folder of a file: URI, percent-decoded, into out. */
void uri_to_path(const char *uri, char *out, size_t size) {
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

int ensure_python(const char *resources) {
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

PythonCall python_enter(void) {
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

void python_leave(PythonCall call) {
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


void python_take_turns(void) {
    if (!__atomic_load_n(&turn, __ATOMIC_ACQUIRE)) find_turn();
}
