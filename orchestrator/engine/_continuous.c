/*
 * The continuous-time master's loop (orchestrator/engine/continuous.py), in C, integrated by SUNDIALS CVODE.
 *
 * The continuous states of every member form one vector X.  Its derivative
 * at (t, X) is evaluated as a communication point of the co-simulation is:
 * every member gets t and its states; the outputs that depend on no input
 * are read; in feed-through order each member's feeding inputs are set and
 * its other outputs read; every other input is set; every member's
 * derivatives are read.  CVODE (BDF, Newton with a dense direct solver)
 * integrates X from event to event:
 *
 *   - a time event is the earliest next event time a member announced; it is
 *     CVODE's stop time, so no step crosses it;
 *   - a state event is a root of an event indicator, found by CVODE's root
 *     finding (FMI's domains z > 0 and z <= 0: a z of 0 is given as the
 *     least negative number);
 *   - a step event is a member asking for one in fmiCompletedIntegratorStep.
 *
 * At an event every member enters event mode and updates its discrete
 * states, the outputs propagating between updates, until none needs another;
 * then CVODE restarts from the states after it (CVodeReInit keeps its memory,
 * linear solver and options), with the first step of the last restart.  The outputs are recorded at each
 * t_k = time[k] from CVODE's interpolant; a point at an event is recorded
 * after it.
 *
 * The loop's Jacobian dXdot/dX comes from the members' directional
 * derivatives: along each unit seed of a state or a connected input, the
 * derivatives of the outputs and of the state derivatives.  In feed-through
 * order the outputs' total derivatives dy/dX are then known before they are
 * used: dy/dX = dy/dx + dy/du dy_source/dX, and dXdot/dX = dxdot/dx + dxdot/du
 * dy_source/dX.  Where a member gives no directional derivatives, CVODE
 * differences the loop itself.
 *
 * CVODE is not linked: Python passes the addresses of its functions (from
 * FMPy's SUNDIALS libraries), so the build needs neither SUNDIALS' nor FMI's
 * headers.  Their types are declared here as SUNDIALS 7 and the FMI
 * standards fix them.  The loop runs in calls of a bounded number of steps,
 * so that Python sees signals and updates the progress between them.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "_transfer.h"

/* -- FMI ---------------------------------------------------------------------------------------------- */
typedef unsigned int ValueReference;
enum { fmiOK, fmiWarning, fmiDiscard, fmiError, fmiFatal };

typedef struct {
    int newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged,
        valuesOfContinuousStatesChanged, nextEventTimeDefined;
    double nextEventTime;
} fmi2EventInfo;

typedef int SetTimeFunction(void *, double);
typedef int VectorFunction(void *, double *, size_t); /* set/get states, derivatives, indicators */
typedef int Get2Function(void *, const ValueReference[], size_t, double[]);
typedef int Get3Function(void *, const ValueReference[], size_t, double[], size_t);
typedef int ModeFunction(void *);
typedef int NewDiscreteStates2Function(void *, fmi2EventInfo *);
typedef int UpdateDiscreteStates3Function(void *, bool *, bool *, bool *, bool *, bool *, double *);
typedef int CompletedStep2Function(void *, int, int *, int *);
typedef int CompletedStep3Function(void *, bool, bool *, bool *);
typedef int Directional2Function(void *, const ValueReference[], size_t, const ValueReference[], size_t,
                                 const double[], double[]);
typedef int Directional3Function(void *, const ValueReference[], size_t, const ValueReference[], size_t,
                                 const double[], size_t, double[], size_t);

/* A member's functions, in the order of continuous.py's CALLS (FMI 3.0's namesakes where fmi_version is 3). */
enum {
    CALL_SET_TIME, CALL_SET_STATES, CALL_GET_STATES, CALL_GET_DERIVATIVES, CALL_GET_INDICATORS, CALL_GET_REAL,
    CALL_SET_REAL, CALL_ENTER_EVENT_MODE, CALL_NEW_DISCRETE_STATES, CALL_ENTER_CONTINUOUS_TIME_MODE,
    CALL_COMPLETED_STEP, CALL_DIRECTIONAL, CALLS
};


typedef struct {
    void *instance;
    void *functions[CALLS];
    int64_t fmi_version;
    int64_t n_states, n_indicators;
    int64_t completed_step; /* it needs fmiCompletedIntegratorStep after each step */
    int64_t for_indicators; /* the event indicators need it evaluated: it has some, or feeds one that does */
    Transfer free;        /* outputs that depend on no input */
    Transfer feed_inputs; /* inputs that feed an output */
    Transfer fed;         /* outputs that depend on an input */
    Transfer rest;        /* every other connected input */
    /* for the Jacobian, where `linearised`: unknowns are free, fed and then the derivatives; knowns the states
       and then the connected inputs (columns: their sources) */
    int64_t linearised;
    const ValueReference *unknowns; /* free.n + fed.n + n_states */
    Transfer knowns;                /* n_states + inputs; the states' columns are unused */
} Member;

