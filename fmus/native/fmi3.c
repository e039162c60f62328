/*
 * quadcosim native FMUs: the FMI 3.0 Co-Simulation and Model Exchange entry
 * points, each a thin call of an instance's life (runtime.c), as fmi2.c is for
 * FMI 2.0.  The variables are scalars of the types Float64, Int32 and Boolean;
 * every other type, co-simulation's event mode, Scheduled Execution and the
 * clocks are absent, and calls of them are refused with fmi3Error and a
 * message saying so.
 */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "runtime.h"

const char FMI[] = "fmi3";
const char *const KIND_NAMES[3] = {[REAL] = "a Float64", [INTEGER] = "an Int32", [BOOLEAN] = "a Boolean"};

static void log_error(void (*logger)(void), void *environment, const char *name, const char *message) {
    (void)name; /* FMI 3.0's logger knows its instance by its environment */
    ((fmi3LogMessageCallback)logger)(environment, fmi3Error, "logStatusError", message);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String categories[]) {
    ENTRY(fmi3SetDebugLogging);
    (void)on;
    if (n > 0) NOT_NULL(categories, "fmi3SetDebugLogging");
    return fmi3OK;
}

/* The instance, or NULL (and a message) unless `token` is this FMU's. */
static fmi3Instance instantiate(const char *call, fmi3String name, fmi3String token, int model_exchange,
                                fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger) {
    if (!token || strcmp(token, MODEL_GUID) != 0) { /* the model description of another FMU, or of another build */
        if (logger) {
            char message[512];
            snprintf(message, sizeof message, "%s is refused: instantiation token %s is not this FMU's, %s", call,
                     token ? token : "NULL", MODEL_GUID);
            logger(environment, fmi3Error, "logStatusError", message);
        }
        return NULL;
    }
    return instance_new(name, model_exchange, log_error, (void (*)(void))logger, environment);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resources; (void)visible; (void)logging; (void)earlyReturnAllowed; (void)required; (void)nRequired;
    (void)intermediateUpdate;
    if (eventModeUsed) { /* the model description says hasEventMode="false" */
        if (logger)
            logger(environment, fmi3Error, "logStatusError",
                   "fmi3InstantiateCoSimulation is refused: this FMU has no event mode (eventModeUsed must be false)");
        return NULL;
    }
    return instantiate("fmi3InstantiateCoSimulation", name, token, 0, environment, logger);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging,
                                          fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger) {
    (void)resources; (void)visible; (void)logging;
    return instantiate("fmi3InstantiateModelExchange", name, token, 1, environment, logger);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging,
                                               fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)clockUpdate;
    (void)lockPreemption; (void)unlockPreemption;
    if (logger)
        logger(environment, fmi3Error, "logStatusError", "fmi3InstantiateScheduledExecution is refused: this FMU "
               "implements Co-Simulation and Model Exchange only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) { instance_free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ENTRY(fmi3EnterInitializationMode);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (instance_setup(i, "fmi3EnterInitializationMode", startTime) != STATUS_OK) return fmi3Error;
    instance_enter(i, INITIALIZATION_MODE);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    ENTRY(fmi3ExitInitializationMode);
    return instance_exit_initialization(i);
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    ENTRY(fmi3Terminate);
    instance_enter(i, TERMINATED);
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c) {
    ENTRY(fmi3Reset);
    instance_reset(i);
    return fmi3OK;
}

/* The checks that every fmi3Get and fmi3Set function makes before it reads its arguments: every variable is a
   scalar, so there are as many values as value references. */
