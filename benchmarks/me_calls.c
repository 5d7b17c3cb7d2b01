/*
 * me_calls.c - what a host's integrator pays per call of Bicycle.fmu's Model Exchange (me_calls.py).
 *
 *   me_calls DIR GUID N ROLL_START_VR SPEED_START_VR FIRST_OUTPUT_VR
 *
 * Instantiates for Model Exchange, initializes (roll 0.1 rad, 5 m/s), enters Continuous-Time Mode,
 * then times N rounds of each: fmi2SetContinuousStates + fmi2GetDerivatives at states that change
 * every round (as an integrator's stages), fmi2GetEventIndicators, and fmi2GetReal of the 18 Real
 * outputs (value references FIRST_OUTPUT_VR on).  Prints the median over 5 batches of the time per round, in microseconds, as JSON.
 */
#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#include "host.h"

#define NX 10
#define NZ 3
#define LOAD(F) F##TYPE *F = (F##TYPE *)dlsym(lib, #F); if (!F) { fprintf(stderr, "no %s\n", #F); return 3; }

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    if (argc < 7) return 2;
    const char *dir = argv[1], *guid = argv[2];
    const long n = atol(argv[3]);
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/Bicycle.so", dir);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return 3;
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode) LOAD(fmi2SetReal)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2NewDiscreteStates) LOAD(fmi2EnterContinuousTimeMode)
    LOAD(fmi2GetContinuousStates) LOAD(fmi2SetContinuousStates) LOAD(fmi2GetDerivatives)
    LOAD(fmi2GetEventIndicators) LOAD(fmi2GetReal) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("me", fmi2ModelExchange, guid, uri, &callbacks, fmi2False, fmi2False);
    if (!c) return 3;
    const fmi2ValueReference start[2] = {(fmi2ValueReference)atol(argv[4]), (fmi2ValueReference)atol(argv[5])};
    const double values[2] = {0.1, 5.0};
    fmi2EventInfo info;
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi2EnterInitializationMode(c);
    fmi2SetReal(c, start, 2, values);
    if (fmi2ExitInitializationMode(c) != fmi2OK || fmi2NewDiscreteStates(c, &info) != fmi2OK ||
        fmi2EnterContinuousTimeMode(c) != fmi2OK)
        return 4;
    double x0[NX], x[NX], dx[NX], z[NZ], out[18], batches[3][5];
    fmi2ValueReference outputs[18];
    for (int i = 0; i < 18; i++) outputs[i] = (fmi2ValueReference)(atol(argv[6]) + i); /* x ... potentialEnergy */
    fmi2GetContinuousStates(c, x0, NX);
    for (int b = 0; b < 5; b++) {
        double t0 = now();
        for (long k = 0; k < n; k++) {
            memcpy(x, x0, sizeof x);
            x[3] += 1e-9 * (double)(k % 1000); /* new states every round: nothing answered from before */
            fmi2SetContinuousStates(c, x, NX);
            if (fmi2GetDerivatives(c, dx, NX) != fmi2OK) return 4;
        }
        double t1 = now();
        for (long k = 0; k < n; k++) {
            x[3] = x0[3] + 1e-9 * (double)(k % 1000);
            fmi2SetContinuousStates(c, x, NX);
            fmi2GetEventIndicators(c, z, NZ);
        }
        double t2 = now();
        for (long k = 0; k < n; k++) {
            x[3] = x0[3] + 1e-9 * (double)(k % 1000);
            fmi2SetContinuousStates(c, x, NX);
            fmi2GetReal(c, outputs, 18, out);
        }
        double t3 = now();
        batches[0][b] = (t1 - t0) / (double)n * 1e6;
        batches[1][b] = (t2 - t1) / (double)n * 1e6;
        batches[2][b] = (t3 - t2) / (double)n * 1e6;
    }
    for (int i = 0; i < 3; i++) qsort(batches[i], 5, sizeof(double), by_value);
    printf("{\"set_states_and_derivatives_us\": %.3f, \"set_states_and_indicators_us\": %.3f, "
           "\"set_states_and_outputs_us\": %.3f}\n", batches[0][2], batches[1][2], batches[2][2]);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