/* -- SUNDIALS 7 --------------------------------------------------------------------------------------- */
typedef void *Context, *Vector, *Matrix, *LinearSolver, *NonlinearSolver;
typedef int RhsFunction(double, Vector, Vector, void *);
typedef int RootFunction(double, Vector, double *, void *);
typedef int JacobianFunction(double, Vector, Vector, Matrix, void *, Vector, Vector, Vector);
typedef void ErrorHandler(int, const char *, const char *, const char *, int, void *, Context);

/* The SUNDIALS functions used, in the order of continuous.py's SUNDIALS_FUNCTIONS. */
typedef struct {
    int (*context_create)(int, Context *);
    int (*context_free)(Context *);
    int (*clear_error_handlers)(Context);
    int (*push_error_handler)(Context, ErrorHandler *, void *);
    Vector (*new_vector)(int64_t, Context);
    double *(*vector_data)(Vector);
    void (*destroy_vector)(Vector);
    Matrix (*dense_matrix)(int64_t, int64_t, Context);
    double *(*matrix_data)(Matrix);
    void (*destroy_matrix)(Matrix);
    LinearSolver (*dense_solver)(Vector, Matrix, Context);
    int (*free_solver)(LinearSolver);
    void *(*create)(int, Context);
    int (*init)(void *, RhsFunction *, double, Vector);
    int (*reinit)(void *, double, Vector);
    int (*tolerances)(void *, double, double);
    int (*set_user_data)(void *, void *);
    int (*set_linear_solver)(void *, LinearSolver, Matrix);
    int (*set_jacobian)(void *, JacobianFunction *);
    int (*root_init)(void *, int, RootFunction *);
    int (*no_inactive_root_warning)(void *);
    int (*set_stop_time)(void *, double);
    int (*set_max_steps)(void *, long);
    int (*step)(void *, double, Vector, double *, int);
    int (*interpolate)(void *, double, int, Vector);
    int (*free)(void **);
    int (*setups)(void *, long *);
    int (*error_test_failures)(void *, long *);
    int (*set_max_hnil_warnings)(void *, int);
    NonlinearSolver (*fixed_point)(Vector, int, Context);
    int (*set_nonlinear_solver)(void *, NonlinearSolver);
    int (*free_nonlinear_solver)(NonlinearSolver);
    int (*set_init_step)(void *, double);
    int (*last_step)(void *, double *);
} Sundials;

enum { CV_ADAMS = 1, CV_BDF = 2, CV_ONE_STEP = 2, CV_SUCCESS = 0, CV_TSTOP_RETURN = 1, CV_ROOT_RETURN = 2 };

/* -- the loop ----------------------------------------------------------------------------------------- */
enum {
    RUN_DONE, RUN_PAUSED, RUN_FMI_FAILED, RUN_DIVERGED, RUN_NOT_FINITE, RUN_INTEGRATOR_FAILED, RUN_EVENTS_PILE_UP,
    RUN_STUCK, RUN_NOT_SETTLED, RUN_TERMINATED
};

enum { EVENT_NONE, EVENT_TIME, EVENT_STATE, EVENT_STEP };

/* CVODE's two integrators, and the choice between them (cvode.py's METHODS). */
enum { BDF, ADAMS, INTEGRATORS };
enum { METHOD_BDF = BDF, METHOD_ADAMS = ADAMS, METHOD_AUTO };

typedef struct {
    void *memory;      /* CVODE's */
    double first_step; /* the first step it took after its last restart (0: none yet) */
} Integrator;

/* Where `quadcosim_continuous_run` stopped and, on failure, why. */
typedef struct {
    int64_t points;  /* rows recorded, counted from row 0 */
    double time;     /* the time reached */
    int64_t member;  /* RUN_FMI_FAILED, RUN_NOT_SETTLED, RUN_TERMINATED: the member; RUN_NOT_FINITE: the state */
    int64_t call;    /* RUN_FMI_FAILED: which call (CALL_*) */
    int64_t status;  /* RUN_FMI_FAILED: its FMI status; RUN_INTEGRATOR_FAILED: CVODE's flag */
    int64_t column;  /* RUN_DIVERGED: the first signal out of bounds */
    char message[400]; /* RUN_INTEGRATOR_FAILED: CVODE's last message */
} Stop;

/* What the integration counted, as continuous.py's STATISTICS. */
typedef struct {
    int64_t derivatives, jacobians, time_events, state_events, step_events, steps, adams_steps, setups,
        error_test_failures;
} Statistics;

