/*
 * me_host.c - a minimal FMI 2.0 Model Exchange host in C, for the tests: a process with no Python.
 *
 *   me_host DIR MODEL_IDENTIFIER GUID NX NZ STOP STEP OUT_VRS [START_VALUES]
 *
 * As fmi_host.c (NX continuous states and NZ event indicators, as the model description says), but
 * the host integrates the FMU's equations itself: the classical Runge-Kutta
 * method (RK4) with the fixed step STEP, the event indicators checked for a change of sign at every
 * step end and a change located by bisection on the step (each trial an RK4 step from the step's
 * start), the event then handled in Event Mode; it stops where fmi2NewDiscreteStates or
 * fmi2CompletedIntegratorStep asks for terminateSimulation.  OUT_VRS are Real value references, or
 * Boolean ones written bN; one CSV row per step (time first, %.17g), and at a state event the row
 * of the located time; then "# end t" with the time it stopped.  It instantiates, runs, frees,
 * instantiates and initializes again, frees, unloads the binary and exits 0.  Exit status: 2 usage,
 * 3 loading, 4 an FMI call failed.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "host.h"

#define MAX_N 64

#define LOAD(F) F = (F##TYPE *)dlsym(lib, #F); if (!F) { fprintf(stderr, "no %s\n", #F); return 3; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s returned %d\n", #call, (int)s_); return 4; } } while (0)

static fmi2InstantiateTYPE *fmi2Instantiate;
static fmi2FreeInstanceTYPE *fmi2FreeInstance;
static fmi2SetupExperimentTYPE *fmi2SetupExperiment;
static fmi2EnterInitializationModeTYPE *fmi2EnterInitializationMode;
static fmi2ExitInitializationModeTYPE *fmi2ExitInitializationMode;
static fmi2TerminateTYPE *fmi2Terminate;
static fmi2GetRealTYPE *fmi2GetReal;
static fmi2GetBooleanTYPE *fmi2GetBoolean;
static fmi2SetRealTYPE *fmi2SetReal;
static fmi2EnterEventModeTYPE *fmi2EnterEventMode;
static fmi2NewDiscreteStatesTYPE *fmi2NewDiscreteStates;
static fmi2EnterContinuousTimeModeTYPE *fmi2EnterContinuousTimeMode;
static fmi2CompletedIntegratorStepTYPE *fmi2CompletedIntegratorStep;
static fmi2SetTimeTYPE *fmi2SetTime;
static fmi2SetContinuousStatesTYPE *fmi2SetContinuousStates;
static fmi2GetDerivativesTYPE *fmi2GetDerivatives;
static fmi2GetEventIndicatorsTYPE *fmi2GetEventIndicators;
static fmi2GetContinuousStatesTYPE *fmi2GetContinuousStates;
static fmi2GetNominalsOfContinuousStatesTYPE *fmi2GetNominalsOfContinuousStates;

typedef struct {
    fmi2ValueReference vr[256];
    int boolean[256];
    size_t n;
} outputs;

static void parse_outputs(const char *text, outputs *o)
{
    char *copy = strdup(text), *save = NULL;
    o->n = 0;
    for (char *p = strtok_r(copy, ",", &save); p && o->n < 256; p = strtok_r(NULL, ",", &save)) {
        o->boolean[o->n] = *p == 'b';
        o->vr[o->n++] = (fmi2ValueReference)strtoul(p + (*p == 'b'), NULL, 10);
    }
    free(copy);
}

static int print_row(fmi2Component c, double t, const outputs *o)
{
    printf("%.17g", t);
    for (size_t i = 0; i < o->n; i++) {
        if (o->boolean[i]) {
            fmi2Boolean b;
            CHECK(fmi2GetBoolean(c, &o->vr[i], 1, &b));
            printf(",%d", b ? 1 : 0);
        } else {
            fmi2Real r;
            CHECK(fmi2GetReal(c, &o->vr[i], 1, &r));
            printf(",%.17g", r);
        }
    }
    printf("\n");
    return 0;
}

/* dx at (t, x) */
static int derivatives(fmi2Component c, double t, const double *x, double *dx, size_t n)
{
    CHECK(fmi2SetTime(c, t));
    CHECK(fmi2SetContinuousStates(c, x, n));
    CHECK(fmi2GetDerivatives(c, dx, n));
    return 0;
}

/* one RK4 step of h from (t, x) into x1 */
static int rk4(fmi2Component c, double t, const double *x, double h, double *x1, size_t n)
{
    double k[4][MAX_N], y[MAX_N];
    static const double at[4] = {0.0, 0.5, 0.5, 1.0};
    for (int s = 0; s < 4; s++) {
        for (size_t i = 0; i < n; i++) y[i] = s ? x[i] + at[s] * h * k[s - 1][i] : x[i];
        if (derivatives(c, t + at[s] * h, y, k[s], n)) return 4;
    }
    for (size_t i = 0; i < n; i++) x1[i] = x[i] + h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    return 0;
}

/* the indicators at (t, x) */
static int indicators(fmi2Component c, double t, const double *x, size_t n, double *z, size_t nz)
{
    CHECK(fmi2SetTime(c, t));
    CHECK(fmi2SetContinuousStates(c, x, n));
    CHECK(fmi2GetEventIndicators(c, z, nz));
    return 0;
}

static int crossed(const double *z0, const double *z1, size_t nz)
{
    for (size_t i = 0; i < nz; i++) {
        if (z0[i] * z1[i] < 0.0 || (z1[i] == 0.0 && z0[i] != 0.0)) return 1;
    }
    return 0;
}

