/* The FMI 3.0 co-simulation API over core.c (included through cosim.c when FMI_VERSION is 3).

   The FMU has no events, clocks or intermediate updates: it never asks for event handling, never
   returns early and never asks to terminate, so fmi3DoStep always clears those flags. */

#include "fmi3Functions.h"

#define HOST_FIELDS                \
    fmi3InstanceEnvironment env;   \
    fmi3LogMessageCallback logger;
#include "core.c"

static void host_log(const Instance *c, const char *message) {
    if (c->logger) c->logger(c->env, fmi3Error, "logStatusError", message);
}

static fmi3Status status(int ok) { return ok ? fmi3OK : fmi3Error; }

static void *allocate(size_t n, size_t size) { return calloc(n, size); }

static fmi3Status unsupported(fmi3Instance instance, const char *function) {
    log_error(instance, "%s: not supported by " MODEL_IDENTIFIER " (see its modelDescription.xml)", function);
    return fmi3Error;
}

/* ---- inquiry, creation, destruction ---- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t n, const fmi3String categories[]) {
    (void)instance, (void)loggingOn, (void)n, (void)categories; /* only errors are logged, always */
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logger, fmi3IntermediateUpdateCallback update) {
    (void)resources, (void)visible, (void)loggingOn, (void)eventModeUsed, (void)earlyReturnAllowed, (void)update;
    Instance tmp = {.env = env, .logger = logger, .name = (char *)(name ? name : MODEL_IDENTIFIER)};
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        log_error(&tmp, "fmi3InstantiateCoSimulation: instantiation token %s does not match this binary's " MODEL_GUID,
                  token ? token : "(null)");
        return NULL;
    }
    if (nRequired > 0 && required) {
        log_error(&tmp, "fmi3InstantiateCoSimulation: " MODEL_IDENTIFIER " has no intermediate variables");
        return NULL;
    }
    Instance *c = allocate(1, sizeof(Instance));
    if (!c) return NULL;
    c->env = env;
    c->logger = logger;
    if (!core_start(c, tmp.name, allocate)) {
        free(c);
        return NULL;
    }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logger) {
    (void)token, (void)resources, (void)visible, (void)loggingOn;
    Instance tmp = {.env = env, .logger = logger, .name = (char *)(name ? name : MODEL_IDENTIFIER)};
    log_error(&tmp, "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER " is a co-simulation FMU only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)token, (void)resources, (void)visible, (void)loggingOn, (void)clockUpdate, (void)lock, (void)unlock;
    Instance tmp = {.env = env, .logger = logger, .name = (char *)(name ? name : MODEL_IDENTIFIER)};
    log_error(&tmp, "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER " is a co-simulation FMU only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *c = instance;
    if (!c) return;
    free(c->name);
    free(c);
}

/* ---- initialization, termination, reset ---- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime; /* fixed-step, no horizon */
    return status(core_enter_initialization(instance, "fmi3EnterInitializationMode", startTime));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return status(core_exit_initialization(instance, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return status(core_terminate(instance, "fmi3Terminate")); }

fmi3Status fmi3Reset(fmi3Instance instance) {
    core_reset(instance);
    return fmi3OK;
}

/* ---- getting and setting values ---- */

static int one_value_each(const Instance *c, const char *function, size_t nValueReferences, size_t nValues) {
    if (nValues == nValueReferences) return 1; /* every variable is a scalar */
    log_error(c, "%s: %zu values for %zu scalar variables", function, nValues, nValueReferences);
    return 0;
}

/* the independent variable, time: the value reference after the last Real (the build declares it so) */
#define VR_TIME NREALS

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 values[],
                          size_t nValues) {
    Instance *c = instance;
    if (!one_value_each(c, "fmi3GetFloat64", n, nValues)) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_TIME)
            values[i] = c->time;
        else if (!core_get(c, "fmi3GetFloat64", &vr[i], 1, &values[i]))
            return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 values[],
                          size_t nValues) {
    return status(one_value_each(instance, "fmi3SetFloat64", n, nValues) &&
                  core_set(instance, "fmi3SetFloat64", vr, n, values));
}

/* Only Float64 variables exist; asking for none of another type is fine. */
static fmi3Status no_variables(fmi3Instance instance, const char *function, size_t n) {
    if (n == 0) return fmi3OK;
    log_error(instance, "%s: " MODEL_IDENTIFIER " has Float64 variables only", function);
    return fmi3Error;
}