typedef struct {
    const Sundials *cv;
    const Member *members;
    int64_t n_members, n_columns, n_states, n_indicators, n_steps;
    const double *time; /* the points t_k, k = 0..n_steps (the grid's, orchestrator/engine/grid.py) */
    double h, bound, on_grid, stop_time;
    int64_t max_events, max_evaluations;
    bool completed_steps; /* a member needs fmiCompletedIntegratorStep */
    double *values, *scratch, *row, *partials, *dy; /* row: one of the Jacobian; dy: dy/dX, n_columns rows of n_states */
    double *last_jacobian;             /* the last one evaluated */
    bool have_jacobian, reuse_jacobian; /* one was evaluated; the next call of `jacobian` takes it */
    Context context;
    Integrator integrators[INTEGRATORS]; /* a memory NULL where the method does not use it */
    int method;      /* METHOD_* */
    int active;      /* the integrator of this segment */
    /* METHOD_AUTO: a segment that ends at a time event closer than `short_segment` (s) runs under Adams, which
       restarts cheaper, others under BDF, whose steps grow where the loop is stiff; an Adams segment of more than
       `adams_steps` steps finds the loop `stiff`, and BDF runs from then on */
    double short_segment;
    int64_t adams_steps;
    bool stiff;
    int64_t segment_steps; /* since the last restart */
    Vector X, Xk; /* the state, and its interpolant at a point */
    Matrix A;
    LinearSolver solver;             /* BDF's Newton iteration solves with A */
    NonlinearSolver fixed_point;     /* Adams' functional iteration */
    double t;          /* the time of X */
    bool restarted;    /* X is the state at t after an event or the start: CVODE has not stepped since */
    int pending_event; /* EVENT_*: the event the last step ended in, not yet handled */
    bool first_of_segment; /* no step yet since the last restart */
    double next_event; /* the earliest time event announced (INFINITY: none) */
    int64_t k;         /* the next point to record */
    int64_t events, evaluations; /* since the last recorded point */
    Stop *stop;        /* where a failure inside a callback is noted */
    int failure;       /* RUN_*: a failure noted in a callback */
    Statistics statistics;
} Loop;

#define F(m, call, type) ((type *)(m)->functions[call])
#define CVODE(L) ((L)->integrators[(L)->active].memory)

static int fail(Loop *L, int64_t member, int call, int status) {
    L->stop->member = member;
    L->stop->call = call;
    L->stop->status = status;
    L->failure = RUN_FMI_FAILED;
    return RUN_FMI_FAILED;
}

#define CALL(j, call, expression)                                                   \
    do {                                                                             \
        int status_ = (expression);                                                  \
        if (status_ > fmiWarning) return fail(L, (j), (call), status_);             \
    } while (0)

static int get_real(const Member *m, const Transfer *t, double *values, double *scratch) {
    int status = m->fmi_version == 3
                     ? F(m, CALL_GET_REAL, Get3Function)(m->instance, t->refs, (size_t)t->n, scratch, (size_t)t->n)
                     : F(m, CALL_GET_REAL, Get2Function)(m->instance, t->refs, (size_t)t->n, scratch);
    for (int64_t i = 0; i < t->n; i++) values[t->columns[i]] = scratch[i];
    return status;
}

static int set_real(const Member *m, const Transfer *t, const double *values, double *scratch) {
    for (int64_t i = 0; i < t->n; i++) scratch[i] = values[t->columns[i]];
    return m->fmi_version == 3
               ? F(m, CALL_SET_REAL, Get3Function)(m->instance, t->refs, (size_t)t->n, scratch, (size_t)t->n)
               : F(m, CALL_SET_REAL, Get2Function)(m->instance, t->refs, (size_t)t->n, scratch);
}

/* Propagate the outputs into the signal vector and the inputs, in feed-through order; of the members the event
   indicators need alone, with `for_indicators`. */
static int propagate(Loop *L, bool for_indicators) {
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        if (for_indicators && !m->for_indicators) continue;
        if (m->free.n) CALL(j, CALL_GET_REAL, get_real(m, &m->free, L->values, L->scratch));
    }
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        if (for_indicators && !m->for_indicators) continue;
        if (m->feed_inputs.n) CALL(j, CALL_SET_REAL, set_real(m, &m->feed_inputs, L->values, L->scratch));
        if (m->fed.n) CALL(j, CALL_GET_REAL, get_real(m, &m->fed, L->values, L->scratch));
    }
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        if (for_indicators && !m->for_indicators) continue;
        if (m->rest.n) CALL(j, CALL_SET_REAL, set_real(m, &m->rest, L->values, L->scratch));
    }
    return RUN_DONE;
}

/* Give every member (with `for_indicators`, those the indicators need) time t and its states of X, and
   propagate. */
