/*
 * threads_host.c - N threads of a C host make the first instances of an FMU at once (for the tests).
 *
 *   threads_host DIR MODEL_IDENTIFIER GUID N
 *
 * DIR is the extracted FMU.  It loads the binary; N threads wait at a barrier, then each
 * instantiates, initializes, takes 10 steps of 10 ms and frees its instance, as the first
 * instantiations in the process (hosts such as multi-threaded FMU containers and libcosim
 * instantiate in threads).  Prints "ok K of N"; exit status 0 if every thread got through, 1 if one
 * did not (the FMU's messages on stderr), 2 usage, 3 loading.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    if (status == fmi2OK) return;
    char text[8192];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "", (int)status, category ? category : "", text);
}

static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    const char *guid;
    char uri[4200];
    pthread_barrier_t start;
} fmu;

static void *run(void *arg)
{
    char name[32];
    snprintf(name, sizeof name, "thread%ld", (long)(size_t)arg);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    pthread_barrier_wait(&fmu.start);
    fmi2Component c = fmu.instantiate(name, fmi2CoSimulation, fmu.guid, fmu.uri, &callbacks, fmi2False, fmi2False);
    if (!c) return (void *)1;
    int ok = fmu.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) <= fmi2Warning && fmu.enter(c) <= fmi2Warning &&
             fmu.exit_init(c) <= fmi2Warning;
    for (int k = 0; ok && k < 10; k++) ok = fmu.step(c, 0.01 * k, 0.01, fmi2True) <= fmi2Warning;
    fmu.free_instance(c);
    return ok ? NULL : (void *)1;
}

#define LOAD(F, NAME) *(void **)&fmu.F = dlsym(lib, NAME); if (!fmu.F) { fprintf(stderr, "no %s\n", NAME); return 3; }

int main(int argc, char **argv)
{
    if (argc != 5) {
        fprintf(stderr, "usage: threads_host DIR MODEL_IDENTIFIER GUID N\n");
        return 2;
    }
    int n = atoi(argv[4]);
    if (n < 1 || n > 64) return 2;
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(fmu.uri, sizeof fmu.uri, "file://%s/resources", argv[1]);
    fmu.guid = argv[3];
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 3;
    }
    LOAD(instantiate, "fmi2Instantiate") LOAD(free_instance, "fmi2FreeInstance") LOAD(setup, "fmi2SetupExperiment")
    LOAD(enter, "fmi2EnterInitializationMode") LOAD(exit_init, "fmi2ExitInitializationMode") LOAD(step, "fmi2DoStep")
    pthread_barrier_init(&fmu.start, NULL, (unsigned)n);
    pthread_t threads[64];
    for (long i = 0; i < n; i++) pthread_create(&threads[i], NULL, run, (void *)(size_t)i);
    int good = 0;
    for (int i = 0; i < n; i++) {
        void *failed = NULL;
        pthread_join(threads[i], &failed);
        good += failed == NULL;
    }
    printf("ok %d of %d\n", good, n);
    return good == n ? 0 : 1;
}
