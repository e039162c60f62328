/*
 * FMI 2.0's state machine walked, for the tests (see walk.h): every entry point, in every state an instance of
 * the interface reaches.  Loads binaries/linux64/MODEL_IDENTIFIER.so.
 */
#include <stdarg.h>

#include "fmi2Functions.h"
#include "walk.h"

#define FMI2_CALLS(X)                                                                                            \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment)                         \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal)    \
    X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean)      \
    X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize)     \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative)                         \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep)              \
    X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) X(fmi2GetStringStatus) \
    X(fmi2EnterEventMode) X(fmi2NewDiscreteStates) X(fmi2EnterContinuousTimeMode) X(fmi2CompletedIntegratorStep) \
    X(fmi2SetTime) X(fmi2SetContinuousStates) X(fmi2GetContinuousStates) X(fmi2GetNominalsOfContinuousStates)    \
    X(fmi2GetDerivatives) X(fmi2GetEventIndicators)

enum {
#define INDEX(name) I_##name,
    FMI2_CALLS(INDEX)
#undef INDEX
    N_CALLS
};
static const char *const NAMES[N_CALLS] = {
#define NAME(name) #name,
    FMI2_CALLS(NAME)
#undef NAME
};
/* The binary's functions, by index; F(name) is one of them. */
static void *functions[N_CALLS];
#define F(name) ((name##TYPE *)functions[I_##name])


static void log_message(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String format, ...) {
    char message[2048];
    va_list args;
    (void)environment; (void)name; (void)status; (void)category;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    remember(message);
}

static const fmi2CallbackFunctions CALLBACKS = {log_message, calloc, free, NULL, NULL};