static int evaluate_some(Loop *L, double t, const double *X, bool for_indicators) {
    const double *x = X;
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        if (!for_indicators || m->for_indicators) {
            CALL(j, CALL_SET_TIME, F(m, CALL_SET_TIME, SetTimeFunction)(m->instance, t));
            if (m->n_states)
                CALL(j, CALL_SET_STATES,
                     F(m, CALL_SET_STATES, VectorFunction)(m->instance, (double *)x, (size_t)m->n_states));
        }
        x += m->n_states;
    }
    return propagate(L, for_indicators);
}

static int evaluate(Loop *L, double t, const double *X) { return evaluate_some(L, t, X, false); }

static int vector_call(Loop *L, int call, double *out) {
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        const int64_t n = call == CALL_GET_INDICATORS ? m->n_indicators : m->n_states;
        if (n) CALL(j, call, F(m, call, VectorFunction)(m->instance, out, (size_t)n));
        out += n;
    }
    return RUN_DONE;
}

static int derivative(double t, Vector y, Vector ydot, void *data) {
    Loop *L = data;
    L->statistics.derivatives++;
    if (++L->evaluations > L->max_evaluations) {
        L->failure = RUN_STUCK;
        return -1;
    }
    if (evaluate(L, t, L->cv->vector_data(y)) || vector_call(L, CALL_GET_DERIVATIVES, L->cv->vector_data(ydot)))
        return -1;
    const double *dx = L->cv->vector_data(ydot);
    for (int64_t i = 0; i < L->n_states; i++) {
        if (!isfinite(dx[i])) {
            L->stop->member = i;
            L->failure = RUN_NOT_FINITE;
            return -1;
        }
    }
    return 0;
}

static int indicators(double t, Vector y, double *z, void *data) {
    Loop *L = data;
    if (evaluate_some(L, t, L->cv->vector_data(y), true) || vector_call(L, CALL_GET_INDICATORS, z)) return -1;
    for (int64_t i = 0; i < L->n_indicators; i++) /* FMI's z = 0 is in the domain z <= 0 */
        if (z[i] == 0.0) z[i] = -DBL_TRUE_MIN;
    return 0;
}

/* partials = d(unknowns)/d(known i) of member m, along the unit seed of known i (a column of n_unknowns). */
static int directional(Loop *L, int64_t j, int64_t i, int64_t n_unknowns, double *partials) {
    const Member *m = &L->members[j];
    const double one = 1.0;
    const ValueReference *known = &m->knowns.refs[i];
    int status = m->fmi_version == 3
                     ? F(m, CALL_DIRECTIONAL, Directional3Function)(m->instance, m->unknowns, (size_t)n_unknowns,
                                                                    known, 1, &one, 1, partials, (size_t)n_unknowns)
                     : F(m, CALL_DIRECTIONAL, Directional2Function)(m->instance, m->unknowns, (size_t)n_unknowns,
                                                                    known, 1, &one, partials);
    if (status > fmiWarning) return fail(L, j, CALL_DIRECTIONAL, status);
    return RUN_DONE;
}

/*
 * Row `row` of a member's total derivative along X (n_states wide, into `out`): its partials along the
 * member's own states, plus along each connected input times that input's source row of dy/dX.
 */
static void total(const Loop *L, const Member *m, int64_t offset, const double *partials, int64_t n_unknowns,
                  int64_t row, double *out) {
    memset(out, 0, (size_t)L->n_states * sizeof *out);
    for (int64_t s = 0; s < m->n_states; s++) out[offset + s] = partials[s * n_unknowns + row];
    for (int64_t i = m->n_states; i < m->knowns.n; i++) {
        const double p = partials[i * n_unknowns + row];
        if (p == 0.0) continue;
        const double *source = &L->dy[m->knowns.columns[i] * L->n_states];
        for (int64_t c = 0; c < L->n_states; c++) out[c] += p * source[c];
    }
}