#define ARGUMENTS_CALL(call) \
    ENTRY(call); \
    if (n > 0) { \
        NOT_NULL(vr, #call); \
        NOT_NULL(values, #call); \
    } \
    if (nValues != n) \
        return refuse(i, "%s is refused: %zu values for %zu value references (every variable is a scalar)", #call, \
                      nValues, n)

/* The independent variable, time, whose value reference follows every other variable's (model description). */
#define TIME_REFERENCE N_REFERENCES

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 values[],
                          size_t nValues) {
    size_t k;
    ARGUMENTS_CALL(fmi3GetFloat64);
    for (k = 0; k < n && vr[k] != TIME_REFERENCE; k++) {}
    if (k == n) return instance_get(i, "fmi3GetFloat64", vr, n, values, REAL); /* one evaluation of the outputs */
    for (k = 0; k < n; k++) {
        if (vr[k] == TIME_REFERENCE) values[k] = instance_time(i);
        else if (instance_get(i, "fmi3GetFloat64", &vr[k], 1, &values[k], REAL) != STATUS_OK) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 values[],
                          size_t nValues) {
    ARGUMENTS_CALL(fmi3SetFloat64);
    return instance_set(i, "fmi3SetFloat64", vr, n, values, REAL);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 values[], size_t nValues) {
    GET_EACH(fmi3GetInt32, INTEGER, (fmi3Int32)x);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 values[],
                        size_t nValues) {
    SET_EACH(fmi3SetInt32, INTEGER, values[k]);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean values[],
                          size_t nValues) {
    GET_EACH(fmi3GetBoolean, BOOLEAN, x != 0.0);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean values[],
                          size_t nValues) {
    SET_EACH(fmi3SetBoolean, BOOLEAN, values[k] ? 1.0 : 0.0);
}

/* The get and set of a type this FMU has no variables of: nothing to do for no values, else a refusal. */
#define ABSENT_TYPE(Type, type) \
    fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, type values[], \
                             size_t nValues) { \
        ARGUMENTS_CALL(fmi3Get##Type); \
        return n ? refuse(i, "this FMU has no " #Type " variables") : fmi3OK; \
    } \
    fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const type values[], \
                             size_t nValues) { \
        ARGUMENTS_CALL(fmi3Set##Type); \
        return n ? refuse(i, "this FMU has no " #Type " variables") : fmi3OK; \
    }
ABSENT_TYPE(Float32, fmi3Float32)
ABSENT_TYPE(Int8, fmi3Int8)
ABSENT_TYPE(UInt8, fmi3UInt8)
ABSENT_TYPE(Int16, fmi3Int16)
ABSENT_TYPE(UInt16, fmi3UInt16)
ABSENT_TYPE(UInt32, fmi3UInt32)
ABSENT_TYPE(Int64, fmi3Int64)
ABSENT_TYPE(UInt64, fmi3UInt64)
ABSENT_TYPE(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)sizes;
    ARGUMENTS_CALL(fmi3GetBinary);
    return n ? refuse(i, "this FMU has no Binary variables") : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)sizes;
    ARGUMENTS_CALL(fmi3SetBinary);
    return n ? refuse(i, "this FMU has no Binary variables") : fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    ENTRY(fmi3DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(eventHandlingNeeded, "fmi3DoStep");
    NOT_NULL(terminateSimulation, "fmi3DoStep");
    NOT_NULL(earlyReturn, "fmi3DoStep");
    NOT_NULL(lastSuccessfulTime, "fmi3DoStep");
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = false;
    if (instance_step(i, "fmi3DoStep", t, h) != STATUS_OK) return fmi3Error;
    *lastSuccessfulTime = instance_time(i);
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    ENTRY(fmi3GetFMUState);
    return state_get(i, "fmi3GetFMUState", state);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    ENTRY(fmi3SetFMUState);
    return state_set(i, "fmi3SetFMUState", state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    ENTRY(fmi3FreeFMUState);
    return state_free(i, "fmi3FreeFMUState", state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    ENTRY(fmi3SerializedFMUStateSize);
    return state_size(i, "fmi3SerializedFMUStateSize", state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    ENTRY(fmi3SerializeFMUState);
    return state_serialize(i, "fmi3SerializeFMUState", state, bytes, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    ENTRY(fmi3DeserializeFMUState);
    return state_deserialize(i, "fmi3DeserializeFMUState", bytes, size, state);
}

/* The functions of what this FMU does not have (co-simulation's event mode, clocks, Scheduled Execution,
   adjoint derivatives, configuration): a refusal naming the call.  Their arguments go unread. */
#define NOT_SUPPORTED(call, ...) \
    fmi3Status call(fmi3Instance c, __VA_ARGS__) { \
        INSTANCE(c); \
        return refuse(i, #call " is not supported by this FMU"); \
    }
#define NOT_SUPPORTED_0(call) \
    fmi3Status call(fmi3Instance c) { \
        INSTANCE(c); \
        return refuse(i, #call " is not supported by this FMU"); \
    }
NOT_SUPPORTED_0(fmi3EnterStepMode)
NOT_SUPPORTED_0(fmi3EnterConfigurationMode)
NOT_SUPPORTED_0(fmi3ExitConfigurationMode)
NOT_SUPPORTED_0(fmi3EvaluateDiscreteStates)
NOT_SUPPORTED(fmi3GetClock, const fmi3ValueReference vr[], size_t n, fmi3Clock values[])
NOT_SUPPORTED(fmi3SetClock, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[])
NOT_SUPPORTED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference vr, size_t *n)
NOT_SUPPORTED(fmi3GetVariableDependencies, fmi3ValueReference dependent, size_t elements[],
              fmi3ValueReference independents[], size_t independentElements[], fmi3DependencyKind kinds[], size_t n)
NOT_SUPPORTED(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
              const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
              fmi3Float64 sensitivity[], size_t nSensitivity)
NOT_SUPPORTED(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
              fmi3IntervalQualifier qualifiers[])
NOT_SUPPORTED(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
              fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
NOT_SUPPORTED(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
NOT_SUPPORTED(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
              fmi3UInt64 resolutions[])
NOT_SUPPORTED(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 intervals[])
NOT_SUPPORTED(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
              const fmi3UInt64 resolutions[])
NOT_SUPPORTED(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
NOT_SUPPORTED(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
              const fmi3UInt64 resolutions[])
NOT_SUPPORTED(fmi3GetOutputDerivatives, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
              fmi3Float64 values[], size_t nValues)
NOT_SUPPORTED(fmi3ActivateModelPartition, fmi3ValueReference clock, fmi3Float64 activationTime)

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    ENTRY(fmi3GetDirectionalDerivative);
    if (nUnknowns > 0) {
        NOT_NULL(unknowns, "fmi3GetDirectionalDerivative");
        NOT_NULL(sensitivity, "fmi3GetDirectionalDerivative");
    }
    if (nKnowns > 0) {
        NOT_NULL(knowns, "fmi3GetDirectionalDerivative");
        NOT_NULL(seed, "fmi3GetDirectionalDerivative");
    }
    if (nSeed != nKnowns || nSensitivity != nUnknowns) /* every variable is a scalar */
        return refuse(i, "fmi3GetDirectionalDerivative is refused: %zu seeds for %zu knowns and %zu sensitivities "
                      "for %zu unknowns (every variable is a scalar)", nSeed, nKnowns, nSensitivity, nUnknowns);
    return instance_directional_derivative(i, "fmi3GetDirectionalDerivative", unknowns, nUnknowns, knowns, nKnowns,
                                           seed, sensitivity);
}

/* -- Model Exchange ------------------------------------------------------------------------------------------ */

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    ENTRY(fmi3EnterEventMode);
    instance_enter(i, EVENT_MODE);
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    double next;
    ENTRY(fmi3UpdateDiscreteStates);
    NOT_NULL(discreteStatesNeedUpdate, "fmi3UpdateDiscreteStates");
    NOT_NULL(terminateSimulation, "fmi3UpdateDiscreteStates");
    NOT_NULL(nominalsChanged, "fmi3UpdateDiscreteStates");
    NOT_NULL(valuesChanged, "fmi3UpdateDiscreteStates");
    NOT_NULL(nextEventTimeDefined, "fmi3UpdateDiscreteStates");
    NOT_NULL(nextEventTime, "fmi3UpdateDiscreteStates");
    if (instance_event_update(i, &next) != fmi3OK) return fmi3Error;
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsChanged = *valuesChanged = false;
    *nextEventTimeDefined = isfinite(next);
    *nextEventTime = isfinite(next) ? next : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    ENTRY(fmi3EnterContinuousTimeMode);
    instance_enter(i, CONTINUOUS_TIME_MODE);
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    ENTRY(fmi3CompletedIntegratorStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(enterEventMode, "fmi3CompletedIntegratorStep");
    NOT_NULL(terminateSimulation, "fmi3CompletedIntegratorStep");
    *enterEventMode = *terminateSimulation = false;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    ENTRY(fmi3SetTime);
    return instance_set_time(i, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    ENTRY(fmi3SetContinuousStates);
    if (nx > 0) NOT_NULL(x, "fmi3SetContinuousStates");
    return instance_states(i, "fmi3SetContinuousStates", (double *)x, nx, 1);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    ENTRY(fmi3GetContinuousStates);
    if (nx > 0) NOT_NULL(x, "fmi3GetContinuousStates");
    return instance_states(i, "fmi3GetContinuousStates", x, nx, 0);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nx) {
    ENTRY(fmi3GetNominalsOfContinuousStates);
    if (nx > 0) NOT_NULL(nominals, "fmi3GetNominalsOfContinuousStates");
    return instance_nominals(i, "fmi3GetNominalsOfContinuousStates", nominals, nx);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nx) {
    ENTRY(fmi3GetContinuousStateDerivatives);
    if (nx > 0) NOT_NULL(derivatives, "fmi3GetContinuousStateDerivatives");
    return instance_derivatives(i, "fmi3GetContinuousStateDerivatives", derivatives, nx);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 indicators[], size_t n) {
    ENTRY(fmi3GetEventIndicators);
    if (n > 0) NOT_NULL(indicators, "fmi3GetEventIndicators");
    return instance_event_indicators(i, "fmi3GetEventIndicators", indicators, n);
}

/* The sizes the model description declares; the same in either interface. */
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    ENTRY(fmi3GetNumberOfContinuousStates);
    NOT_NULL(n, "fmi3GetNumberOfContinuousStates");
    *n = N_STATES;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    ENTRY(fmi3GetNumberOfEventIndicators);
    NOT_NULL(n, "fmi3GetNumberOfEventIndicators");
    *n = N_EVENT_INDICATORS;
    return fmi3OK;
}
