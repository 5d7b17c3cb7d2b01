/*
 * fmi_host.c - a minimal FMI 2.0 co-simulation host in C, for the tests: a process with no Python.
 *
 *   fmi_host DIR MODEL_IDENTIFIER GUID STOP STEP OUT_VRS [START_VALUES]
 *
 * DIR is the extracted FMU (its resources are passed as a percent-encoded file: URI), OUT_VRS a
 * comma-separated list of Real value references to print, START_VALUES "vr=value,..." Reals set in
 * Initialization Mode.  It loads the binary, instantiates, initializes, steps to STOP printing one
 * CSV row per communication point (time first, %.17g), frees, instantiates and initializes again,
 * frees, unloads the binary and exits 0.  Messages the FMU logs go to stderr (all of them, loggingOn
 * true, where FMI_HOST_LOGGING is set).  Where FMI_HOST_RETRY is set, a NULL from fmi2Instantiate is
 * followed by a second try after unloading and loading the binary again, its time on stderr
 * ("second try: NULL after S s").  Exit status: 2 usage, 3 loading, 4 an FMI call failed.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "", (int)status, category ? category : "", text);
}

/* file:// URI of `path` (RFC 8089/3986): every byte but unreserved ones and '/' percent-encoded */
static void file_uri(const char *path, char *uri, size_t size)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t j = (size_t)snprintf(uri, size, "file://");
    for (const unsigned char *p = (const unsigned char *)path; *p && j + 4 < size; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~/", *p)) {
            uri[j++] = (char)*p;
        } else {
            uri[j++] = '%';
            uri[j++] = hex[*p >> 4];
            uri[j++] = hex[*p & 15];
        }
    }
    uri[j] = '\0';
}

#define LOAD(F) F##TYPE *F = (F##TYPE *)dlsym(lib, #F); if (!F) { fprintf(stderr, "no %s\n", #F); return 3; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s returned %d\n", #call, (int)s_); return 4; } } while (0)

static size_t parse_vrs(const char *text, fmi2ValueReference *vrs, size_t max)
{
    size_t n = 0;
    char *copy = strdup(text), *save = NULL;
    for (char *p = strtok_r(copy, ",", &save); p && n < max; p = strtok_r(NULL, ",", &save)) {
        vrs[n++] = (fmi2ValueReference)strtoul(p, NULL, 10);
    }
    free(copy);
    return n;
}

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: fmi_host DIR MODEL_IDENTIFIER GUID STOP STEP OUT_VRS [vr=value,...]\n");
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    const double stop = atof(argv[4]), step = atof(argv[5]);
    fmi2ValueReference out[256], start_vr[256];
    double start_value[256];
    size_t n_out = parse_vrs(argv[6], out, 256), n_start = 0;
    if (argc > 7) {
        char *copy = strdup(argv[7]), *save = NULL;
        for (char *p = strtok_r(copy, ",", &save); p && n_start < 256; p = strtok_r(NULL, ",", &save)) {
            char *eq = strchr(p, '=');
            if (!eq) return 2;
            start_vr[n_start] = (fmi2ValueReference)strtoul(p, NULL, 10);
            start_value[n_start++] = atof(eq + 1);
        }
        free(copy);
    }
    char path[4096], uri[13000], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "%s/resources", dir);
    file_uri(resources, uri, sizeof uri);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        return 3;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2Terminate) LOAD(fmi2DoStep) LOAD(fmi2GetReal) LOAD(fmi2SetReal)
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    for (int round = 0; round < 2; round++) {
        const char *logging = getenv("FMI_HOST_LOGGING");
        fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, guid, uri, &callbacks, fmi2False,
                                          logging && *logging ? fmi2True : fmi2False);
        if (!c) {
            fprintf(stderr, "fmi2Instantiate returned NULL\n");
            if (getenv("FMI_HOST_RETRY")) {
                dlclose(lib);
                lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
                fmi2InstantiateTYPE *again = lib ? (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate") : NULL;
                struct timespec t0, t1;
                clock_gettime(CLOCK_MONOTONIC, &t0);
                c = again ? again("host", fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False) : NULL;
                clock_gettime(CLOCK_MONOTONIC, &t1);
                fprintf(stderr, "second try: %s after %.3f s\n", c ? "an instance" : "NULL",
                        (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
            }
            return 3;
        }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop));
        CHECK(fmi2EnterInitializationMode(c));
        if (n_start) CHECK(fmi2SetReal(c, start_vr, n_start, start_value));
        CHECK(fmi2ExitInitializationMode(c));
        if (round == 0) {
            long n = (long)(stop / step + 0.5);
            double values[256];
            for (long k = 0; k <= n; k++) {
                if (k > 0) CHECK(fmi2DoStep(c, (double)(k - 1) * step, step, fmi2True));
                CHECK(fmi2GetReal(c, out, n_out, values));
                printf("%.17g", (double)k * step);
                for (size_t i = 0; i < n_out; i++) printf(",%.17g", values[i]);
                printf("\n");
            }
        }
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    return 0;
}