static int jacobian(double t, Vector y, Vector fy, Matrix J, void *data, Vector t1, Vector t2, Vector t3) {
    Loop *L = data;
    double *out = L->cv->matrix_data(J); /* column-major, n_states square */
    double *row = L->row;
    const size_t size = (size_t)(L->n_states * L->n_states) * sizeof *out;
    if (L->reuse_jacobian) { /* the first after a restart: the last one, which Newton's iteration can take */
        L->reuse_jacobian = false;
        memcpy(out, L->last_jacobian, size);
        return 0;
    }
    L->statistics.jacobians++;
    if (evaluate(L, t, L->cv->vector_data(y))) return -1;
    memset(L->dy, 0, (size_t)(L->n_columns * L->n_states) * sizeof *L->dy);
    /* every member's partials, then the free outputs' rows of dy/dX (they depend on states alone) */
    double *partials = L->partials;
    int64_t offset = 0;
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        const int64_t n_unknowns = m->free.n + m->fed.n + m->n_states;
        if (m->linearised) {
            for (int64_t i = 0; i < m->knowns.n; i++)
                if (directional(L, j, i, n_unknowns, &partials[i * n_unknowns])) return -1;
            for (int64_t o = 0; o < m->free.n; o++)
                total(L, m, offset, partials, n_unknowns, o, &L->dy[m->free.columns[o] * L->n_states]);
            partials += m->knowns.n * n_unknowns;
        }
        offset += m->n_states;
    }
    /* in feed-through order, the fed outputs' rows; then the derivatives' */
    for (int pass = 0; pass < 2; pass++) {
        partials = L->partials;
        offset = 0;
        for (int64_t j = 0; j < L->n_members; j++) {
            const Member *m = &L->members[j];
            const int64_t n_unknowns = m->free.n + m->fed.n + m->n_states;
            if (m->linearised) {
                if (pass == 0) {
                    for (int64_t o = 0; o < m->fed.n; o++)
                        total(L, m, offset, partials, n_unknowns, m->free.n + o,
                              &L->dy[m->fed.columns[o] * L->n_states]);
                } else {
                    for (int64_t s = 0; s < m->n_states; s++) {
                        total(L, m, offset, partials, n_unknowns, m->free.n + m->fed.n + s, row);
                        for (int64_t c = 0; c < L->n_states; c++) out[c * L->n_states + offset + s] = row[c];
                    }
                }
                partials += m->knowns.n * n_unknowns;
            }
            offset += m->n_states;
        }
    }
    memcpy(L->last_jacobian, out, size);
    L->have_jacobian = true;
    return 0;
}

static void on_error(int line, const char *function, const char *file, const char *message, int code, void *data,
                     Context context) {
    Loop *L = data;
    snprintf(L->stop->message, sizeof L->stop->message, "%s", message ? message : "");
}

/* The event at L->t: event mode, the discrete states updated until no member needs more, continuous-time mode;
   X and the next time event are read after it. */
static int event(Loop *L, int64_t max_iterations) {
    double *X = L->cv->vector_data(L->X);
    if (++L->events > L->max_events) return L->failure = RUN_EVENTS_PILE_UP;
    if (evaluate(L, L->t, X)) return L->failure;
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        CALL(j, CALL_ENTER_EVENT_MODE, F(m, CALL_ENTER_EVENT_MODE, ModeFunction)(m->instance));
    }
    L->next_event = INFINITY;
    bool needed = true;
    for (int64_t iteration = 0; needed; iteration++) {
        if (iteration == max_iterations) return L->failure = RUN_NOT_SETTLED;
        needed = false;
        L->next_event = INFINITY;
        for (int64_t j = 0; j < L->n_members; j++) {
            const Member *m = &L->members[j];
            bool more, terminate, defined;
            double next;
            if (m->fmi_version == 3) {
                bool nominals, values;
                CALL(j, CALL_NEW_DISCRETE_STATES, F(m, CALL_NEW_DISCRETE_STATES, UpdateDiscreteStates3Function)(
                                                      m->instance, &more, &terminate, &nominals, &values, &defined,
                                                      &next));
            } else {
                fmi2EventInfo info = {0};
                CALL(j, CALL_NEW_DISCRETE_STATES,
                     F(m, CALL_NEW_DISCRETE_STATES, NewDiscreteStates2Function)(m->instance, &info));
                more = info.newDiscreteStatesNeeded, terminate = info.terminateSimulation;
                defined = info.nextEventTimeDefined, next = info.nextEventTime;
            }
            if (terminate) {
                L->stop->member = j;
                return L->failure = RUN_TERMINATED;
            }
            needed |= more;
            if (defined && next < L->next_event) L->next_event = next;
        }
        if (propagate(L, false)) return L->failure;
    }
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        CALL(j, CALL_ENTER_CONTINUOUS_TIME_MODE, F(m, CALL_ENTER_CONTINUOUS_TIME_MODE, ModeFunction)(m->instance));
    }
    if (vector_call(L, CALL_GET_STATES, X)) return L->failure;
    return RUN_DONE;
}

/* Add CVODE's counts since its last restart to `statistics`. */
static void add_counts(const Loop *L, Statistics *statistics) {
    long count = 0;
    if (L->cv->setups(CVODE(L), &count) == CV_SUCCESS) statistics->setups += count;
    if (L->cv->error_test_failures(CVODE(L), &count) == CV_SUCCESS) statistics->error_test_failures += count;
}

/* CVODE restarted at L->t from L->X (with METHOD_AUTO, the integrator the segment's length asks for), its stop
   time the next time event or the end. */
