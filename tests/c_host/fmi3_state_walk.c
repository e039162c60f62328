/*
 * FMI 3.0's state machine walked, for the tests (see walk.h): every entry point of Co-Simulation and Model
 * Exchange, in every state an instance of the interface reaches.  Loads binaries/<platform>/MODEL_IDENTIFIER.so.
 */
#include <stdbool.h>

#include "fmi3Functions.h"
#include "walk.h"

#define FMI3_CALLS(X)                                                                                            \
    X(fmi3InstantiateCoSimulation) X(fmi3InstantiateModelExchange) X(fmi3FreeInstance) X(fmi3SetDebugLogging)   \
    X(fmi3EnterInitializationMode) X(fmi3ExitInitializationMode) X(fmi3EnterEventMode) X(fmi3Terminate)         \
    X(fmi3Reset) X(fmi3GetFloat64) X(fmi3SetFloat64) X(fmi3GetInt32) X(fmi3SetInt32) X(fmi3GetBoolean)          \
    X(fmi3SetBoolean) X(fmi3GetFloat32) X(fmi3SetFloat32) X(fmi3GetUInt64) X(fmi3SetUInt64) X(fmi3GetString)    \
    X(fmi3SetString) X(fmi3GetBinary) X(fmi3SetBinary) X(fmi3GetFMUState) X(fmi3SetFMUState)                    \
    X(fmi3FreeFMUState) X(fmi3SerializedFMUStateSize) X(fmi3SerializeFMUState) X(fmi3DeserializeFMUState)       \
    X(fmi3GetDirectionalDerivative) X(fmi3GetAdjointDerivative) X(fmi3EnterConfigurationMode)                   \
    X(fmi3EnterStepMode) X(fmi3DoStep) X(fmi3UpdateDiscreteStates) X(fmi3EnterContinuousTimeMode)               \
    X(fmi3CompletedIntegratorStep) X(fmi3SetTime) X(fmi3SetContinuousStates) X(fmi3GetContinuousStates)         \
    X(fmi3GetNominalsOfContinuousStates) X(fmi3GetContinuousStateDerivatives) X(fmi3GetEventIndicators)         \
    X(fmi3GetNumberOfContinuousStates) X(fmi3GetNumberOfEventIndicators)

enum {
#define INDEX(name) I_##name,
    FMI3_CALLS(INDEX)
#undef INDEX
    N_CALLS
};
static const char *const NAMES[N_CALLS] = {
#define NAME(name) #name,
    FMI3_CALLS(NAME)
#undef NAME
};
/* The binary's functions, by index; F(name) is one of them. */
static void *functions[N_CALLS];
#define F(name) ((name##TYPE *)functions[I_##name])


static void log_message(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category,
                        fmi3String message) {
    (void)environment; (void)status; (void)category;
    remember(message);
}

/* A new instance in `state`, or NULL after a message. */
static void *reach(int state) {
    fmi3Boolean update, terminate, nominals, values, defined;
    fmi3Float64 next;
    fmi3Instance c = w.model_exchange
        ? F(fmi3InstantiateModelExchange)(w.identifier, w.token, w.resources, false, false, NULL, log_message)
        : F(fmi3InstantiateCoSimulation)(w.identifier, w.token, w.resources, false, false, false, false, NULL, 0,
                                         NULL, log_message, NULL);
    int ok = c != NULL;
    if (ok && state != INSTANTIATED) {
        ok = F(fmi3EnterInitializationMode)(c, false, 0.0, 0.0, false, 0.0) == fmi3OK;
        if (ok && state != INITIALIZATION_MODE) {
            ok = F(fmi3ExitInitializationMode)(c) == fmi3OK;
            if (ok && w.model_exchange && state != EVENT_MODE)
                ok = F(fmi3UpdateDiscreteStates)(c, &update, &terminate, &nominals, &values, &defined, &next) ==
                         fmi3OK && F(fmi3EnterContinuousTimeMode)(c) == fmi3OK;
            if (ok && state == TERMINATED) ok = F(fmi3Terminate)(c) == fmi3OK;
        }
    }
    if (!ok) fprintf(stderr, "%s was not reached: %s\n", STATES[state], last_message);
    return ok ? c : NULL;
}

/* One call of each entry point, with valid arguments; a value reference of -1 makes a call of no values. */
#define N(vr) ((vr) >= 0 ? 1u : 0u)
#define REF(vr) ((const fmi3ValueReference *)((vr) >= 0 ? &(fmi3ValueReference){(fmi3ValueReference)(vr)} : NULL))

