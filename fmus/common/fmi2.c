/* The FMI 2.0 co-simulation API over core.c (included through cosim.c when FMI_VERSION is 2). */

#include "fmi2Functions.h"

#define HOST_FIELDS const fmi2CallbackFunctions *cb;
#include "core.c"

static void host_log(const Instance *c, const char *message) {
    if (c->cb->logger) c->cb->logger(c->cb->componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", message);
}

static fmi2Status status(int ok) { return ok ? fmi2OK : fmi2Error; }

/* ---- inquiry, creation, destruction ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    (void)c, (void)loggingOn, (void)n, (void)categories; /* only errors are logged, always */
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources, (void)visible, (void)loggingOn;
    if (!cb || !cb->allocateMemory || !cb->freeMemory) return NULL;
    Instance tmp = {.cb = cb, .name = (char *)(name ? name : MODEL_IDENTIFIER)};
    if (type != fmi2CoSimulation) {
        log_error(&tmp, "fmi2Instantiate: " MODEL_IDENTIFIER " is a co-simulation FMU only");
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        log_error(&tmp, "fmi2Instantiate: GUID %s does not match this binary's " MODEL_GUID, guid ? guid : "(null)");
        return NULL;
    }
    Instance *c = cb->allocateMemory(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = cb;
    if (!core_start(c, tmp.name, cb->allocateMemory)) {
        cb->freeMemory(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = comp;
    if (!c) return;
    c->cb->freeMemory(c->name);
    c->cb->freeMemory(c);
}

/* ---- initialization, termination, reset ---- */

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    Instance *c = comp;
    (void)tolDefined, (void)tol, (void)stopDefined, (void)stop; /* fixed-step: no tolerance, no horizon */
    if (!in_phase(c, "fmi2SetupExperiment", IN(INSTANTIATED))) return fmi2Error;
    c->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    return status(core_enter_initialization(c, "fmi2EnterInitializationMode", c->time));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    return status(core_exit_initialization(comp, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component comp) { return status(core_terminate(comp, "fmi2Terminate")); }

fmi2Status fmi2Reset(fmi2Component comp) {
    core_reset(comp);
    return fmi2OK;
}

/* ---- getting and setting values ---- */

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    return status(core_get(comp, "fmi2GetReal", vr, n, value));
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    return status(core_set(comp, "fmi2SetReal", vr, n, value));
}

/* Only Reals exist; asking for none of another type is fine. */
#define NO_VARIABLES_OF(TYPE, FUNCTION)                                                  \
    if (n == 0) return fmi2OK;                                                          \
    (void)vr, (void)value;                                                              \
    log_error((Instance *)comp, FUNCTION ": " MODEL_IDENTIFIER " has no " TYPE " variables"); \
    return fmi2Error;

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    NO_VARIABLES_OF("Integer", "fmi2GetInteger")
}
fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    NO_VARIABLES_OF("Integer", "fmi2SetInteger")
}
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    NO_VARIABLES_OF("Boolean", "fmi2GetBoolean")
}
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    NO_VARIABLES_OF("Boolean", "fmi2SetBoolean")
}
fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    NO_VARIABLES_OF("String", "fmi2GetString")
}
fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    NO_VARIABLES_OF("String", "fmi2SetString")
}

/* ---- capabilities the model description declares absent ---- */

static fmi2Status unsupported(fmi2Component comp, const char *function) {
    log_error((Instance *)comp, "%s: not supported by " MODEL_IDENTIFIER " (see its modelDescription.xml)", function);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s, (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    (void)s, (void)bytes, (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    (void)s, (void)bytes, (void)size;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

/* ---- stepping ---- */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return status(core_do_step(comp, "fmi2DoStep", t, h));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard; /* doStep never returns fmi2Pending */
}
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((Instance *)comp)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