static int restart(Loop *L) {
    const Sundials *cv = L->cv;
    add_counts(L, &L->statistics); /* of the integrator so far: a restart sets them to 0 */
    const double stop_time = fmin(L->next_event, L->stop_time);
    if (L->method == METHOD_AUTO) L->active = !L->stiff && stop_time - L->t < L->short_segment ? ADAMS : BDF;
    Integrator *integrator = &L->integrators[L->active];
    int flag = cv->reinit(integrator->memory, L->t, L->X);
    if (flag == CV_SUCCESS && stop_time > L->t) flag = cv->set_stop_time(integrator->memory, stop_time);
    /* the step the last segment began with, sparing CVODE its estimate (a few evaluations of the derivative); its
       error test shortens one too long, and one too short costs a step or two, as CVODE lengthens its first steps
       up to tenfold each (measured: 13 % fewer evaluations between noise samples than with its estimate, and far
       more with half that step) */
    if (flag == CV_SUCCESS && integrator->first_step > 0)
        flag = cv->set_init_step(integrator->memory, integrator->first_step);
    L->first_of_segment = true;
    L->segment_steps = 0;
    L->restarted = true;
    L->reuse_jacobian = L->have_jacobian;
    if (flag != CV_SUCCESS) {
        L->stop->status = flag;
        return L->failure = RUN_INTEGRATOR_FAILED;
    }
    return RUN_DONE;
}

/* CVODE's integrator `which` created and set up at t0 from L->X; CVODE's flag. */
static int set_up(Loop *L, int which, double rtol, double atol, bool exact_jacobian) {
    const Sundials *cv = L->cv;
    void *memory = L->integrators[which].memory = cv->create(which == ADAMS ? CV_ADAMS : CV_BDF, L->context);
    if (!memory) return -1;
    int flag = cv->init(memory, derivative, L->time[0], L->X);
    if (!flag) flag = cv->tolerances(memory, rtol, atol);
    if (!flag) flag = cv->set_user_data(memory, L);
    if (!flag && which == ADAMS) flag = cv->set_nonlinear_solver(memory, L->fixed_point);
    if (!flag && which == BDF) flag = cv->set_linear_solver(memory, L->solver, L->A);
    if (!flag && which == BDF && exact_jacobian) flag = cv->set_jacobian(memory, jacobian);
    if (!flag && L->n_indicators) flag = cv->root_init(memory, (int)L->n_indicators, indicators);
    if (!flag && L->n_indicators) flag = cv->no_inactive_root_warning(memory);
    if (!flag) flag = cv->set_max_hnil_warnings(memory, -1); /* its warnings would go to stderr */
    if (!flag) flag = cv->set_max_steps(memory, -1);         /* no limit per call: this loop bounds the steps */
    return flag;
}

static void release(Loop *L) {
    const Sundials *cv = L->cv;
    for (int i = 0; i < INTEGRATORS; i++)
        if (L->integrators[i].memory) cv->free(&L->integrators[i].memory);
    if (L->solver) cv->free_solver(L->solver);
    if (L->fixed_point) cv->free_nonlinear_solver(L->fixed_point);
    if (L->A) cv->destroy_matrix(L->A);
    if (L->X) cv->destroy_vector(L->X);
    if (L->Xk) cv->destroy_vector(L->Xk);
    if (L->context) cv->context_free(&L->context);
    free(L->values);
    free(L->scratch);
    free(L->row);
    free(L->partials);
    free(L->dy);
    free(L->last_jacobian);
    free(L);
}

__attribute__((visibility("default"))) void quadcosim_continuous_free(Loop *L) {
    if (L) release(L);
}

/*
 * A loop over `members` (in feed-through order), its CVODE set up at time[0] from the states X0 (in member order),
 * after the event of initialisation; `next_event` is the first time event.  CVODE runs BDF with Newton's
 * iteration (the loop's exact Jacobian where `exact_jacobian`, else CVODE's differences), Adams-Moulton with
 * functional iteration, for a loop that is not stiff, or either segment by segment (`method`, METHOD_*; see
 * Loop's short_segment).
 * NULL if memory or CVODE fails (stop->status: CVODE's flag, 0 for memory).
 */
