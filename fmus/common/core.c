/* The model-side half of a shipped FMU, independent of the FMI version: the instance, its phases,
   value access and the fixed-step integrator. The version's interface file (fmi2.c, fmi3.c)
   defines HOST_FIELDS (what it keeps of the importer's callbacks) and host_log, includes this
   file, and maps each FMI function onto one of the core_ functions, which return 1 on success
   and 0 after logging why not.

   Every variable is a Real (FMI 3.0: Float64), kept in one array r[] indexed by value reference.
   A step holds the inputs over the communication step and integrates with classic fixed-step
   RK4, splitting the step into equal sub-steps no longer than the parameter max_step. */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void model_start(const double *r, double *x);
static const char *model_derivatives(const double *r, const double *x, double *dx);
static void model_outputs(double *r, const double *x);

typedef enum { INSTANTIATED, INITIALIZING, STEPPING, TERMINATED, FAILED } Phase;

static const char *const PHASE_NAMES[] = {"instantiated", "initialization", "stepping", "terminated", "failed"};

typedef struct {
    HOST_FIELDS /* the importer keeps them alive until the instance is freed */
    char *name;
    Phase phase;
    double time;
    double r[NREALS];
    double x[NSTATES];
} Instance;

static void host_log(const Instance *c, const char *message);

/* Errors are always logged, whatever loggingOn says: they are what a user reads when a call fails. */
static void log_error(const Instance *c, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    host_log(c, msg);
}

#define IN(phase) (1u << (phase))

static int in_phase(const Instance *c, const char *function, unsigned allowed) {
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

/* ---- creation ---- */

/* The fields every version sets alike; name is the caller's, copied (the instance owns its copy). */
static int core_start(Instance *c, const char *name, void *(*allocate)(size_t, size_t)) {
    c->name = allocate(strlen(name) + 1, 1);
    if (!c->name) return 0;
    strcpy(c->name, name);
    memcpy(c->r, START, sizeof c->r);
    c->phase = INSTANTIATED;
    return 1;
}

/* ---- initialization, termination, reset ---- */

static int core_enter_initialization(Instance *c, const char *function, double start) {
    if (!in_phase(c, function, IN(INSTANTIATED))) return 0;
    c->time = start;
    c->phase = INITIALIZING;
    return 1;
}

static int core_exit_initialization(Instance *c, const char *function) {
    if (!in_phase(c, function, IN(INITIALIZING))) return 0;
    if (!(c->r[VR_max_step] > 0 && isfinite(c->r[VR_max_step]))) {
        log_error(c, "%s: parameter max_step must be a finite number > 0 (got %g s)", function, c->r[VR_max_step]);
        return 0;
    }
    refresh_initial_outputs(c);
    if (!all_finite(c->x, NSTATES)) {
        log_error(c, "%s: the initial state is not finite", function);
        return 0;
    }
    c->phase = STEPPING;
    return 1;
}

static int core_terminate(Instance *c, const char *function) {
    if (!in_phase(c, function, IN(STEPPING) | IN(FAILED))) return 0;
    c->phase = TERMINATED;
    return 1;
}

static void core_reset(Instance *c) {
    memcpy(c->r, START, sizeof c->r);
    c->time = 0.0;
    c->phase = INSTANTIATED;
}

/* ---- getting and setting values ---- */

static int valid_refs(const Instance *c, const char *function, const unsigned int vr[], size_t n) {
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= NREALS) {
            log_error(c, "%s: no Real variable has value reference %u", function, vr[i]);
            return 0;
        }
    return 1;
}

static int core_get(Instance *c, const char *function, const unsigned int vr[], size_t n, double value[]) {
    if (!valid_refs(c, function, vr, n)) return 0;
    if (c->phase == INSTANTIATED || c->phase == INITIALIZING) refresh_initial_outputs(c);
    for (size_t i = 0; i < n; i++) value[i] = c->r[vr[i]];
    return 1;
}

static int core_set(Instance *c, const char *function, const unsigned int vr[], size_t n, const double value[]) {
    if (!valid_refs(c, function, vr, n)) return 0;
    if (!in_phase(c, function, IN(INSTANTIATED) | IN(INITIALIZING) | IN(STEPPING))) return 0;
    for (size_t i = 0; i < n; i++) {
        char causality = CAUSALITY[vr[i]];
        if (causality == 'o') {
            log_error(c, "%s: %s is an output; it cannot be set", function, NAMES[vr[i]]);
            return 0;
        }
        if (causality == 'p' && c->phase == STEPPING) {
            log_error(c, "%s: %s is a fixed parameter; set it before the end of initialization", function,
                      NAMES[vr[i]]);
            return 0;
        }
    }
    for (size_t i = 0; i < n; i++) c->r[vr[i]] = value[i];
    return 1;
}

/* ---- stepping ---- */

static int core_do_step(Instance *c, const char *function, double t, double h) {
    if (!in_phase(c, function, IN(STEPPING))) return 0;
    if (!(h > 0 && isfinite(h))) {
        log_error(c, "%s: the communication step size must be > 0 (got %g)", function, h);
        return 0;
    }
    /* callers compute t from an integer tick, so it may differ from our t + h by rounding only */
    if (fabs(t - c->time) > 1e-9 * fmax(1.0, fabs(t))) {
        log_error(c, "%s: step starts at t = %.17g but the FMU is at t = %.17g", function, t, c->time);
        return 0;
    }
    int substeps = (int)ceil(h / c->r[VR_max_step] - 1e-9);
    if (substeps < 1) substeps = 1;
    double sub = h / substeps;
    for (int i = 0; i < substeps; i++) {
        const char *why = rk4(c->r, c->x, sub);
        if (why || !all_finite(c->x, NSTATES)) {
            c->phase = FAILED;
            log_error(c, "%s: at t = %g s %s", function, t + i * sub, why ? why : "the state became non-finite");
            return 0;
        }
    }
    c->time = t + h;
    model_outputs(c->r, c->x);
    return 1;
}