#define NO_VARIABLES_OF(TYPE)                                                                                   \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3##TYPE values[], \
                             size_t nValues) {                                                                  \
        (void)vr, (void)values, (void)nValues;                                                                  \
        return no_variables(instance, "fmi3Get" #TYPE, n);                                                      \
    }                                                                                                           \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,                     \
                             const fmi3##TYPE values[], size_t nValues) {                                       \
        (void)vr, (void)values, (void)nValues;                                                                  \
        return no_variables(instance, "fmi3Set" #TYPE, n);                                                      \
    }

NO_VARIABLES_OF(Float32)
NO_VARIABLES_OF(Int8)
NO_VARIABLES_OF(UInt8)
NO_VARIABLES_OF(Int16)
NO_VARIABLES_OF(UInt16)
NO_VARIABLES_OF(Int32)
NO_VARIABLES_OF(UInt32)
NO_VARIABLES_OF(Int64)
NO_VARIABLES_OF(UInt64)
NO_VARIABLES_OF(Boolean)
NO_VARIABLES_OF(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)vr, (void)sizes, (void)values, (void)nValues;
    return no_variables(instance, "fmi3GetBinary", n);
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)sizes, (void)values, (void)nValues;
    return no_variables(instance, "fmi3SetBinary", n);
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock values[]) {
    (void)vr, (void)values;
    return no_variables(instance, "fmi3GetClock", n);
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[]) {
    (void)vr, (void)values;
    return no_variables(instance, "fmi3SetClock", n);
}

/* ---- stepping ---- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { (void)instance; return fmi3OK; }

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Instance *c = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    int ok = core_do_step(c, "fmi3DoStep", t, h);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->time;
    return status(ok);
}

/* ---- capabilities the model description declares absent ---- */

#define UNSUPPORTED(NAME, ...)                        \
    fmi3Status NAME(fmi3Instance instance, __VA_ARGS__) { \
        return unsupported(instance, #NAME);          \
    }
#define UNSUPPORTED0(NAME) \
    fmi3Status NAME(fmi3Instance instance) { return unsupported(instance, #NAME); }

/* their parameters are unused by design */
#pragma GCC diagnostic ignored "-Wunused-parameter"
UNSUPPORTED(fmi3GetFMUState, fmi3FMUState *s)
UNSUPPORTED(fmi3SetFMUState, fmi3FMUState s)
UNSUPPORTED(fmi3FreeFMUState, fmi3FMUState *s)
UNSUPPORTED(fmi3SerializedFMUStateSize, fmi3FMUState s, size_t *size)
UNSUPPORTED(fmi3SerializeFMUState, fmi3FMUState s, fmi3Byte bytes[], size_t size)
UNSUPPORTED(fmi3DeserializeFMUState, const fmi3Byte bytes[], size_t size, fmi3FMUState *s)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference vr, size_t *n)
UNSUPPORTED(fmi3GetVariableDependencies, fmi3ValueReference dependent, size_t elements[],
            fmi3ValueReference independents[], size_t independentElements[], fmi3DependencyKind kinds[], size_t n)
UNSUPPORTED(fmi3GetDirectionalDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
            const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
            fmi3Float64 sensitivity[], size_t nSensitivity)
UNSUPPORTED(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
            const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
            fmi3Float64 sensitivity[], size_t nSensitivity)
UNSUPPORTED0(fmi3EnterConfigurationMode)
UNSUPPORTED0(fmi3ExitConfigurationMode)
UNSUPPORTED(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
            fmi3IntervalQualifier qualifiers[])
UNSUPPORTED(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
            fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
UNSUPPORTED(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
UNSUPPORTED(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
            fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 intervals[])
UNSUPPORTED(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
            const fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
UNSUPPORTED(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
            const fmi3UInt64 resolutions[])
UNSUPPORTED0(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3UpdateDiscreteStates, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
            fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged, fmi3Boolean *nextEventTimeDefined,
            fmi3Float64 *nextEventTime)
UNSUPPORTED0(fmi3EnterEventMode)
UNSUPPORTED0(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3CompletedIntegratorStep, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
            fmi3Boolean *terminateSimulation)
UNSUPPORTED(fmi3SetTime, fmi3Float64 time)
UNSUPPORTED(fmi3SetContinuousStates, const fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetContinuousStateDerivatives, fmi3Float64 dx[], size_t n)
UNSUPPORTED(fmi3GetEventIndicators, fmi3Float64 indicators[], size_t n)
UNSUPPORTED(fmi3GetContinuousStates, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[], size_t n)
UNSUPPORTED(fmi3GetNumberOfEventIndicators, size_t *n)
UNSUPPORTED(fmi3GetNumberOfContinuousStates, size_t *n)
UNSUPPORTED(fmi3GetOutputDerivatives, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
            fmi3Float64 values[], size_t nValues)
UNSUPPORTED(fmi3ActivateModelPartition, fmi3ValueReference clock, fmi3Float64 activationTime)
