/*
 * The FMI state machines of the quadcosim FMUs, as Reference-FMUs keep them: the states an instance is in, one
 * bit each, and for each entry point the mask of the states it is allowed in.  Shared by the native FMUs (FMI 2.0
 * and 3.0, runtime.c) and the pythonfmu FMUs' status shim (FMI 2.0), so that both builds hold to one table.
 */
#ifndef QUADCOSIM_FMI_STATES_H
#define QUADCOSIM_FMI_STATES_H

#include <stdio.h>
#include <string.h>

/*
 * The states that these FMUs reach.  FMI 2.0's co-simulation "stepComplete" is STEP_MODE.
 * The states of what the FMUs lack (configuration, clocks, a step in progress or failed, co-simulation's event
 * mode) never occur.  A mask may also name one interface: its entry point belongs to that interface alone.
 */
enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    EVENT_MODE = 1 << 2,           /* Model Exchange */
    CONTINUOUS_TIME_MODE = 1 << 3, /* Model Exchange */
    STEP_MODE = 1 << 4,            /* co-simulation */
    TERMINATED = 1 << 5,
    N_STATE_BITS = 6,
    MODEL_EXCHANGE_ONLY = 1 << 6,
    CO_SIMULATION_ONLY = 1 << 7
};
#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_MODE | TERMINATED)
/* After initialisation and before Terminated. */
#define INITIALIZED (EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_MODE)

/* The states each entry point is allowed in: FMI 2.0's tables of the calling sequence (sections 3.2.3, Model
   Exchange, and 4.2.4, co-simulation).  An error leaves an instance Terminated, where FMI 2.0's "error" state
   allows the same calls. */
#define MASK_fmi2SetDebugLogging ANY_STATE
#define MASK_fmi2SetupExperiment INSTANTIATED
#define MASK_fmi2EnterInitializationMode INSTANTIATED
#define MASK_fmi2ExitInitializationMode INITIALIZATION_MODE
#define MASK_fmi2Terminate INITIALIZED
#define MASK_fmi2Reset ANY_STATE
#define MASK_fmi2GetReal (INITIALIZATION_MODE | INITIALIZED | TERMINATED)
#define MASK_fmi2GetInteger MASK_fmi2GetReal
#define MASK_fmi2GetBoolean MASK_fmi2GetReal
#define MASK_fmi2GetString MASK_fmi2GetReal
#define MASK_fmi2SetReal (INSTANTIATED | INITIALIZATION_MODE | INITIALIZED)
#define MASK_fmi2SetInteger (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | STEP_MODE)
#define MASK_fmi2SetBoolean MASK_fmi2SetInteger
#define MASK_fmi2SetString MASK_fmi2SetInteger
#define MASK_fmi2GetFMUstate ANY_STATE
#define MASK_fmi2SetFMUstate ANY_STATE
#define MASK_fmi2FreeFMUstate ANY_STATE
#define MASK_fmi2SerializedFMUstateSize ANY_STATE
#define MASK_fmi2SerializeFMUstate ANY_STATE
#define MASK_fmi2DeSerializeFMUstate ANY_STATE
#define MASK_fmi2GetDirectionalDerivative (INITIALIZATION_MODE | INITIALIZED | TERMINATED)
#define MASK_fmi2DoStep (CO_SIMULATION_ONLY | STEP_MODE)
#define MASK_fmi2SetRealInputDerivatives (CO_SIMULATION_ONLY | INSTANTIATED | INITIALIZATION_MODE | STEP_MODE)
#define MASK_fmi2GetRealOutputDerivatives (CO_SIMULATION_ONLY | STEP_MODE | TERMINATED)
#define MASK_fmi2CancelStep CO_SIMULATION_ONLY /* a step in progress, which these FMUs never are in */
#define MASK_fmi2GetStatus (CO_SIMULATION_ONLY | STEP_MODE | TERMINATED)
#define MASK_fmi2GetRealStatus MASK_fmi2GetStatus
#define MASK_fmi2GetIntegerStatus MASK_fmi2GetStatus
#define MASK_fmi2GetBooleanStatus MASK_fmi2GetStatus
#define MASK_fmi2GetStringStatus MASK_fmi2GetStatus
#define MASK_fmi2EnterEventMode (MODEL_EXCHANGE_ONLY | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_fmi2NewDiscreteStates (MODEL_EXCHANGE_ONLY | EVENT_MODE)
#define MASK_fmi2EnterContinuousTimeMode (MODEL_EXCHANGE_ONLY | EVENT_MODE)
#define MASK_fmi2CompletedIntegratorStep (MODEL_EXCHANGE_ONLY | CONTINUOUS_TIME_MODE)
#define MASK_fmi2SetTime (MODEL_EXCHANGE_ONLY | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_fmi2SetContinuousStates (MODEL_EXCHANGE_ONLY | CONTINUOUS_TIME_MODE)
#define MASK_fmi2GetEventIndicators (MODEL_EXCHANGE_ONLY | INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE \
                                     | TERMINATED)
