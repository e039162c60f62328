/*
 * A minimal FMI 3.0 Model Exchange host in C, for the tests: its own
 * classical Runge-Kutta loop (RK4) with time and state events.
 *
 *   fmi3_me_host UNZIPPED_FMU MODEL_IDENTIFIER STEPS STEP_SIZE [VR=VALUE[:SLOPE] ...] -- [VR ...]
 *
 * Loads the FMU's binary as fmi3_host does and instantiates it for Model
 * Exchange.  Each VR=VALUE Float64 is set in initialisation mode; one with a
 * SLOPE is an input ramp, set to VALUE + SLOPE t again at every evaluation.
 * It integrates STEPS steps of STEP_SIZE from t = 0.  A step ends early at the
 * FMU's next time event, or where an event indicator changes sign (from
 * z > 0 to z <= 0 or back), which bisection locates to 1e-12 s.  At each
 * event: fmi3EnterEventMode, fmi3UpdateDiscreteStates until no more update is
 * needed, fmi3EnterContinuousTimeMode, and a line "event TIME" on stdout.
 * After the last step it prints "VR VALUE" for each requested Float64.  Exit
 * status 0 when every call returned fmi3OK or fmi3Warning.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "guid.h"
#include "library.h"

enum { MAX_STATES = 64, MAX_INDICATORS = 16, MAX_RAMPS = 64, MAX_EVENT_ITERATIONS = 100, MAX_SEGMENTS = 1000 };
/* bisection halves the step until the crossing is this close, or this many times */
#define EVENT_TOLERANCE 1e-12
enum { MAX_BISECTIONS = 100 };

static void log_message(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category,
                        fmi3String message) {
    fprintf(stderr, "[%s %d %s] %s\n", (const char *)environment, (int)status, category, message);
}

