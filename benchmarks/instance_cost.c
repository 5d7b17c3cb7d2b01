/*
 * instance_cost.c - what an FMU instance costs a C host before its first step (benchmarks/instance_cost.py).
 *
 *   instance_cost DIR MODEL_IDENTIFIER GUID LATER
 *
 * DIR is the extracted FMU.  Prints, one "key value" a line: the host's resident memory before
 * the FMU's binary is loaded; the time and memory of the first instance (dlopen, fmi2Instantiate,
 * fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode: ready for its
 * first step); then LATER further instances made and freed one after another (the same calls,
 * then fmi2FreeInstance): their median time and the memory after them.  Exit status: 2 usage,
 * 3 loading, 4 an FMI call failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "host.h"

/* resident set size [MiB], from /proc/self/statm */
static double resident(void)
{
    long pages = 0, rss = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f) {
        if (fscanf(f, "%ld %ld", &pages, &rss) != 2) rss = 0;
        fclose(f);
    }
    return (double)rss * (double)sysconf(_SC_PAGESIZE) / (1024.0 * 1024.0);
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define LOAD(F) F##TYPE *F = (F##TYPE *)dlsym(lib, #F); if (!F) { fprintf(stderr, "no %s\n", #F); return 3; }
#define CHECK(call) do { if ((call) > fmi2Warning) { fprintf(stderr, "%s failed\n", #call); return 4; } } while (0)

int main(int argc, char **argv)
{
    if (argc != 5) {
        fprintf(stderr, "usage: instance_cost DIR MODEL_IDENTIFIER GUID LATER\n");
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    int later = atoi(argv[4]);
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    double before = resident(), t0 = now();
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 3;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode)
    double first_time = 0.0, first_memory = 0.0;
    double *times = calloc((size_t)(later > 0 ? later : 1), sizeof *times);
    for (int k = 0; k <= later; k++) {
        double start = k == 0 ? t0 : now();
        fmi2Component c = fmi2Instantiate(k == 0 ? "first" : "later", fmi2CoSimulation, guid, uri, &callbacks,
                                          fmi2False, fmi2False);
        if (!c) {
            fprintf(stderr, "fmi2Instantiate returned NULL\n");
            return 4;
        }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmi2EnterInitializationMode(c));
        CHECK(fmi2ExitInitializationMode(c));
        double spent = now() - start;
        if (k == 0) {
            first_time = spent;
            first_memory = resident();
        } else {
            times[k - 1] = spent;
        }
        fmi2FreeInstance(c);
    }
    qsort(times, (size_t)later, sizeof *times, by_value);
    printf("host_rss_mib %.3f\n", before);
    printf("first_instance_s %.6f\n", first_time);
    printf("first_instance_rss_mib %.3f\n", first_memory - before);
    printf("later_instances %d\n", later);
    printf("later_instance_median_s %.6f\n", later > 0 ? times[later / 2] : 0.0);
    printf("rss_after_later_mib %.3f\n", resident() - before);
    free(times);
    return 0;
}
