/* The FMI 2.0 co-simulation interface shared by every FMU that ncs ships.

   A model file includes the generated "vars.h" (value references, causality, names and start
   values, written by the build from the model's modelDescription.xml, so that the XML is the
   one place they are declared), defines NSTATES and three functions, and then includes this
   file:

     model_start(r, x)             the initial state from the parameters
     model_derivatives(r, x, dx)   dx = f(x; inputs and parameters in r); returns NULL, or why
                                   the state left the model's domain
     model_outputs(r, x)           write the outputs into r from the state

   Every variable is a Real, kept in one array r[] indexed by value reference. doStep holds the
   inputs over the communication step and integrates with classic fixed-step RK4, splitting the
   step into equal sub-steps no longer than the parameter max_step. */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

static void model_start(const double *r, double *x);
static const char *model_derivatives(const double *r, const double *x, double *dx);
static void model_outputs(double *r, const double *x);

typedef enum { INSTANTIATED, INITIALIZING, STEPPING, TERMINATED, FAILED } Phase;

static const char *const PHASE_NAMES[] = {"instantiated", "initialization", "stepping", "terminated", "failed"};

typedef struct {
    const fmi2CallbackFunctions *cb; /* the environment keeps it alive until fmi2FreeInstance */
    char *name;
    Phase phase;
    double time;
    double r[NREALS];
    double x[NSTATES];
} Instance;

/* Errors are always logged, whatever loggingOn says: they are what a user reads when a call fails. */
static void log_error(const Instance *c, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (c->cb->logger) c->cb->logger(c->cb->componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", msg);
}

#define IN(phase) (1u << (phase))

static int in_phase(Instance *c, const char *function, unsigned allowed) {
    if (allowed & (1u << c->phase)) return 1;
    log_error(c, "%s: not allowed in the %s phase", function, PHASE_NAMES[c->phase]);
    return 0;
}


static int all_finite(const double *v, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Outputs are InitialUnknowns: before the first step they follow from the start values. */
static void refresh_initial_outputs(Instance *c) {
    model_start(c->r, c->x);
    model_outputs(c->r, c->x);
}

static const char *rk4(const double *r, double *x, double h) {
    double k1[NSTATES], k2[NSTATES], k3[NSTATES], k4[NSTATES], tmp[NSTATES];
    const char *why;
    if ((why = model_derivatives(r, x, k1))) return why;
    for (int i = 0; i < NSTATES; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
    if ((why = model_derivatives(r, tmp, k2))) return why;
    for (int i = 0; i < NSTATES; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
    if ((why = model_derivatives(r, tmp, k3))) return why;
    for (int i = 0; i < NSTATES; i++) tmp[i] = x[i] + h * k3[i];
    if ((why = model_derivatives(r, tmp, k4))) return why;
    for (int i = 0; i < NSTATES; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return NULL;
}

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
    c->name = cb->allocateMemory(strlen(tmp.name) + 1, 1);
    if (!c->name) {
        cb->freeMemory(c);
        return NULL;
    }
    strcpy(c->name, tmp.name);
    memcpy(c->r, START, sizeof c->r);
    c->phase = INSTANTIATED;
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
    if (!in_phase(c, "fmi2EnterInitializationMode", IN(INSTANTIATED))) return fmi2Error;
    c->phase = INITIALIZING;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    if (!in_phase(c, "fmi2ExitInitializationMode", IN(INITIALIZING))) return fmi2Error;
    if (!(c->r[VR_max_step] > 0 && isfinite(c->r[VR_max_step]))) {
        log_error(c, "fmi2ExitInitializationMode: parameter max_step must be a finite number > 0 (got %g s)",
                  c->r[VR_max_step]);
        return fmi2Error;
    }
    refresh_initial_outputs(c);
    if (!all_finite(c->x, NSTATES)) {
        log_error(c, "fmi2ExitInitializationMode: the initial state is not finite");
        return fmi2Error;
    }
    c->phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = comp;
    if (!in_phase(c, "fmi2Terminate", IN(STEPPING) | IN(FAILED))) return fmi2Error;
    c->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = comp;
    memcpy(c->r, START, sizeof c->r);
    c->time = 0.0;
    c->phase = INSTANTIATED;
    return fmi2OK;
}

/* ---- getting and setting values ---- */

static int valid_refs(Instance *c, const char *function, const fmi2ValueReference vr[], size_t n) {
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= NREALS) {
            log_error(c, "%s: no Real variable has value reference %u", function, vr[i]);
            return 0;
        }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *c = comp;
    if (!valid_refs(c, "fmi2GetReal", vr, n)) return fmi2Error;
    if (c->phase == INSTANTIATED || c->phase == INITIALIZING) refresh_initial_outputs(c);
    for (size_t i = 0; i < n; i++) value[i] = c->r[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *c = comp;
    if (!valid_refs(c, "fmi2SetReal", vr, n)) return fmi2Error;
    if (!in_phase(c, "fmi2SetReal", IN(INSTANTIATED) | IN(INITIALIZING) | IN(STEPPING))) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        char causality = CAUSALITY[vr[i]];
        if (causality == 'o') {
            log_error(c, "fmi2SetReal: %s is an output; it cannot be set", NAMES[vr[i]]);
            return fmi2Error;
        }
        if (causality == 'p' && c->phase == STEPPING) {
            log_error(c, "fmi2SetReal: %s is a fixed parameter; set it before fmi2ExitInitializationMode",
                      NAMES[vr[i]]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < n; i++) c->r[vr[i]] = value[i];
    return fmi2OK;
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
    Instance *c = comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in_phase(c, "fmi2DoStep", IN(STEPPING))) return fmi2Error;
    if (!(h > 0 && isfinite(h))) {
        log_error(c, "fmi2DoStep: the communication step size must be > 0 (got %g)", h);
        return fmi2Error;
    }
    /* callers compute t from an integer tick, so it may differ from our t + h by rounding only */
    if (fabs(t - c->time) > 1e-9 * fmax(1.0, fabs(t))) {
        log_error(c, "fmi2DoStep: step starts at t = %.17g but the FMU is at t = %.17g", t, c->time);
        return fmi2Error;
    }
    int substeps = (int)ceil(h / c->r[VR_max_step] - 1e-9);
    if (substeps < 1) substeps = 1;
    double sub = h / substeps;
    for (int i = 0; i < substeps; i++) {
        const char *why = rk4(c->r, c->x, sub);
        if (why || !all_finite(c->x, NSTATES)) {
            c->phase = FAILED;
            log_error(c, "fmi2DoStep: at t = %g s %s", t + i * sub, why ? why : "the state became non-finite");
            return fmi2Error;
        }
    }
    c->time = t + h;
    model_outputs(c->r, c->x);
    return fmi2OK;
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