#define MASK_fmi2GetContinuousStates MASK_fmi2GetEventIndicators
#define MASK_fmi2GetDerivatives (MODEL_EXCHANGE_ONLY | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED)
#define MASK_fmi2GetNominalsOfContinuousStates (MODEL_EXCHANGE_ONLY | INSTANTIATED | EVENT_MODE \
                                                | CONTINUOUS_TIME_MODE | TERMINATED)

/* The states each entry point is allowed in: FMI 3.0's state machines (sections 2.3, common states, 3.2, Model
   Exchange, and 4.2, Co-Simulation).  These FMUs' co-simulation has no Event Mode. */
#define FMI3_SETTABLE (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | STEP_MODE) /* and continuous inputs in CT */
#define MASK_fmi3SetDebugLogging ANY_STATE
#define MASK_fmi3EnterInitializationMode INSTANTIATED
#define MASK_fmi3ExitInitializationMode INITIALIZATION_MODE
#define MASK_fmi3Terminate INITIALIZED
#define MASK_fmi3Reset ANY_STATE
#define MASK_fmi3GetFloat64 ANY_STATE
#define MASK_fmi3GetInt32 ANY_STATE
#define MASK_fmi3GetBoolean ANY_STATE
#define MASK_fmi3GetBinary ANY_STATE
#define MASK_fmi3SetFloat64 (FMI3_SETTABLE | CONTINUOUS_TIME_MODE)
#define MASK_fmi3SetInt32 FMI3_SETTABLE
#define MASK_fmi3SetBoolean FMI3_SETTABLE
#define MASK_fmi3SetBinary FMI3_SETTABLE
/* the types this FMU has no variables of */
#define MASK_fmi3GetFloat32 ANY_STATE
#define MASK_fmi3SetFloat32 (FMI3_SETTABLE | CONTINUOUS_TIME_MODE)
#define MASK_fmi3GetInt8 ANY_STATE
#define MASK_fmi3SetInt8 FMI3_SETTABLE
#define MASK_fmi3GetUInt8 ANY_STATE
#define MASK_fmi3SetUInt8 FMI3_SETTABLE
#define MASK_fmi3GetInt16 ANY_STATE
#define MASK_fmi3SetInt16 FMI3_SETTABLE
#define MASK_fmi3GetUInt16 ANY_STATE
#define MASK_fmi3SetUInt16 FMI3_SETTABLE
#define MASK_fmi3GetUInt32 ANY_STATE
#define MASK_fmi3SetUInt32 FMI3_SETTABLE
#define MASK_fmi3GetInt64 ANY_STATE
#define MASK_fmi3SetInt64 FMI3_SETTABLE
#define MASK_fmi3GetUInt64 ANY_STATE
#define MASK_fmi3SetUInt64 FMI3_SETTABLE
#define MASK_fmi3GetString ANY_STATE
#define MASK_fmi3SetString FMI3_SETTABLE
#define MASK_fmi3GetFMUState ANY_STATE
#define MASK_fmi3SetFMUState ANY_STATE
#define MASK_fmi3FreeFMUState ANY_STATE
#define MASK_fmi3SerializedFMUStateSize ANY_STATE
#define MASK_fmi3SerializeFMUState ANY_STATE
#define MASK_fmi3DeserializeFMUState ANY_STATE
#define MASK_fmi3GetDirectionalDerivative (INITIALIZATION_MODE | INITIALIZED | TERMINATED)
#define MASK_fmi3DoStep (CO_SIMULATION_ONLY | STEP_MODE)
#define MASK_fmi3EnterEventMode (MODEL_EXCHANGE_ONLY | CONTINUOUS_TIME_MODE)
#define MASK_fmi3UpdateDiscreteStates (MODEL_EXCHANGE_ONLY | EVENT_MODE)
#define MASK_fmi3EnterContinuousTimeMode (MODEL_EXCHANGE_ONLY | EVENT_MODE)
#define MASK_fmi3CompletedIntegratorStep (MODEL_EXCHANGE_ONLY | CONTINUOUS_TIME_MODE)
#define MASK_fmi3SetTime (MODEL_EXCHANGE_ONLY | EVENT_MODE | CONTINUOUS_TIME_MODE)
#define MASK_fmi3SetContinuousStates (MODEL_EXCHANGE_ONLY | CONTINUOUS_TIME_MODE)
#define MASK_fmi3GetContinuousStateDerivatives (MODEL_EXCHANGE_ONLY | INITIALIZATION_MODE | EVENT_MODE \
                                                | CONTINUOUS_TIME_MODE | TERMINATED)