__attribute__((visibility("default"))) Loop *quadcosim_continuous_new(
    const Sundials *cv, const Member *members, int64_t n_members, int64_t n_columns, const double *X0,
    double next_event, const double *time, double h, int64_t n_steps, double rtol, double atol, double bound,
    int64_t max_events, int64_t max_evaluations, bool exact_jacobian, int method, double short_segment,
    int64_t adams_steps, Stop *stop) {
    Loop *L = calloc(1, sizeof *L);
    if (!L) return NULL;
    int64_t n_states = 0, n_indicators = 0, widest = 1, n_partials = 1;
    for (int64_t j = 0; j < n_members; j++) {
        const Member *m = &members[j];
        const Transfer *transfers[] = {&m->free, &m->feed_inputs, &m->fed, &m->rest};
        n_states += m->n_states;
        n_indicators += m->n_indicators;
        for (int i = 0; i < 4; i++) widest = transfers[i]->n > widest ? transfers[i]->n : widest;
        if (m->linearised) n_partials += m->knowns.n * (m->free.n + m->fed.n + m->n_states);
    }
    *L = (Loop){.cv = cv, .members = members, .n_members = n_members, .n_columns = n_columns,
                .n_states = n_states, .n_indicators = n_indicators, .n_steps = n_steps, .time = time, .h = h,
                .bound = bound, .on_grid = 1e-9 * h, .stop_time = time[n_steps],
                .max_events = max_events, .max_evaluations = max_evaluations, .t = time[0], .next_event = next_event,
                .stop = stop, .method = method, .short_segment = short_segment, .adams_steps = adams_steps};
    for (int64_t j = 0; j < n_members; j++) L->completed_steps |= members[j].completed_step != 0;
    L->values = calloc((size_t)n_columns + 1, sizeof(double));
    L->scratch = calloc((size_t)widest, sizeof(double));
    L->row = calloc((size_t)n_states + 1, sizeof(double));
    L->partials = calloc((size_t)n_partials, sizeof(double));
    L->dy = calloc((size_t)(n_columns * n_states) + 1, sizeof(double));
    L->last_jacobian = calloc((size_t)(n_states * n_states) + 1, sizeof(double));
    stop->status = 0;
    if (!L->values || !L->scratch || !L->row || !L->partials || !L->dy || !L->last_jacobian || cv->context_create(0, &L->context))
        goto failed;
    cv->clear_error_handlers(L->context);
    cv->push_error_handler(L->context, on_error, L);
    /* CVODE needs at least one state: a system without any integrates a dummy one that stays 0 */
    L->X = cv->new_vector(n_states ? n_states : 1, L->context);
    L->Xk = cv->new_vector(n_states ? n_states : 1, L->context);
    if (!L->X || !L->Xk) goto failed;
    if (method != METHOD_BDF) {
        L->fixed_point = cv->fixed_point(L->X, 0, L->context);
        if (!L->fixed_point) goto failed;
    }
    if (method != METHOD_ADAMS) {
        L->A = cv->dense_matrix(n_states ? n_states : 1, n_states ? n_states : 1, L->context);
        L->solver = L->A ? cv->dense_solver(L->X, L->A, L->context) : NULL;
        if (!L->solver) goto failed;
    }
    memcpy(cv->vector_data(L->X), X0, (size_t)n_states * sizeof(double));
    if (!n_states) cv->vector_data(L->X)[0] = 0.0;
    int flag = 0;
    for (int which = 0; which < INTEGRATORS && !flag; which++)
        if (method == METHOD_AUTO || method == which) flag = set_up(L, which, rtol, atol, exact_jacobian);
    L->active = method == METHOD_ADAMS ? ADAMS : BDF;
    if (!flag) flag = restart(L);
    if (flag) {
        stop->status = flag;
        goto failed;
    }
    L->failure = RUN_DONE;
    return L;
failed:
    release(L);
    return NULL;
}

/* The loop's Jacobian dXdot/dX at (t, X) into `out` (n_states square, column-major); 0, or -1 on failure. */
__attribute__((visibility("default"))) int quadcosim_continuous_jacobian(Loop *L, double t, const double *X,
                                                                         double *out) {
    const Sundials *cv = L->cv;
    const int64_t n = L->n_states ? L->n_states : 1;
    Matrix J = cv->dense_matrix(n, n, L->context);
    Vector y = cv->new_vector(n, L->context);
    int flag = -1;
    if (J && y) {
        memcpy(cv->vector_data(y), X, (size_t)L->n_states * sizeof(double));
        L->reuse_jacobian = false;
        flag = jacobian(t, y, NULL, J, L, NULL, NULL, NULL);
        if (!flag) memcpy(out, cv->matrix_data(J), (size_t)(n * n) * sizeof(double));
    }
    if (J) cv->destroy_matrix(J);
    if (y) cv->destroy_vector(y);
    return flag;
}

/* Record point L->k from the state X at time t: the outputs, checked against the bound. */
static int record_point(Loop *L, double *record, double t, const double *X) {
    if (evaluate(L, t, X)) return L->failure;
    memcpy(record + L->k * L->n_columns, L->values, (size_t)L->n_columns * sizeof(double));
    L->stop->points = ++L->k;
    L->events = L->evaluations = 0;
    for (int64_t i = 0; i < L->n_columns; i++) {
        if (!(fabs(L->values[i]) <= L->bound)) { /* also catches NaN */
            L->stop->column = i;
            return L->failure = RUN_DIVERGED;
        }
    }
    return RUN_DONE;
}

/* fmiCompletedIntegratorStep at the step's end (t, X), of every member that needs it; whether one asks for an
   event. */
