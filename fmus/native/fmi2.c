/*
 * quadcosim native FMUs: the FMI 2.0 entry points, co-simulation and Model
 * Exchange, each a thin call of an instance's life (runtime.c).
 */
#include <math.h>
#include <stdarg.h>
#include <string.h>

#include "fmi2Functions.h"
#include "runtime.h"

const char FMI[] = "fmi2";
const char *const KIND_NAMES[3] = {[REAL] = "a Real", [INTEGER] = "an Integer", [BOOLEAN] = "a Boolean"};

static void log_error(void (*logger)(void), void *environment, const char *name, const char *message) {
    ((fmi2CallbackLogger)logger)(environment, name, fmi2Error, "logStatusError", "%s", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    ENTRY(fmi2SetDebugLogging);
    (void)on;
    if (n > 0) NOT_NULL(categories, "fmi2SetDebugLogging");
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *callbacks, fmi2Boolean visible, fmi2Boolean logging) {
    fmi2CallbackLogger logger = callbacks ? callbacks->logger : NULL;
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation && type != fmi2ModelExchange) return NULL;
    if (!guid || strcmp(guid, MODEL_GUID) != 0) { /* the model description of another FMU, or of another build */
        if (logger)
            logger(callbacks->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate is refused: GUID %s is not this FMU's, %s", guid ? guid : "NULL", MODEL_GUID);
        return NULL;
    }
    return instance_new(name, type == fmi2ModelExchange, log_error, (void (*)(void))logger, callbacks ? callbacks->componentEnvironment : NULL);
}

void fmi2FreeInstance(fmi2Component c) { instance_free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    ENTRY(fmi2SetupExperiment);
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    return instance_setup(i, "fmi2SetupExperiment", start);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTRY(fmi2EnterInitializationMode);
    instance_enter(i, INITIALIZATION_MODE);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTRY(fmi2ExitInitializationMode);
    return instance_exit_initialization(i);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTRY(fmi2Terminate);
    instance_enter(i, TERMINATED);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTRY(fmi2Reset);
    instance_reset(i);
    return fmi2OK;
}

/* The checks that every fmi2Get and fmi2Set function makes before it reads its arguments. */
#define ARGUMENTS_CALL(call) \
    ENTRY(call); \
    if (n > 0) { \
        NOT_NULL(vr, #call); \
        NOT_NULL(values, #call); \
    }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real values[]) {
    ARGUMENTS_CALL(fmi2GetReal);
    return instance_get(i, "fmi2GetReal", vr, n, values, REAL);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real values[]) {
    ARGUMENTS_CALL(fmi2SetReal);
    return instance_set(i, "fmi2SetReal", vr, n, values, REAL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer values[]) {
    GET_EACH(fmi2GetInteger, INTEGER, (fmi2Integer)x);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer values[]) {
    SET_EACH(fmi2SetInteger, INTEGER, values[k]);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean values[]) {
    GET_EACH(fmi2GetBoolean, BOOLEAN, x != 0.0);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean values[]) {
    SET_EACH(fmi2SetBoolean, BOOLEAN, values[k] ? 1.0 : 0.0);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String values[]) {
    ARGUMENTS_CALL(fmi2GetString);
    return n ? refuse(i, "this FMU has no String variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String values[]) {
    ARGUMENTS_CALL(fmi2SetString);
    return n ? refuse(i, "this FMU has no String variables") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    ENTRY(fmi2DoStep);
    (void)noSetPrior;
    return instance_step(i, "fmi2DoStep", t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTRY(fmi2CancelStep);
    return refuse(i, "fmi2CancelStep is not supported");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    ENTRY(fmi2GetFMUstate);
    return state_get(i, "fmi2GetFMUstate", state);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    ENTRY(fmi2SetFMUstate);
    return state_set(i, "fmi2SetFMUstate", state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    ENTRY(fmi2FreeFMUstate);
    return state_free(i, "fmi2FreeFMUstate", state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    ENTRY(fmi2SerializedFMUstateSize);
    return state_size(i, "fmi2SerializedFMUstateSize", state, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    ENTRY(fmi2SerializeFMUstate);
    return state_serialize(i, "fmi2SerializeFMUstate", state, (unsigned char *)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    ENTRY(fmi2DeSerializeFMUstate);
    return state_deserialize(i, "fmi2DeSerializeFMUstate", (const unsigned char *)bytes, size, state);
}

/* u: the unknowns, z: the knowns, dv: the seed, dz: the sensitivity (FMI 2.0's names) */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    ENTRY(fmi2GetDirectionalDerivative);
    if (nu > 0) {
        NOT_NULL(u, "fmi2GetDirectionalDerivative");
        NOT_NULL(dz, "fmi2GetDirectionalDerivative");
    }
    if (nz > 0) {
        NOT_NULL(z, "fmi2GetDirectionalDerivative");
        NOT_NULL(dv, "fmi2GetDirectionalDerivative");
    }
    return instance_directional_derivative(i, "fmi2GetDirectionalDerivative", u, nu, z, nz, dv, dz);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real values[]) {
    ENTRY(fmi2SetRealInputDerivatives);
    (void)vr; (void)n; (void)order; (void)values;
    return refuse(i, "fmi2SetRealInputDerivatives is not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real values[]) {
    ENTRY(fmi2GetRealOutputDerivatives);
    (void)vr; (void)n; (void)order; (void)values;
    return refuse(i, "fmi2GetRealOutputDerivatives is not supported");
}

/* The status inquiries: the time of the last step, and that the FMU never asks to terminate.  Every other
   inquiry is of a step that is pending or discarded, which these FMUs' steps never are: fmi2Discard, as FMI 2.0
   has it for a status that is not available (section 4.2.3). */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    ENTRY(fmi2GetStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ENTRY(fmi2GetRealStatus);
    NOT_NULL(value, "fmi2GetRealStatus");
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = instance_time(i);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    ENTRY(fmi2GetIntegerStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ENTRY(fmi2GetBooleanStatus);
    NOT_NULL(value, "fmi2GetBooleanStatus");
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ENTRY(fmi2GetStringStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

/* -- Model Exchange ------------------------------------------------------------------------------------------ */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ENTRY(fmi2EnterEventMode);
    instance_enter(i, EVENT_MODE);
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    double next;
    ENTRY(fmi2NewDiscreteStates);
    NOT_NULL(info, "fmi2NewDiscreteStates");
    if (instance_event_update(i, &next) != fmi2OK) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = isfinite(next) ? fmi2True : fmi2False;
    info->nextEventTime = isfinite(next) ? next : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ENTRY(fmi2EnterContinuousTimeMode);
    instance_enter(i, CONTINUOUS_TIME_MODE);
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    ENTRY(fmi2CompletedIntegratorStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(enterEventMode, "fmi2CompletedIntegratorStep");
    NOT_NULL(terminateSimulation, "fmi2CompletedIntegratorStep");
    *enterEventMode = *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ENTRY(fmi2SetTime);
    return instance_set_time(i, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ENTRY(fmi2SetContinuousStates);
    if (nx > 0) NOT_NULL(x, "fmi2SetContinuousStates");
    return instance_states(i, "fmi2SetContinuousStates", (double *)x, nx, 1);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ENTRY(fmi2GetContinuousStates);
    if (nx > 0) NOT_NULL(x, "fmi2GetContinuousStates");
    return instance_states(i, "fmi2GetContinuousStates", x, nx, 0);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ENTRY(fmi2GetNominalsOfContinuousStates);
    if (nx > 0) NOT_NULL(x_nominal, "fmi2GetNominalsOfContinuousStates");
    return instance_nominals(i, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ENTRY(fmi2GetDerivatives);
    if (nx > 0) NOT_NULL(derivatives, "fmi2GetDerivatives");
    return instance_derivatives(i, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    ENTRY(fmi2GetEventIndicators);
    if (ni > 0) NOT_NULL(eventIndicators, "fmi2GetEventIndicators");
    return instance_event_indicators(i, "fmi2GetEventIndicators", eventIndicators, ni);
}