/* A new instance in `state`, or NULL after a message. */
static void *reach(int state) {
    fmi2EventInfo info;
    fmi2Component c = F(fmi2Instantiate)(w.identifier, w.model_exchange ? fmi2ModelExchange : fmi2CoSimulation,
                                         w.token, w.resources, &CALLBACKS, fmi2False, fmi2False);
    int ok = c != NULL;
    if (ok && state != INSTANTIATED) {
        ok = F(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK &&
             F(fmi2EnterInitializationMode)(c) == fmi2OK;
        if (ok && state != INITIALIZATION_MODE) {
            ok = F(fmi2ExitInitializationMode)(c) == fmi2OK;
            if (ok && w.model_exchange && state != EVENT_MODE)
                ok = F(fmi2NewDiscreteStates)(c, &info) == fmi2OK && F(fmi2EnterContinuousTimeMode)(c) == fmi2OK;
            if (ok && state == TERMINATED) ok = F(fmi2Terminate)(c) == fmi2OK;
        }
    }
    if (!ok) fprintf(stderr, "%s was not reached: %s\n", STATES[state], last_message);
    return ok ? c : NULL;
}

/* One call of each entry point, with valid arguments; a value reference of -1 makes a call of no values. */
#define N(vr) ((vr) >= 0 ? 1u : 0u)
#define REF(vr) ((const fmi2ValueReference *)((vr) >= 0 ? &(fmi2ValueReference){(fmi2ValueReference)(vr)} : NULL))

static int call(void *c, const char *name) {
    fmi2Real real = 0.5, seed = 1.0, sensitivity = 0.0, time;
    fmi2Integer integer, order = 1;
    fmi2Boolean boolean, event, terminate;
    fmi2String string;
    fmi2Status status;
    fmi2EventInfo info;
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    fmi2Byte *bytes;
#define IS(call) (strcmp(name, #call) == 0)
    if (IS(fmi2SetDebugLogging)) return F(fmi2SetDebugLogging)(c, fmi2True, 0, NULL);
    if (IS(fmi2SetupExperiment)) return F(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    if (IS(fmi2EnterInitializationMode)) return F(fmi2EnterInitializationMode)(c);
    if (IS(fmi2ExitInitializationMode)) return F(fmi2ExitInitializationMode)(c);
    if (IS(fmi2Terminate)) return F(fmi2Terminate)(c);
    if (IS(fmi2Reset)) return F(fmi2Reset)(c);
    if (IS(fmi2GetReal)) return F(fmi2GetReal)(c, REF(w.output), N(w.output), &real);
    if (IS(fmi2GetInteger)) return F(fmi2GetInteger)(c, REF(w.integer), N(w.integer), &integer);
    if (IS(fmi2GetBoolean)) return F(fmi2GetBoolean)(c, REF(w.boolean), N(w.boolean), &boolean);
    if (IS(fmi2GetString)) return F(fmi2GetString)(c, NULL, 0, NULL);
    if (IS(fmi2SetReal)) return F(fmi2SetReal)(c, REF(w.input), N(w.input), &real);
    if (IS(fmi2SetInteger)) return F(fmi2SetInteger)(c, NULL, 0, NULL); /* no values: the state alone decides */
    if (IS(fmi2SetBoolean)) return F(fmi2SetBoolean)(c, NULL, 0, NULL);
    if (IS(fmi2SetString)) return F(fmi2SetString)(c, NULL, 0, NULL);
    if (IS(fmi2GetFMUstate)) return F(fmi2GetFMUstate)(c, &state);
    /* the other FMU state functions, on a state of the instance itself */
    if (IS(fmi2SetFMUstate) || IS(fmi2FreeFMUstate) || IS(fmi2SerializedFMUstateSize) || IS(fmi2SerializeFMUstate) ||
        IS(fmi2DeSerializeFMUstate)) {
        if (F(fmi2GetFMUstate)(c, &state) != fmi2OK) return fmi2Fatal;
        if (IS(fmi2SetFMUstate)) return F(fmi2SetFMUstate)(c, state);
        if (IS(fmi2FreeFMUstate)) return F(fmi2FreeFMUstate)(c, &state);
        status = F(fmi2SerializedFMUstateSize)(c, state, &size);
        if (IS(fmi2SerializedFMUstateSize)) return status;
        if (status != fmi2OK || !(bytes = malloc(size))) return fmi2Fatal;
        status = F(fmi2SerializeFMUstate)(c, state, bytes, size);
        if (IS(fmi2DeSerializeFMUstate))
            status = status == fmi2OK ? F(fmi2DeSerializeFMUstate)(c, bytes, size, &copy) : fmi2Fatal;
        free(bytes);
        return status;
    }
    if (IS(fmi2GetDirectionalDerivative))
        return F(fmi2GetDirectionalDerivative)(c, REF(w.output), N(w.output), REF(w.input), N(w.input), &seed,
                                              &sensitivity);
    if (IS(fmi2SetRealInputDerivatives))
        return F(fmi2SetRealInputDerivatives)(c, REF(w.input), N(w.input), &order, &real);
    if (IS(fmi2GetRealOutputDerivatives))
        return F(fmi2GetRealOutputDerivatives)(c, REF(w.output), N(w.output), &order, &real);
    if (IS(fmi2DoStep)) return F(fmi2DoStep)(c, 0.0, 1e-3, fmi2True);
    if (IS(fmi2CancelStep)) return F(fmi2CancelStep)(c);
    if (IS(fmi2GetStatus)) return F(fmi2GetStatus)(c, fmi2DoStepStatus, &status);
    if (IS(fmi2GetRealStatus)) return F(fmi2GetRealStatus)(c, fmi2LastSuccessfulTime, &time);
    if (IS(fmi2GetIntegerStatus)) return F(fmi2GetIntegerStatus)(c, fmi2DoStepStatus, &integer);
    if (IS(fmi2GetBooleanStatus)) return F(fmi2GetBooleanStatus)(c, fmi2Terminated, &boolean);
    if (IS(fmi2GetStringStatus)) return F(fmi2GetStringStatus)(c, fmi2PendingStatus, &string);
    if (IS(fmi2EnterEventMode)) return F(fmi2EnterEventMode)(c);
    if (IS(fmi2NewDiscreteStates)) return F(fmi2NewDiscreteStates)(c, &info);
    if (IS(fmi2EnterContinuousTimeMode)) return F(fmi2EnterContinuousTimeMode)(c);
    if (IS(fmi2CompletedIntegratorStep)) return F(fmi2CompletedIntegratorStep)(c, fmi2True, &event, &terminate);
    if (IS(fmi2SetTime)) return F(fmi2SetTime)(c, 0.0);
    if (IS(fmi2SetContinuousStates)) return F(fmi2SetContinuousStates)(c, w.x, w.nx);
    if (IS(fmi2GetContinuousStates)) return F(fmi2GetContinuousStates)(c, w.x, w.nx);
    if (IS(fmi2GetNominalsOfContinuousStates)) return F(fmi2GetNominalsOfContinuousStates)(c, w.x, w.nx);
    if (IS(fmi2GetDerivatives)) return F(fmi2GetDerivatives)(c, w.x, w.nx);
    if (IS(fmi2GetEventIndicators)) return F(fmi2GetEventIndicators)(c, w.z, w.nz);
#undef IS
    fprintf(stderr, "no call %s\n", name);
    return fmi2Fatal;
}


static void free_instance(void *c) { F(fmi2FreeInstance)(c); }

int main(int argc, char **argv) {
    const Walker walker = {reach, call, free_instance};
    return walk(argc, argv, FMI2_PLATFORM, "guid", NAMES, N_CALLS, functions, walker);
}