static int completed_step(Loop *L, double t, const double *X, bool *step_event) {
    *step_event = false;
    if (!L->completed_steps) return RUN_DONE;
    if (evaluate(L, t, X)) return L->failure;
    for (int64_t j = 0; j < L->n_members; j++) {
        const Member *m = &L->members[j];
        bool enter = false, terminate = false;
        if (!m->completed_step) continue;
        if (m->fmi_version == 3) {
            CALL(j, CALL_COMPLETED_STEP, F(m, CALL_COMPLETED_STEP, CompletedStep3Function)(m->instance, true, &enter,
                                                                                           &terminate));
        } else {
            int enter2 = 0, terminate2 = 0;
            CALL(j, CALL_COMPLETED_STEP, F(m, CALL_COMPLETED_STEP, CompletedStep2Function)(m->instance, 1, &enter2,
                                                                                           &terminate2));
            enter = enter2, terminate = terminate2;
        }
        if (terminate) {
            L->stop->member = j;
            return L->failure = RUN_TERMINATED;
        }
        *step_event |= enter;
    }
    return RUN_DONE;
}

/*
 * Integrate until point k_end is recorded (RUN_DONE), or for at most `max_steps` of CVODE's steps
 * (RUN_PAUSED), or until a failure (another RUN_*, with `stop` saying where).  Rows go into `record`
 * (n_steps + 1 rows of n_columns); the loop's state carries over to the next call.
 */
__attribute__((visibility("default"))) int quadcosim_continuous_run(Loop *L, double *record, int64_t k_end,
                                                                    int64_t max_steps, int64_t max_iterations,
                                                                    Statistics *statistics) {
    const Sundials *cv = L->cv;
    int outcome = RUN_PAUSED;
    double *X = cv->vector_data(L->X);
    for (int64_t steps = 0;;) {
        /* the points up to L->t: after a restart the one at L->t; after a step those it passed, from CVODE's
           interpolant (a point at an event comes after it) */
        while (L->k <= k_end) {
            const double t_k = L->time[L->k];
            if (fabs(t_k - L->t) <= L->on_grid) {
                if (L->pending_event) break;
                if (record_point(L, record, t_k, X)) goto out;
            } else if (!L->restarted && t_k < L->t) {
                const int interpolated = cv->interpolate(CVODE(L), t_k, 0, L->Xk);
                if (interpolated != CV_SUCCESS) {
                    L->stop->status = interpolated;
                    L->failure = RUN_INTEGRATOR_FAILED;
                    goto out;
                }
                if (record_point(L, record, t_k, cv->vector_data(L->Xk))) goto out;
            } else {
                break;
            }
        }
        if (L->k > k_end) {
            outcome = RUN_DONE;
            break;
        }
        /* the event the last step ended in, or one announced for now (or before) */
        if (L->pending_event || L->next_event <= L->t) {
            L->statistics.time_events += L->pending_event == EVENT_TIME || !L->pending_event;
            L->statistics.state_events += L->pending_event == EVENT_STATE;
            L->statistics.step_events += L->pending_event == EVENT_STEP;
            L->pending_event = EVENT_NONE;
            if (event(L, max_iterations) || restart(L)) goto out;
            continue;
        }
        if (L->method == METHOD_AUTO && L->active == ADAMS && L->segment_steps > L->adams_steps) {
            L->stiff = true; /* BDF from here on */
            if (restart(L)) goto out;
            continue;
        }
        if (steps++ == max_steps) break;
        double reached;
        const int flag = cv->step(CVODE(L), fmin(L->next_event, L->stop_time), L->X, &reached, CV_ONE_STEP);
        L->statistics.steps++;
        L->statistics.adams_steps += L->active == ADAMS;
        L->segment_steps++;
        if (flag < 0) {
            if (!L->failure) {
                L->stop->status = flag;
                L->failure = RUN_INTEGRATOR_FAILED;
            }
            goto out;
        }
        L->restarted = false;
        if (L->first_of_segment) {
            cv->last_step(CVODE(L), &L->integrators[L->active].first_step);
            L->first_of_segment = false;
        }
        L->t = reached;
        bool step_event = false;
        if (flag == CV_ROOT_RETURN) {
            L->pending_event = EVENT_STATE;
        } else if (flag == CV_TSTOP_RETURN) {
            L->pending_event = reached >= L->next_event - L->on_grid ? EVENT_TIME : EVENT_NONE;
        } else {
            if (completed_step(L, reached, X, &step_event)) goto out;
            L->pending_event = step_event ? EVENT_STEP : EVENT_NONE;
        }
    }
out:
    if (L->failure) outcome = L->failure;
    L->stop->time = L->t;
    *statistics = L->statistics;
    add_counts(L, statistics);
    return outcome;
}

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_continuous",
    "The continuous-time master's loop in C, integrated by CVODE; loaded with ctypes by "
    "orchestrator.engine.continuous (see _continuous.c).", -1, NULL,
};

PyMODINIT_FUNC PyInit__continuous(void) { return PyModule_Create(&module); }