#define FAILED(call) ((call) > fmi3Warning)
#define CHECK(call)                                                        \
    do {                                                                   \
        if (FAILED(call)) {                                                \
            fprintf(stderr, "%s failed\n", #call);                         \
            return 1;                                                      \
        }                                                                  \
    } while (0)

typedef struct {
    fmi3ValueReference vr;
    double value, slope;
} Ramp;

/* The instance, the functions of the integration, and the inputs it sets at every evaluation. */
typedef struct {
    fmi3Instance instance;
    fmi3SetTimeTYPE *SetTime;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3SetContinuousStatesTYPE *SetContinuousStates;
    fmi3GetContinuousStateDerivativesTYPE *GetContinuousStateDerivatives;
    fmi3GetEventIndicatorsTYPE *GetEventIndicators;
    size_t nx, nz, n_ramps;
    Ramp ramps[MAX_RAMPS];
} Model;

/* The model at time t and states x, its ramps set for t: 0, or 1 after a failed call. */
static int set_point(Model *m, double t, const double *x) {
    size_t k;
    if (FAILED(m->SetTime(m->instance, t))) return 1;
    for (k = 0; k < m->n_ramps; k++) {
        const double u = m->ramps[k].value + m->ramps[k].slope * t;
        if (FAILED(m->SetFloat64(m->instance, &m->ramps[k].vr, 1, &u, 1))) return 1;
    }
    return FAILED(m->SetContinuousStates(m->instance, x, m->nx));
}

static int derivatives(Model *m, double t, const double *x, double *dx) {
    return set_point(m, t, x) || FAILED(m->GetContinuousStateDerivatives(m->instance, dx, m->nx));
}

static int indicators(Model *m, double t, const double *x, double *z) {
    return set_point(m, t, x) || FAILED(m->GetEventIndicators(m->instance, z, m->nz));
}

/* x_next: one RK4 step of h from (t, x). */
static int rk4(Model *m, double t, const double *x, double h, double *x_next) {
    double k1[MAX_STATES], k2[MAX_STATES], k3[MAX_STATES], k4[MAX_STATES], y[MAX_STATES];
    size_t j;
    if (derivatives(m, t, x, k1)) return 1;
    for (j = 0; j < m->nx; j++) y[j] = x[j] + 0.5 * h * k1[j];
    if (derivatives(m, t + 0.5 * h, y, k2)) return 1;
    for (j = 0; j < m->nx; j++) y[j] = x[j] + 0.5 * h * k2[j];
    if (derivatives(m, t + 0.5 * h, y, k3)) return 1;
    for (j = 0; j < m->nx; j++) y[j] = x[j] + h * k3[j];
    if (derivatives(m, t + h, y, k4)) return 1;
    for (j = 0; j < m->nx; j++) x_next[j] = x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    return 0;
}

/* Whether an indicator is on the other side of 0 in z than in z0 (FMI's domains: z > 0 and z <= 0). */
static int crossed(const Model *m, const double *z0, const double *z) {
    size_t j;
    for (j = 0; j < m->nz; j++)
        if ((z0[j] > 0.0) != (z[j] > 0.0)) return 1;
    return 0;
}

int main(int argc, char **argv) {
    char resources[4200], token[128];
    Library library;
    Model m;
    double h, t = 0.0, next_event = 0.0, x[MAX_STATES], z[MAX_INDICATORS];
    fmi3Boolean update = fmi3True, terminate, nominals, values, defined = fmi3False;
    int i, status, separator = argc, iteration, segment;
    long steps, k;

    memset(&m, 0, sizeof m);
    if ((status = open_fmu(argc, argv, FMI3_PLATFORM, &steps, &h, &library)) != 0) return status;
    {
        BIND(fmi3InstantiateModelExchangeTYPE, fmi3InstantiateModelExchange)
        BIND(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode)
        BIND(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode)
        BIND(fmi3EnterEventModeTYPE, fmi3EnterEventMode)
        BIND(fmi3UpdateDiscreteStatesTYPE, fmi3UpdateDiscreteStates)
        BIND(fmi3EnterContinuousTimeModeTYPE, fmi3EnterContinuousTimeMode)
        BIND(fmi3CompletedIntegratorStepTYPE, fmi3CompletedIntegratorStep)
        BIND(fmi3GetNumberOfContinuousStatesTYPE, fmi3GetNumberOfContinuousStates)
        BIND(fmi3GetNumberOfEventIndicatorsTYPE, fmi3GetNumberOfEventIndicators)
        BIND(fmi3GetContinuousStatesTYPE, fmi3GetContinuousStates)
        BIND(fmi3GetFloat64TYPE, fmi3GetFloat64)
        BIND(fmi3TerminateTYPE, fmi3Terminate)
        BIND(fmi3FreeInstanceTYPE, fmi3FreeInstance)
        BIND(fmi3SetTimeTYPE, fmi3SetTime)
        BIND(fmi3SetFloat64TYPE, fmi3SetFloat64)
        BIND(fmi3SetContinuousStatesTYPE, fmi3SetContinuousStates)
        BIND(fmi3GetContinuousStateDerivativesTYPE, fmi3GetContinuousStateDerivatives)
        BIND(fmi3GetEventIndicatorsTYPE, fmi3GetEventIndicators)
        fmi3Boolean enter_event_mode;
        m.SetTime = fmi3SetTime;
        m.SetFloat64 = fmi3SetFloat64;
        m.SetContinuousStates = fmi3SetContinuousStates;
        m.GetContinuousStateDerivatives = fmi3GetContinuousStateDerivatives;
        m.GetEventIndicators = fmi3GetEventIndicators;

        snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
        if (!read_guid(argv[1], "instantiationToken", token, sizeof token)) {
            fprintf(stderr, "no instantiationToken in %s/modelDescription.xml\n", argv[1]);
            return 1;
        }
        m.instance = fmi3InstantiateModelExchange(argv[2], token, resources, fmi3False, fmi3True, argv[2],
                                                  log_message);
        if (!m.instance) {
            fprintf(stderr, "fmi3InstantiateModelExchange failed\n");
            return 1;
        }
        CHECK(fmi3GetNumberOfContinuousStates(m.instance, &m.nx));
        CHECK(fmi3GetNumberOfEventIndicators(m.instance, &m.nz));
        if (m.nx > MAX_STATES || m.nz > MAX_INDICATORS) {
            fprintf(stderr, "%zu states and %zu event indicators: this host takes %d and %d\n", m.nx, m.nz,
                    MAX_STATES, MAX_INDICATORS);
            return 1;
        }
        CHECK(fmi3EnterInitializationMode(m.instance, fmi3False, 0.0, 0.0, fmi3False, 0.0));
        for (i = 5; i < argc; i++) {
            char *end;
            fmi3ValueReference vr;
            double value;
            if (strcmp(argv[i], "--") == 0) {
                separator = i;
                break;
            }
            vr = (fmi3ValueReference)strtoul(argv[i], NULL, 10);
            value = strtod(strchr(argv[i], '=') + 1, &end);
            CHECK(fmi3SetFloat64(m.instance, &vr, 1, &value, 1));
            if (*end == ':' && m.n_ramps < MAX_RAMPS)
                m.ramps[m.n_ramps++] = (Ramp){vr, value, strtod(end + 1, NULL)};
        }
        CHECK(fmi3ExitInitializationMode(m.instance));
        /* the event mode that initialisation ends in, and the one at each event after */
        for (segment = 0; segment <= MAX_SEGMENTS * steps; segment++) {
            if (segment > 0) {
                if (set_point(&m, t, x)) return 1;
                CHECK(fmi3EnterEventMode(m.instance));
                printf("event %.17g\n", t);
            }
            update = fmi3True;
            for (iteration = 0; update && iteration < MAX_EVENT_ITERATIONS; iteration++)
                CHECK(fmi3UpdateDiscreteStates(m.instance, &update, &terminate, &nominals, &values, &defined,
                                               &next_event));
            if (update) {
                fprintf(stderr, "no fixed point after %d event iterations\n", MAX_EVENT_ITERATIONS);
                return 1;
            }
            CHECK(fmi3EnterContinuousTimeMode(m.instance));
            CHECK(fmi3GetContinuousStates(m.instance, x, m.nx));
            if (indicators(&m, t, x, z)) return 1;
            /* integrate to the next event or to the end */
            for (k = (long)(t / h + 1e-9); k < steps; k++) {
                const double grid = (double)(k + 1) * h;
                double t_next = grid, x_next[MAX_STATES], z_next[MAX_INDICATORS];
                int event = 0, b;
                if (grid <= t) continue; /* an event on the grid point itself */
                if (defined && next_event <= t_next) {
                    t_next = next_event;
                    event = 1;
                }
                if (rk4(&m, t, x, t_next - t, x_next) || indicators(&m, t_next, x_next, z_next)) return 1;
                if (crossed(&m, z, z_next)) {
                    double lo = t, hi = t_next;
                    for (b = 0; b < MAX_BISECTIONS && hi - lo > EVENT_TOLERANCE; b++) {
                        const double mid = 0.5 * (lo + hi);
                        double x_mid[MAX_STATES], z_mid[MAX_INDICATORS];
                        if (rk4(&m, t, x, mid - t, x_mid) || indicators(&m, mid, x_mid, z_mid)) return 1;
                        if (crossed(&m, z, z_mid)) {
                            hi = mid;
                            memcpy(x_next, x_mid, sizeof x_mid);
                        } else {
                            lo = mid;
                        }
                    }
                    t_next = hi;
                    event = 1;
                }
                t = t_next;
                memcpy(x, x_next, sizeof x);
                memcpy(z, z_next, sizeof z);
                if (set_point(&m, t, x)) return 1;
                CHECK(fmi3CompletedIntegratorStep(m.instance, fmi3True, &enter_event_mode, &terminate));
                if (event || enter_event_mode) break;
            }
            if (k >= steps) break;
        }
        if (set_point(&m, t, x)) return 1;
        for (i = separator + 1; i < argc; i++) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(argv[i], NULL, 10);
            fmi3Float64 value;
            CHECK(fmi3GetFloat64(m.instance, &vr, 1, &value, 1));
            printf("%u %.17g\n", vr, value);
        }
        CHECK(fmi3Terminate(m.instance));
        fmi3FreeInstance(m.instance);
    }
    return 0;
}