static int call(void *c, const char *name) {
    fmi3Float64 real = 0.5, seed = 1.0, sensitivity = 0.0, time;
    fmi3Int32 integer;
    fmi3Boolean boolean, a, b, d, e, f;
    fmi3Status status;
    fmi3FMUState state = NULL, copy = NULL;
    size_t size = 0, count;
    fmi3Byte *bytes;
#define IS(call) (strcmp(name, #call) == 0)
    if (IS(fmi3SetDebugLogging)) return F(fmi3SetDebugLogging)(c, true, 0, NULL);
    if (IS(fmi3EnterInitializationMode)) return F(fmi3EnterInitializationMode)(c, false, 0.0, 0.0, false, 0.0);
    if (IS(fmi3ExitInitializationMode)) return F(fmi3ExitInitializationMode)(c);
    if (IS(fmi3EnterEventMode)) return F(fmi3EnterEventMode)(c);
    if (IS(fmi3Terminate)) return F(fmi3Terminate)(c);
    if (IS(fmi3Reset)) return F(fmi3Reset)(c);
    if (IS(fmi3GetFloat64)) return F(fmi3GetFloat64)(c, REF(w.output), N(w.output), &real, N(w.output));
    if (IS(fmi3SetFloat64)) return F(fmi3SetFloat64)(c, REF(w.input), N(w.input), &real, N(w.input));
    if (IS(fmi3GetInt32)) return F(fmi3GetInt32)(c, REF(w.integer), N(w.integer), &integer, N(w.integer));
    if (IS(fmi3GetBoolean)) return F(fmi3GetBoolean)(c, REF(w.boolean), N(w.boolean), &boolean, N(w.boolean));
    /* no values: the state alone decides */
    if (IS(fmi3SetInt32)) return F(fmi3SetInt32)(c, NULL, 0, NULL, 0);
    if (IS(fmi3SetBoolean)) return F(fmi3SetBoolean)(c, NULL, 0, NULL, 0);
    if (IS(fmi3GetFloat32)) return F(fmi3GetFloat32)(c, NULL, 0, NULL, 0);
    if (IS(fmi3SetFloat32)) return F(fmi3SetFloat32)(c, NULL, 0, NULL, 0);
    if (IS(fmi3GetUInt64)) return F(fmi3GetUInt64)(c, NULL, 0, NULL, 0);
    if (IS(fmi3SetUInt64)) return F(fmi3SetUInt64)(c, NULL, 0, NULL, 0);
    if (IS(fmi3GetString)) return F(fmi3GetString)(c, NULL, 0, NULL, 0);
    if (IS(fmi3SetString)) return F(fmi3SetString)(c, NULL, 0, NULL, 0);
    if (IS(fmi3GetBinary)) return F(fmi3GetBinary)(c, NULL, 0, NULL, NULL, 0);
    if (IS(fmi3SetBinary)) return F(fmi3SetBinary)(c, NULL, 0, NULL, NULL, 0);
    if (IS(fmi3GetFMUState)) return F(fmi3GetFMUState)(c, &state);
    /* the other FMU state functions, on a state of the instance itself */
    if (IS(fmi3SetFMUState) || IS(fmi3FreeFMUState) || IS(fmi3SerializedFMUStateSize) || IS(fmi3SerializeFMUState) ||
        IS(fmi3DeserializeFMUState)) {
        if (F(fmi3GetFMUState)(c, &state) != fmi3OK) return fmi3Fatal;
        if (IS(fmi3SetFMUState)) return F(fmi3SetFMUState)(c, state);
        if (IS(fmi3FreeFMUState)) return F(fmi3FreeFMUState)(c, &state);
        status = F(fmi3SerializedFMUStateSize)(c, state, &size);
        if (IS(fmi3SerializedFMUStateSize)) return status;
        if (status != fmi3OK || !(bytes = malloc(size))) return fmi3Fatal;
        status = F(fmi3SerializeFMUState)(c, state, bytes, size);
        if (IS(fmi3DeserializeFMUState))
            status = status == fmi3OK ? F(fmi3DeserializeFMUState)(c, bytes, size, &copy) : fmi3Fatal;
        free(bytes);
        return status;
    }
    if (IS(fmi3GetDirectionalDerivative))
        return F(fmi3GetDirectionalDerivative)(c, REF(w.output), N(w.output), REF(w.input), N(w.input), &seed,
                                              N(w.input), &sensitivity, N(w.output));
    if (IS(fmi3GetAdjointDerivative))
        return F(fmi3GetAdjointDerivative)(c, REF(w.output), N(w.output), REF(w.input), N(w.input), &seed,
                                          N(w.output), &sensitivity, N(w.input));
    if (IS(fmi3EnterConfigurationMode)) return F(fmi3EnterConfigurationMode)(c);
    if (IS(fmi3EnterStepMode)) return F(fmi3EnterStepMode)(c);
    if (IS(fmi3DoStep)) return F(fmi3DoStep)(c, 0.0, 1e-3, true, &a, &b, &d, &time);
    if (IS(fmi3UpdateDiscreteStates)) return F(fmi3UpdateDiscreteStates)(c, &a, &b, &d, &e, &f, &time);
    if (IS(fmi3EnterContinuousTimeMode)) return F(fmi3EnterContinuousTimeMode)(c);
    if (IS(fmi3CompletedIntegratorStep)) return F(fmi3CompletedIntegratorStep)(c, true, &a, &b);
    if (IS(fmi3SetTime)) return F(fmi3SetTime)(c, 0.0);
    if (IS(fmi3SetContinuousStates)) return F(fmi3SetContinuousStates)(c, w.x, w.nx);
    if (IS(fmi3GetContinuousStates)) return F(fmi3GetContinuousStates)(c, w.x, w.nx);
    if (IS(fmi3GetNominalsOfContinuousStates)) return F(fmi3GetNominalsOfContinuousStates)(c, w.x, w.nx);
    if (IS(fmi3GetContinuousStateDerivatives)) return F(fmi3GetContinuousStateDerivatives)(c, w.x, w.nx);
    if (IS(fmi3GetEventIndicators)) return F(fmi3GetEventIndicators)(c, w.z, w.nz);
    if (IS(fmi3GetNumberOfContinuousStates)) return F(fmi3GetNumberOfContinuousStates)(c, &count);
    if (IS(fmi3GetNumberOfEventIndicators)) return F(fmi3GetNumberOfEventIndicators)(c, &count);
#undef IS
    fprintf(stderr, "no call %s\n", name);
    return fmi3Fatal;
}


static void free_instance(void *c) { F(fmi3FreeInstance)(c); }

int main(int argc, char **argv) {
    const Walker walker = {reach, call, free_instance};
    return walk(argc, argv, FMI3_PLATFORM, "instantiationToken", NAMES, N_CALLS, functions, walker);
}
