/*
 * The inner loop of the fixed-step master (orchestrator/engine/stepping.py), in C.
 *
 * Python prepares the plan: for each FMU in feed-through order, its FMI
 * functions and the value references and signal columns of each of the four
 * phases of a communication point.  `quadcosim_run` then steps the system
 * from point k_begin to point k_end without returning to Python, so the
 * master costs a few array copies per FMI call.  It is loaded with ctypes;
 * the Python module it also forms carries no functions.
 *
 * At each point t_k = time[k] (the grid's decimal points, orchestrator/engine/grid.py), with step h:
 *   1. get the outputs that depend on no input, into the signal vector;
 *   2. for each member in order, set the inputs that feed its outputs, then
 *      get those outputs;
 *   3. record the signal vector as row k and check every value against the bound;
 *   4. unless k is the last point: set every other input, and step every member.
 *
 * A member is an FMU of FMI 2.0 or 3.0: FMI 3.0's get and set take the
 * number of values too, and its doStep returns four results, which are not
 * read (quadcosim asks for no event mode and no early return).  The types of
 * both are declared here, as the standards fix them, so the build needs no
 * FMI headers.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "_transfer.h"

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef int fmi2Status;
enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending };

typedef fmi2Status GetRealFunction(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status SetRealFunction(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
typedef fmi2Status DoStepFunction(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef int Get3Function(void *, const unsigned int[], size_t, double[], size_t);
typedef int Set3Function(void *, const unsigned int[], size_t, const double[], size_t);
typedef int DoStep3Function(void *, double, double, bool, bool *, bool *, bool *, double *);


typedef struct {
    fmi2Component instance;
    GetRealFunction *get_real;
    SetRealFunction *set_real;
    DoStepFunction *do_step;
    Transfer state;       /* outputs that depend on no input */
    Transfer feed_inputs; /* inputs that feed an output */
    Transfer feed;        /* outputs that depend on an input */
    Transfer inputs;      /* every other connected input */
    int64_t fmi_version;  /* 2, or 3: the functions above are FMI 3.0's */
} Member;

/* The calls timed per member, as in `seconds[member * CALLS + call]`. */
enum { CALL_GET, CALL_SET, CALL_STEP, CALLS };

enum { RUN_DONE = 0, RUN_FMI_FAILED = 1, RUN_DIVERGED = 2 };

typedef struct {
    int64_t point;   /* the communication point k reached */
    int64_t points;  /* rows recorded */
    int64_t member;  /* the member whose call failed */
    int64_t call;    /* which call (CALL_*) */
    int64_t status;  /* the FMI status it returned */
    int64_t column;  /* the first signal out of bounds */
} Stop;

typedef struct {
    double *seconds; /* NULL: no timing */
    struct timespec started;
} Clock;

static void tick(Clock *clock) {
    if (clock->seconds) clock_gettime(CLOCK_MONOTONIC, &clock->started);
}

static void tock(Clock *clock, int64_t member, int call) {
    struct timespec now;
    if (!clock->seconds) return;
    clock_gettime(CLOCK_MONOTONIC, &now);
    clock->seconds[member * CALLS + call] +=
        (double)(now.tv_sec - clock->started.tv_sec) + 1e-9 * (double)(now.tv_nsec - clock->started.tv_nsec);
}

static fmi2Status get(const Member *m, const Transfer *t, double *values, double *scratch) {
    fmi2Status status = m->fmi_version == 3
                            ? ((Get3Function *)(void *)m->get_real)(m->instance, t->refs, (size_t)t->n, scratch,
                                                                    (size_t)t->n)
                            : m->get_real(m->instance, t->refs, (size_t)t->n, scratch);
    for (int64_t i = 0; i < t->n; i++) values[t->columns[i]] = scratch[i];
    return status;
}

static fmi2Status set(const Member *m, const Transfer *t, const double *values, double *scratch) {
    for (int64_t i = 0; i < t->n; i++) scratch[i] = values[t->columns[i]];
    if (m->fmi_version == 3)
        return ((Set3Function *)(void *)m->set_real)(m->instance, t->refs, (size_t)t->n, scratch, (size_t)t->n);
    return m->set_real(m->instance, t->refs, (size_t)t->n, scratch);
}

static fmi2Status step(const Member *m, double t, double h) {
    bool event, terminate, early;
    double reached;
    if (m->fmi_version == 3)
        return ((DoStep3Function *)(void *)m->do_step)(m->instance, t, h, true, &event, &terminate, &early, &reached);
    return m->do_step(m->instance, t, h, 1);
}

#define CALL(member_index, kind, expression)                                  \
    do {                                                                       \
        fmi2Status status_;                                                    \
        tick(&clock);                                                          \
        status_ = (expression);                                                \
        tock(&clock, (member_index), (kind));                                  \
        if (status_ > fmi2Warning) {                                           \
            stop->member = (member_index);                                     \
            stop->call = (kind);                                               \
            stop->status = status_;                                            \
            return RUN_FMI_FAILED;                                             \
        }                                                                      \
    } while (0)

/*
 * Run points k_begin..k_end (k_end <= n_steps) of the loop above, recording
 * row k of `record` (n_columns wide) at each.  `values` is the signal vector,
 * carried between calls; `scratch` holds the widest transfer.  On return,
 * stop->points is the number of rows recorded so far, counted from row 0.
 */
__attribute__((visibility("default"))) int quadcosim_run(
    const Member *members, int64_t n_members, double *values, int64_t n_columns, double *record,
    int64_t k_begin, int64_t k_end, int64_t n_steps, const double *time, double h, double bound, double *scratch,
    double *seconds, Stop *stop) {
    Clock clock = {seconds, {0, 0}};
    stop->point = stop->points = k_begin;
    for (int64_t k = k_begin; k <= k_end; k++) {
        const double t = time[k];
        stop->point = k;
        for (int64_t j = 0; j < n_members; j++) {
            const Member *m = &members[j];
            if (m->state.n) CALL(j, CALL_GET, get(m, &m->state, values, scratch));
        }
        for (int64_t j = 0; j < n_members; j++) {
            const Member *m = &members[j];
            if (!m->feed.n) continue;
            if (m->feed_inputs.n) CALL(j, CALL_SET, set(m, &m->feed_inputs, values, scratch));
            CALL(j, CALL_GET, get(m, &m->feed, values, scratch));
        }
        memcpy(record + k * n_columns, values, (size_t)n_columns * sizeof *values);
        stop->points = k + 1;
        for (int64_t i = 0; i < n_columns; i++) {
            if (!(fabs(values[i]) <= bound)) { /* also catches NaN */
                stop->column = i;
                return RUN_DIVERGED;
            }
        }
        if (k == n_steps) break;
        for (int64_t j = 0; j < n_members; j++) {
            const Member *m = &members[j];
            if (m->inputs.n) CALL(j, CALL_SET, set(m, &m->inputs, values, scratch));
        }
        for (int64_t j = 0; j < n_members; j++) {
            const Member *m = &members[j];
            CALL(j, CALL_STEP, step(m, t, h));
        }
    }
    return RUN_DONE;
}

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_stepping",
    "The master's inner loop in C; loaded with ctypes by orchestrator.engine.stepping (see _stepping.c).", -1, NULL,
};

PyMODINIT_FUNC PyInit__stepping(void) { return PyModule_Create(&module); }