#define MASK_fmi3GetEventIndicators MASK_fmi3GetContinuousStateDerivatives
#define MASK_fmi3GetContinuousStates MASK_fmi3GetContinuousStateDerivatives
#define MASK_fmi3GetNominalsOfContinuousStates MASK_fmi3GetContinuousStateDerivatives
#define MASK_fmi3GetNumberOfContinuousStates (MODEL_EXCHANGE_ONLY | ANY_STATE)
#define MASK_fmi3GetNumberOfEventIndicators (MODEL_EXCHANGE_ONLY | ANY_STATE)


/* The states an instance of each interface reaches. */
#define MODEL_EXCHANGE_STATES (ANY_STATE & ~STEP_MODE)
#define CO_SIMULATION_STATES (ANY_STATE & ~(EVENT_MODE | CONTINUOUS_TIME_MODE))

/* The name of the one state of `state`, in the words of FMI version `fmi` ("fmi2" or "fmi3"). */
static inline const char *state_name(int state, const char *fmi) {
    static const char *const NAMES[N_STATE_BITS] = {"Instantiated", "Initialization Mode", "Event Mode",
                                                    "Continuous-Time Mode", "Step Mode", "Terminated"};
    int k;
    for (k = 0; k < N_STATE_BITS - 1 && !(state & (1 << k)); k++) {}
    return (1 << k) == STEP_MODE && strcmp(fmi, "fmi2") == 0 ? "stepComplete" : NAMES[k];
}

/* 0 if an instance in `state` (of Model Exchange or not) may make `call`, whose mask is `mask`; else 1 and, in
   `message`, why not: the state it is in and the states `call` is allowed in.  `fmi` is the version's prefix. */
static inline int state_refusal(int state, int model_exchange, const char *fmi, const char *call, int mask,
                                char *message, size_t size) {
    static const char *const INTERFACES[2] = {"co-simulation", "Model Exchange"};
    const int me = model_exchange != 0;
    const int reachable = mask & (me ? MODEL_EXCHANGE_STATES : CO_SIMULATION_STATES);
    char allowed[256] = "";
    int k;
    if (mask & (me ? CO_SIMULATION_ONLY : MODEL_EXCHANGE_ONLY)) {
        snprintf(message, size, "%s is refused: it is a function of %s, and this instance was instantiated for %s",
                 call, INTERFACES[!me], INTERFACES[me]);
        return 1;
    }
    if (state & mask) return 0;
    for (k = 0; k < N_STATE_BITS; k++) {
        if (!(reachable & (1 << k))) continue;
        if (allowed[0]) strncat(allowed, ", ", sizeof allowed - strlen(allowed) - 1);
        strncat(allowed, state_name(1 << k, fmi), sizeof allowed - strlen(allowed) - 1);
    }
    if (!allowed[0]) snprintf(allowed, sizeof allowed, "no state that this FMU reaches");
    if (state == TERMINATED)
        snprintf(message, size, "%s is refused: the instance is Terminated, by %sTerminate or an earlier error "
                 "(%sReset starts it again), and %s is allowed in %s", call, fmi, fmi, call, allowed);
    else
        snprintf(message, size, "%s is refused: the instance is in %s, and %s is allowed in %s", call,
                 state_name(state, fmi), call, allowed);
    return 1;
}

#endif