/* Event Mode until the FMU needs no more iterations; *terminate if it asks to end */
static int event_mode(fmi2Component c, int *terminate)
{
    fmi2EventInfo info;
    CHECK(fmi2EnterEventMode(c));
    do {
        CHECK(fmi2NewDiscreteStates(c, &info));
    } while (info.newDiscreteStatesNeeded && !info.terminateSimulation);
    *terminate = info.terminateSimulation != fmi2False;
    if (!*terminate) CHECK(fmi2EnterContinuousTimeMode(c));
    return 0;
}

static int run(fmi2Component c, double stop, double h, const outputs *o, size_t n, size_t nz)
{
    double x[MAX_N], x1[MAX_N], xe[MAX_N], nominal[MAX_N], z0[MAX_N], z1[MAX_N], ze[MAX_N];
    int terminate = 0;
    fmi2EventInfo info;
    do {
        CHECK(fmi2NewDiscreteStates(c, &info));
    } while (info.newDiscreteStatesNeeded && !info.terminateSimulation);
    if (info.terminateSimulation) return 4;
    CHECK(fmi2EnterContinuousTimeMode(c));
    CHECK(fmi2GetNominalsOfContinuousStates(c, nominal, n));
    CHECK(fmi2GetContinuousStates(c, x, n));
    CHECK(fmi2GetEventIndicators(c, z0, nz));
    if (print_row(c, 0.0, o)) return 4;
    long steps = (long)(stop / h + 0.5);
    double t = 0.0;
    for (long k = 1; k <= steps && !terminate; k++) {
        double t0 = (double)(k - 1) * h, t1 = (double)k * h;
        if (rk4(c, t0, x, h, x1, n) || indicators(c, t1, x1, n, z1, nz)) return 4;
        if (crossed(z0, z1, nz)) { /* bisect the step: (lo, hi] holds the first change of sign */
            double lo = 0.0, hi = h;
            memcpy(xe, x1, sizeof xe);
            for (int i = 0; i < 200 && hi - lo > 1e-13; i++) {
                double mid = 0.5 * (lo + hi), xm[MAX_N];
                if (rk4(c, t0, x, mid, xm, n) || indicators(c, t0 + mid, xm, n, ze, nz)) return 4;
                if (crossed(z0, ze, nz)) {
                    hi = mid;
                    memcpy(xe, xm, sizeof xe);
                } else {
                    lo = mid;
                }
            }
            t1 = t0 + hi;
            memcpy(x1, xe, sizeof x1);
            if (indicators(c, t1, x1, n, z1, nz)) return 4;
        }
        fmi2Boolean enter = fmi2False, stop_now = fmi2False;
        CHECK(fmi2SetTime(c, t1));
        CHECK(fmi2SetContinuousStates(c, x1, n));
        CHECK(fmi2CompletedIntegratorStep(c, fmi2True, &enter, &stop_now));
        terminate = stop_now != fmi2False;
        if (!terminate && (enter || crossed(z0, z1, nz)) && event_mode(c, &terminate)) return 4;
        if (print_row(c, t1, o)) return 4;
        memcpy(x, x1, sizeof x);
        memcpy(z0, z1, sizeof z0);
        t = t1;
    }
    printf("# end %.17g\n", t);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 9) {
        fprintf(stderr, "usage: me_host DIR MODEL_IDENTIFIER GUID NX NZ STOP STEP OUT_VRS [vr=value,...]\n");
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    const size_t n = strtoul(argv[4], NULL, 10), nz = strtoul(argv[5], NULL, 10);
    const double stop = atof(argv[6]), step = atof(argv[7]);
    if (n == 0 || n > MAX_N || nz > MAX_N) {
        fprintf(stderr, "NX must lie in 1 to %d and NZ in 0 to %d\n", MAX_N, MAX_N);
        return 2;
    }
    outputs out;
    parse_outputs(argv[8], &out);
    fmi2ValueReference start_vr[256];
    double start_value[256];
    size_t n_start = 0;
    if (argc > 9) {
        long given = parse_starts(argv[9], start_vr, start_value, 256);
        if (given < 0) return 2;
        n_start = (size_t)given;
    }
    char path[PATH_SIZE], uri[13000];
    void *lib = open_fmu(dir, id, path, uri, sizeof uri);
    if (!lib) return 3;
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2Terminate) LOAD(fmi2GetReal) LOAD(fmi2GetBoolean) LOAD(fmi2SetReal)
    LOAD(fmi2EnterEventMode) LOAD(fmi2NewDiscreteStates) LOAD(fmi2EnterContinuousTimeMode)
    LOAD(fmi2CompletedIntegratorStep) LOAD(fmi2SetTime) LOAD(fmi2SetContinuousStates) LOAD(fmi2GetDerivatives)
    LOAD(fmi2GetEventIndicators) LOAD(fmi2GetContinuousStates) LOAD(fmi2GetNominalsOfContinuousStates)
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    for (int round = 0; round < 2; round++) {
        const char *logging = getenv("FMI_HOST_LOGGING");
        fmi2Component c = fmi2Instantiate("host", fmi2ModelExchange, guid, uri, &callbacks, fmi2False,
                                          logging && *logging ? fmi2True : fmi2False);
        if (!c) {
            fprintf(stderr, "fmi2Instantiate returned NULL\n");
            return 3;
        }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop));
        CHECK(fmi2EnterInitializationMode(c));
        if (n_start) CHECK(fmi2SetReal(c, start_vr, n_start, start_value));
        CHECK(fmi2ExitInitializationMode(c));
        if (round == 0 && run(c, stop, step, &out, n, nz)) return 4;
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    return 0;
}
