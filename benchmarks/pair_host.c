/*
 * pair_host.c - the C floor of goal 3 (benchmarks/speed.py): a C host stepping two FMUs as the master
 * does, Gauss-Seidel, with the same calls per step (fmi2SetReal of the connected inputs, fmi2DoStep,
 * fmi2GetReal of every Real output and fmi2GetBoolean of every Boolean output, per FMU).
 *
 *   pair_host SPEC STEPS ROUNDS
 *
 * SPEC is a file that speed.py writes, one item a line:
 *   fmu DIR MODEL_IDENTIFIER GUID          (twice: the first FMU steps first)
 *   real INDEX VR VALUE                    a Real parameter of FMU INDEX (0 or 1)
 *   integer INDEX VR VALUE                 an Integer parameter
 *   out INDEX VR KIND                      an output of FMU INDEX (KIND r or b), in the recorded order
 *   in INDEX VR SOURCE_OUTPUT              an input of FMU INDEX, from that output of the other FMU
 *   h STEP Q SCALE                        the step, and t_k = k Q / SCALE as cosim.engine.master computes it
 * Each round instantiates (the first) or resets the two FMUs, initializes them as cosim.engine.master does
 * (the first FMU's outputs to the second's inputs, then all inputs again), makes STEPS communication
 * steps at t_k, and records every output into a buffer.  It prints the stepping time of each
 * round ("round SECONDS") and the last row ("last V V ..." at %.17g, to be compared with the master's).
 * It calls getppid() just before and after each round's steps: callgrind's --dump-before=getppid counts
 * the steps apart.
 * Exit status: 2 usage, 3 loading, 4 an FMI call failed.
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

#define MAX 128

typedef struct {
    void *lib;
    fmi2Component c;
    char dir[4096], id[256], guid[256];
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2ResetTYPE *reset;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetRealTYPE *get_real;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2DoStepTYPE *do_step;
    size_t n_real_par, n_int_par, n_out, n_real, n_bool, n_in;
    fmi2ValueReference real_par_vr[MAX], int_par_vr[MAX], real_vr[MAX], bool_vr[MAX], in_vr[MAX];
    double real_par[MAX];
    int int_par[MAX];
    int real_at[MAX], bool_at[MAX], in_from[MAX];
    double values[MAX], reals[MAX], inputs[MAX];
    int bools[MAX];
} fmu;

#define LOAD(f, name) do { *(void **)&(f) = dlsym(m->lib, name); if (!(f)) { fprintf(stderr, "no %s\n", name); \
    return 3; } } while (0)
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s returned %d\n", #call, (int)s_); return 4; } } while (0)

static int load(fmu *m)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", m->dir, m->id);
    m->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!m->lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 3;
    }
    LOAD(m->instantiate, "fmi2Instantiate");
    LOAD(m->free_instance, "fmi2FreeInstance");
    LOAD(m->reset, "fmi2Reset");
    LOAD(m->setup, "fmi2SetupExperiment");
    LOAD(m->enter, "fmi2EnterInitializationMode");
    LOAD(m->exit_init, "fmi2ExitInitializationMode");
    LOAD(m->set_real, "fmi2SetReal");
    LOAD(m->set_integer, "fmi2SetInteger");
    LOAD(m->get_real, "fmi2GetReal");
    LOAD(m->get_boolean, "fmi2GetBoolean");
    LOAD(m->do_step, "fmi2DoStep");
    return 0;
}

/* the inputs of `m` from the outputs of `other`, written */
static fmi2Status feed(fmu *m, const fmu *other)
{
    for (size_t i = 0; i < m->n_in; i++) m->inputs[i] = other->values[m->in_from[i]];
    return m->n_in ? m->set_real(m->c, m->in_vr, m->n_in, m->inputs) : fmi2OK;
}

