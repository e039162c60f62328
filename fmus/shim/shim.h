/*
 * The pieces of the pythonfmu FMUs' binary (see status_shim.c) and what they share: the FMI status shim
 * (status_shim.c), the Python it starts in a host that has none (python.c), pythonfmu's library and its
 * exit-time workaround (pythonfmu.c), the fast path's buffers (fast_path.c) and the FMU states (states.c).
 * Compiled together into one library, with every symbol but the FMI functions hidden.
 */
#ifndef QUADCOSIM_SHIM_H
#define QUADCOSIM_SHIM_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "fmi_states.h"
#include "saved_states.h"

/* What this binary and slave.py agree on (INNER_NAME, PYTHON_RUNTIME, NEW_SLAVES and the EXCHANGE_, FLAG_ and
   ANSWER_ bits) comes from fmus/protocol.py as -D definitions: compile with python -m quadcosim.fmus.shim. */
#if !defined(INNER_NAME) || !defined(ANSWER_INITIALIZED) || !defined(SHIM_SOURCE_DIGEST)
#error "compile with the definitions of fmus/protocol.py: python -m quadcosim.fmus.shim"
#endif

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

typedef struct {
#define MEMBER(name) name##TYPE *name;
    FMI2_API(MEMBER)
#undef MEMBER
} InnerApi;
/* pythonfmu's own FMI functions (pythonfmu.c) */
extern InnerApi inner;


/* The Python C-API functions the fast path uses, looked up at run time. */
typedef void PyObject;
typedef struct {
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
} PythonApi;
extern PythonApi py;


typedef struct {
    int gil;   /* PyGILState_Ensure's answer */
    int *turn; /* the turn taken, if any */
} PythonCall;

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
    int state;        /* of the FMI state machine (fmi_states.h); an error leaves it Terminated */
    int error_logged;
    int host_logging; /* the host's loggingOn, as last set */
    Fast fast;
    SavedStates saved; /* the FMU states pythonfmu made for this instance */
    char name[256];
} Shim;

/* -- python.c ---------------------------------------------------------------------------------------------- */
extern char failure[8192]; /* why the FMU cannot be instantiated in this process */
int fail(const char *format, ...);
void uri_to_path(const char *uri, char *out, size_t size);
/* Make the Python C-API available in a host that does not have it; 0 and `failure` if it cannot be. */
int ensure_python(const char *resources);
/* Take the turn and the GIL; python_leave gives them back. */
PythonCall python_enter(void);
void python_leave(PythonCall call);
/* With the GIL: from now on, host threads take turns to call into Python (once per process). */
void python_take_turns(void);

/* -- pythonfmu.c ------------------------------------------------------------------------------------------- */
int load_inner(void);
/* Have pythonfmu pass on to the host what Python logged (for a call the shim served without it). */
void pass_on_messages(fmi2Component component);

/* -- fast_path.c ------------------------------------------------------------------------------------------- */
void fast_expect(void);
void fast_attach(Fast *f);
void fast_detach(Fast *f);
int fast_exchange(Shim *s, int what, double t, double h);
void fast_leave(Shim *s);
/* After a state was set: use the buffers, and take the state machine's state, as Python's own state says. */
void fast_follow_state(Shim *s);
int fast_needs(const Fast *f, const fmi2ValueReference vr[], size_t n, unsigned int groups);
/* Serve a read from `buffer`: 1 and *status (before `settle`), or 0 if the call must be forwarded. */
int fast_read(Shim *s, const fmi2ValueReference vr[], size_t n, unsigned int groups, const void *buffer,
              size_t size, void *values, fmi2Status *status);

/* -- status_shim.c ----------------------------------------------------------------------------------------- */
void log_through(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...);
/* fmi2Error where the Python side logged an error during the call, else the call's status; an error leaves the
   instance Terminated. */
fmi2Status settle(Shim *s, fmi2Status status);
/* Log a refusal of the current call and return fmi2Error; the instance is then Terminated. */
fmi2Status refuse(Shim *s, const char *format, ...);
/* The calls forwarded to pythonfmu as they are, for the pieces that stand in front of them. */
fmi2Status forward_fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state);
fmi2Status forward_fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state);
fmi2Status forward_fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state);
fmi2Status forward_fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size);
fmi2Status forward_fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size);
fmi2Status forward_fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                           fmi2FMUstate *state);

#endif
