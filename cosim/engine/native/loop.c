/*
 * loop.c - the master's communication steps in C (cosim/engine/native/__init__.py loads it with ctypes).
 *
 * What cosim.engine.master's Python loop does at each communication point, for every component, through the
 * FMUs' own fmi2 functions: fmi2SetReal of the connected inputs (and of the disturbances written with
 * them), fmi2DoStep, fmi2GetReal (and fmi2GetBoolean) of the outputs, then the row recorded; in the
 * same order, with the same arguments, so that the rows are the same bit for bit.  Gauss-Seidel (each
 * component takes the newest outputs of its sources) and Jacobi (every input from the outputs of the
 * previous communication point, all written before any component steps).
 *
 * The times are t_k = (s + k q) / scale, as the Python loop computes them (integers; the caller checks
 * that they fit in 53 bits, so that the conversion is exact and the division rounded once, as Python's
 * int / int is).  cl_steps returns to Python:
 *   CL_DONE     after max_steps steps (the caller stops a chunk before a disturbance switches),
 *   CL_SLICE    when `slice` seconds of wall time have passed (signals, progress),
 *   CL_DISCARD  when an fmi2DoStep returned fmi2Discard (a fall),
 *   CL_FAILED   when a call returned worse than fmi2Warning (which call, its status and the count of
 *               the component's log messages before it: the caller raises what the Python loop raises).
 * Every recorded row is in `rows` (width doubles each) and its time in `times`; `done` counts them.
 */
#define _POSIX_C_SOURCE 200809L
#include <stddef.h>
#include <stdint.h>
#include <time.h>

#define CL_VERSION 1

typedef int set_real_f(void *c, const unsigned *vr, size_t n, const double *value);
typedef int get_real_f(void *c, const unsigned *vr, size_t n, double *value);
typedef int get_boolean_f(void *c, const unsigned *vr, size_t n, int *value);
typedef int do_step_f(void *c, double t, double h, int no_set_state_prior);

enum { CL_DONE, CL_SLICE, CL_DISCARD, CL_FAILED };
enum { F_SET_REAL, F_DO_STEP, F_GET_REAL, F_GET_BOOLEAN };

typedef struct {
    set_real_f *set_real;
    do_step_f *do_step;
    get_real_f *get_real;
    get_boolean_f *get_boolean;
    void *instance;
    const int64_t *logged; /* the count of the component's log messages (the host's logger adds 1 each) */
    /* inputs: n_in value references; each from an output of a component (source >= 0, index = its
       output's position) or a disturbance (source = -1, index = its position among the disturbances) */
    int64_t n_in;
    const unsigned *in_vr;
    const int32_t *in_source;
    const int32_t *in_index;
    double *in_values; /* n_in */
    /* outputs: n_out values in the recorded order; the Reals and the Booleans at their positions */
    int64_t n_out;
    int64_t n_real;
    const unsigned *real_vr;
    const int32_t *real_at;
    double *real_values; /* n_real */
    int64_t n_bool;
    const unsigned *bool_vr;
    const int32_t *bool_at;
    int *bool_values; /* n_bool */
    double *values;   /* n_out: the latest outputs */
    double *stepped;  /* n_out: Jacobi, the outputs at t + h until every component has stepped */
} cl_component;

typedef struct {
    int64_t n;                  /* components, in the recorded (system's) order */
    cl_component *components;
    const int32_t *order;       /* the stepping order (components without direct feedthrough first) */
    int32_t jacobi;
    int32_t reserved;
    int64_t s, q, scale;        /* t_k = (s + k q) / scale */
    double h;
    int64_t n_dist;             /* the scenario's disturbances, recorded after the outputs */
    const double *dist_now;     /* their values from the first step of the call on */
    const double *dist_next;    /* and at the step `switch_at` (the row recorded at its time) */
    int64_t switch_at;
    int64_t width;              /* doubles per row: every output, then every disturbance */
    double *rows;
    double *times;
    /* what happened: rows recorded, and for CL_DISCARD / CL_FAILED the component, call, status */
    int64_t done;
    int32_t which;
    int32_t function;
    int32_t status;
    int32_t reserved2;
    int64_t since;              /* the component's log count before the call that failed */
} cl_run;

int cl_version(void) { return CL_VERSION; }
size_t cl_sizeof_component(void) { return sizeof(cl_component); }
size_t cl_sizeof_run(void) { return sizeof(cl_run); }

static double seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double time_at(const cl_run *r, int64_t k) { return (double)(r->s + k * r->q) / (double)r->scale; }