static fmi2Status publish(fmu *m)
{
    fmi2Status s = m->get_real(m->c, m->real_vr, m->n_real, m->reals);
    if (s > fmi2Warning) return s;
    if (m->n_bool) {
        s = m->get_boolean(m->c, m->bool_vr, m->n_bool, m->bools);
        if (s > fmi2Warning) return s;
    }
    for (size_t i = 0; i < m->n_real; i++) m->values[m->real_at[i]] = m->reals[i];
    for (size_t i = 0; i < m->n_bool; i++) m->values[m->bool_at[i]] = m->bools[i] ? 1.0 : 0.0;
    return fmi2OK;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: pair_host SPEC STEPS ROUNDS\n");
        return 2;
    }
    static fmu fmus[2];
    long steps = atol(argv[2]), rounds = atol(argv[3]);
    double h = 0.0;
    long long q = 0, scale = 0;
    FILE *spec = fopen(argv[1], "r");
    if (!spec) return 2;
    char kind[16];
    int n_fmus = 0;
    while (fscanf(spec, "%15s", kind) == 1) {
        int i;
        unsigned vr;
        if (!strcmp(kind, "fmu")) {
            fmu *m = &fmus[n_fmus++];
            if (fscanf(spec, "%4095s %255s %255s", m->dir, m->id, m->guid) != 3) return 2;
        } else if (!strcmp(kind, "h")) {
            if (fscanf(spec, "%lf %lld %lld", &h, &q, &scale) != 3) return 2;
        } else if (fscanf(spec, "%d %u", &i, &vr) != 2 || i < 0 || i > 1) {
            return 2;
        } else {
            fmu *m = &fmus[i];
            if (!strcmp(kind, "real")) {
                m->real_par_vr[m->n_real_par] = vr;
                if (fscanf(spec, "%lf", &m->real_par[m->n_real_par++]) != 1) return 2;
            } else if (!strcmp(kind, "integer")) {
                m->int_par_vr[m->n_int_par] = vr;
                if (fscanf(spec, "%d", &m->int_par[m->n_int_par++]) != 1) return 2;
            } else if (!strcmp(kind, "out")) {
                char type[4];
                if (fscanf(spec, "%3s", type) != 1) return 2;
                if (type[0] == 'b') {
                    m->bool_vr[m->n_bool] = vr;
                    m->bool_at[m->n_bool++] = (int)m->n_out++;
                } else {
                    m->real_vr[m->n_real] = vr;
                    m->real_at[m->n_real++] = (int)m->n_out++;
                }
            } else if (!strcmp(kind, "in")) {
                m->in_vr[m->n_in] = vr;
                if (fscanf(spec, "%d", &m->in_from[m->n_in++]) != 1) return 2;
            } else {
                return 2;
            }
        }
    }
    fclose(spec);
    if (n_fmus != 2 || h <= 0.0 || steps < 1 || q < 1 || scale < 1) return 2;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    for (int i = 0; i < 2; i++) {
        int s = load(&fmus[i]);
        if (s) return s;
    }
    size_t width = fmus[0].n_out + fmus[1].n_out;
    double *rows = malloc(sizeof(double) * width * (size_t)steps);
    for (long round = 0; round < rounds; round++) {
        for (int i = 0; i < 2; i++) {
            fmu *m = &fmus[i];
            char uri[4200];
            snprintf(uri, sizeof uri, "file://%s/resources", m->dir);
            if (round == 0) {
                m->c = m->instantiate(i ? "rider" : "bicycle", fmi2CoSimulation, m->guid, uri, &callbacks, fmi2False,
                                      fmi2False);
                if (!m->c) return 4;
            } else {
                CHECK(m->reset(m->c));
            }
            CHECK(m->setup(m->c, fmi2False, 0.0, 0.0, fmi2True, (double)steps * h));
            CHECK(m->enter(m->c));
            if (m->n_real_par) CHECK(m->set_real(m->c, m->real_par_vr, m->n_real_par, m->real_par));
            if (m->n_int_par) CHECK(m->set_integer(m->c, m->int_par_vr, m->n_int_par, m->int_par));
            memset(m->values, 0, sizeof m->values);
        }
        for (int i = 0; i < 2; i++) { /* in feedthrough order: the first FMU has none */
            CHECK(feed(&fmus[i], &fmus[1 - i]));
            CHECK(fmus[i].exit_init(fmus[i].c));
            CHECK(publish(&fmus[i]));
        }
        for (int i = 0; i < 2; i++) CHECK(feed(&fmus[i], &fmus[1 - i]));
        for (int i = 0; i < 2; i++) CHECK(publish(&fmus[i]));
        double start = now();
        (void)getppid(); /* a mark for callgrind's --dump-before=getppid: the steps counted apart */
        for (long k = 0; k < steps; k++) {
            double t = (double)(k * q) / (double)scale;
            for (int i = 0; i < 2; i++) {
                fmu *m = &fmus[i];
                CHECK(feed(m, &fmus[1 - i]));
                CHECK(m->do_step(m->c, t, h, fmi2True));
                CHECK(publish(m));
            }
            double *row = rows + (size_t)k * width;
            memcpy(row, fmus[0].values, sizeof(double) * fmus[0].n_out);
            memcpy(row + fmus[0].n_out, fmus[1].values, sizeof(double) * fmus[1].n_out);
        }
        (void)getppid();
        printf("round %.9f\n", now() - start);
    }
    printf("last");
    for (size_t j = 0; j < width; j++) printf(" %.17g", rows[(size_t)(steps - 1) * width + j]);
    printf("\n");
    free(rows);
    for (int i = 0; i < 2; i++) fmus[i].free_instance(fmus[i].c);
    return 0;
}