static int failed(cl_run *r, int32_t which, int32_t function, int status, int64_t since)
{
    r->which = which;
    r->function = function;
    r->status = status;
    r->since = since;
    return status == 2 && function == F_DO_STEP ? CL_DISCARD : CL_FAILED;
}

/* The inputs of `c` at this step, from `values` of the sources and the disturbances. */
static void gather(const cl_run *r, cl_component *c)
{
    for (int64_t i = 0; i < c->n_in; i++) {
        int32_t source = c->in_source[i], index = c->in_index[i];
        c->in_values[i] = source >= 0 ? r->components[source].values[index] : r->dist_now[index];
    }
}

/* fmi2SetReal of the gathered inputs (if any): 1 if it failed (r filled) */
static int write_inputs(cl_run *r, int32_t which, int *outcome)
{
    cl_component *c = &r->components[which];
    if (c->n_in == 0) return 0;
    int64_t since = *c->logged;
    int status = c->set_real(c->instance, c->in_vr, (size_t)c->n_in, c->in_values);
    if (status > 1) {
        *outcome = failed(r, which, F_SET_REAL, status, since);
        return 1;
    }
    return 0;
}

/* fmi2DoStep, then the outputs into `into`: 1 if a call did not complete (r filled) */
static int step_and_read(cl_run *r, int32_t which, double t, int64_t since, double *into, int *outcome)
{
    cl_component *c = &r->components[which];
    int status = c->do_step(c->instance, t, r->h, 1);
    if (status > 1) {
        *outcome = failed(r, which, F_DO_STEP, status, since);
        return 1;
    }
    status = c->get_real(c->instance, c->real_vr, (size_t)c->n_real, c->real_values);
    if (status > 1) {
        *outcome = failed(r, which, F_GET_REAL, status, since);
        return 1;
    }
    if (c->n_bool > 0) {
        status = c->get_boolean(c->instance, c->bool_vr, (size_t)c->n_bool, c->bool_values);
        if (status > 1) {
            *outcome = failed(r, which, F_GET_BOOLEAN, status, since);
            return 1;
        }
    }
    for (int64_t i = 0; i < c->n_real; i++) into[c->real_at[i]] = c->real_values[i];
    for (int64_t i = 0; i < c->n_bool; i++) into[c->bool_at[i]] = c->bool_values[i] ? 1.0 : 0.0;
    return 0;
}

static void record(cl_run *r, int64_t k_next)
{
    double *row = r->rows + r->done * r->width;
    int64_t j = 0;
    for (int64_t m = 0; m < r->n; m++) {
        const cl_component *c = &r->components[m];
        for (int64_t i = 0; i < c->n_out; i++) row[j++] = c->values[i];
    }
    const double *dist = k_next == r->switch_at ? r->dist_next : r->dist_now;
    for (int64_t i = 0; i < r->n_dist; i++) row[j++] = dist[i];
    r->times[r->done] = time_at(r, k_next);
    r->done++;
}

/* Steps k0, k0 + 1, ... (at most max_steps); see the top of the file. */
int cl_steps(cl_run *r, int64_t k0, int64_t max_steps, double slice)
{
    double until = seconds() + slice;
    int outcome = CL_DONE;
    r->done = 0;
    for (int64_t k = k0; k < k0 + max_steps; k++) {
        double t = time_at(r, k);
        if (r->jacobi) {
            for (int64_t m = 0; m < r->n; m++) { /* every input from the outputs at t */
                int32_t which = r->order[m];
                gather(r, &r->components[which]);
                if (write_inputs(r, which, &outcome)) return outcome;
            }
            for (int64_t m = 0; m < r->n; m++) {
                int32_t which = r->order[m];
                cl_component *c = &r->components[which];
                if (step_and_read(r, which, t, *c->logged, c->stepped, &outcome)) return outcome;
            }
            for (int64_t m = 0; m < r->n; m++) {
                cl_component *c = &r->components[m];
                for (int64_t i = 0; i < c->n_out; i++) c->values[i] = c->stepped[i];
            }
        } else {
            for (int64_t m = 0; m < r->n; m++) { /* each from the newest outputs of its sources */
                int32_t which = r->order[m];
                cl_component *c = &r->components[which];
                int64_t since = *c->logged;
                gather(r, c);
                if (write_inputs(r, which, &outcome)) return outcome;
                if (step_and_read(r, which, t, since, c->values, &outcome)) return outcome;
            }
        }
        record(r, k + 1);
        if (k + 1 < k0 + max_steps && seconds() >= until) return CL_SLICE;
    }
    return CL_DONE;
}
