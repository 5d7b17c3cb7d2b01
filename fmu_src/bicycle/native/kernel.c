/*
 * kernel.c - the native kernel of the bicycle package; see kernel.h.
 *
 * Every function mirrors a Python one (named in its comment) in the order of
 * its floating-point operations, so that both paths agree to rounding
 * (built with -ffp-contract=off: no fused multiply-adds).
 */
#include "kernel.h"

#include <math.h>
#include <string.h>

#define PITCH_TOL 1e-15
#define PITCH_RESIDUAL 1e-14 /* eom._PITCH_RESIDUAL [m] */
#define PITCH_MAX_ITER 50
#define PITCH_STALL 1e-10 /* eom._PITCH_STALL */
#define STEER_LIMIT (0.5 * 3.14159265358979323846)
#define SAFETY 0.9
#define FAC_MIN 0.2
#define FAC_MAX 5.0
#define EVENT_TOL 1e-9
#define BASE_STEPS 500.0         /* integrator._BASE_STEPS */
#define STEPS_PER_SECOND 20000.0 /* integrator._STEPS_PER_SECOND */
#define MAX_STEPS 20000.0        /* integrator._MAX_STEPS */
#define SINGULARITY_LIMIT 0.02   /* simulator.SINGULARITY_LIMIT */

int bk_version(void) { return 6; }

size_t bk_sizeof_solver(void) { return sizeof(bk_solver); }

/* integrator.step_budget */
double bk_step_budget(double interval) { return fmin(BASE_STEPS + STEPS_PER_SECOND * interval, MAX_STEPS); }

static double constraint_det(bk_model *m, double roll, double pitch, double steer);

void bk_model_init(bk_model *m, const double *p)
{
    memset(m, 0, sizeof *m);
    whipple_constants(p, m->k);
    m->rR = p[4];
    double pitch;
    m->det_upright = bk_pitch(m, 0.0, 0.0, 0.0, &pitch) == BK_OK ? constraint_det(m, 0.0, pitch, 0.0) : NAN;
}

/* eom.Whipple.pitch */
int bk_pitch(const bk_model *m, double roll, double steer, double guess, double *pitch)
{
    double h[2];
    for (int attempt = 0; attempt < 2; attempt++) {
        double start = attempt == 0 ? guess : 0.0;
        double mu = start, previous = INFINITY;
        for (int i = 0; i < PITCH_MAX_ITER; i++) {
            whipple_holonomic(roll, mu, steer, m->k, h);
            if (h[1] == 0.0) break;
            if (fabs(h[0]) <= PITCH_RESIDUAL) { /* on the ground to rounding: one last step */
                *pitch = mu - h[0] / h[1];
                return BK_OK;
            }
            double step = h[0] / h[1];
            mu -= step;
            if (fabs(step) <= PITCH_TOL * (1.0 + fabs(mu))) {
                whipple_holonomic(roll, mu, steer, m->k, h);
                *pitch = mu - h[0] / h[1];
                return BK_OK;
            }
            if (fabs(step) <= PITCH_STALL * (1.0 + fabs(mu)) && fabs(step) > 0.5 * previous) {
                *pitch = mu; /* stalled at the rounding level */
                return BK_OK;
            }
            previous = fabs(step);
        }
        if (start == 0.0) break;
    }
    return BK_PITCH;
}

/* eom._inverse3 */
static int inverse3(double a00, double a01, double a02, double a10, double a11, double a12, double a20,
                    double a21, double a22, double *r)
{
    double c00 = a11 * a22 - a12 * a21;
    double c01 = a12 * a20 - a10 * a22;
    double c02 = a10 * a21 - a11 * a20;
    double det = a00 * c00 + a01 * c01 + a02 * c02;
    if (det == 0.0) return BK_SINGULAR;
    double s = 1.0 / det;
    r[0] = c00 * s;
    r[1] = (a02 * a21 - a01 * a22) * s;
    r[2] = (a01 * a12 - a02 * a11) * s;
    r[3] = c01 * s;
    r[4] = (a00 * a22 - a02 * a20) * s;
    r[5] = (a02 * a10 - a00 * a12) * s;
    r[6] = c02 * s;
    r[7] = (a01 * a20 - a00 * a21) * s;
    r[8] = (a00 * a11 - a01 * a10) * s;
    return BK_OK;
}

/* eom._det3 */
static double det3(double a00, double a01, double a02, double a10, double a11, double a12, double a20,
                   double a21, double a22)
{
    double c00 = a11 * a22 - a12 * a21;
    double c01 = a12 * a20 - a10 * a22;
    double c02 = a10 * a21 - a11 * a20;
    return a00 * c00 + a01 * c01 + a02 * c02;
}

/* bk_pitch(m, roll, steer, 0.0, pitch), answered from the model's memo at the same roll and steer */
static int pitch_from_zero(bk_model *m, double roll, double steer, double *pitch)
{
    const double at[2] = {roll, steer};
    if (m->pitch_known && memcmp(at, m->pitch_at, sizeof at) == 0) {
        *pitch = m->pitch;
        return BK_OK;
    }
    int status = bk_pitch(m, roll, steer, 0.0, pitch);
    if (status) return status;
    memcpy(m->pitch_at, at, sizeof at);
    m->pitch = *pitch;
    m->pitch_known = 1;
    return BK_OK;
}

/* whipple_constraint(roll, pitch, steer), answered from the model's memo at the same arguments */
static const double *constraint_rows(bk_model *m, double roll, double pitch, double steer)
{
    const double at[3] = {roll, pitch, steer};
    if (!m->constraint_known || memcmp(at, m->constraint_at, sizeof at) != 0) {
        whipple_constraint(roll, pitch, steer, m->k, m->constraint);
        memcpy(m->constraint_at, at, sizeof at);
        m->constraint_known = 1;
    }
    return m->constraint;
}

/* eom.Whipple.constraint_det: det A_d, the dependent-speed block of the constraints */
static double constraint_det(bk_model *m, double roll, double pitch, double steer)
{
    const double *a = constraint_rows(m, roll, pitch, steer);
    return det3(a[3], a[4], a[5], a[9], a[10], a[11], a[15], a[16], a[17]);
}

/* eom.Whipple.singularity_measure: det A_d / det A_d upright, pitch solved */
int bk_singularity_measure(bk_model *m, double roll, double steer, double *measure)
{
    double pitch;
    int status = pitch_from_zero(m, roll, steer, &pitch);
    if (status) return status;
    *measure = constraint_det(m, roll, pitch, steer) / m->det_upright;
    return BK_OK;
}

/* eom.Whipple._speed_map: inv = A_d^-1, c = -A_d^-1 A_i */
static int speed_map(bk_model *m, double roll, double pitch, double steer, double *inv, double *c)
{
    const double *a = constraint_rows(m, roll, pitch, steer);
    const double *ra = a, *rb = a + 6, *rc = a + 12;
    int status = inverse3(ra[3], ra[4], ra[5], rb[3], rb[4], rb[5], rc[3], rc[4], rc[5], inv);
    if (status) return status;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            c[3 * i + j] = -(inv[3 * i] * ra[j] + inv[3 * i + 1] * rb[j] + inv[3 * i + 2] * rc[j]);
        }
    }
    return BK_OK;
}

/* eom.Whipple.accelerations */
int bk_accelerations(bk_model *m, double roll, double pitch, double steer, double u_roll, double u_steer,
                     double u_rear, const double *inputs, double *u, double *du)
{
    double inv[9], c[9], g[30], n[9];
    int status = speed_map(m, roll, pitch, steer, inv, c);
    if (status) return status;
    const double c00 = c[0], c01 = c[1], c02 = c[2], c10 = c[3], c11 = c[4], c12 = c[5], c20 = c[6],
                 c21 = c[7], c22 = c[8];
    const double v0 = c00 * u_roll + c01 * u_steer + c02 * u_rear;
    const double v1 = c10 * u_roll + c11 * u_steer + c12 * u_rear;
    const double v2 = c20 * u_roll + c21 * u_steer + c22 * u_rear;
    whipple_dynamics(roll, pitch, steer, u_roll, u_steer, u_rear, v0, v1, v2, inputs[0], inputs[1], inputs[2],
                     inputs[3], m->k, g);
    const double e0 = g[0], e1 = g[1], e2 = g[2];
    const double m00 = g[3], m01 = g[4], m02 = g[5], m03 = g[6], m04 = g[7], m05 = g[8], m11 = g[9],
                 m12 = g[10], m13 = g[11], m14 = g[12], m15 = g[13], m22 = g[14], m23 = g[15], m24 = g[16],
                 m25 = g[17], m33 = g[18], m34 = g[19], m35 = g[20], m44 = g[21], m45 = g[22], m55 = g[23];
    const double f0 = g[24], f1 = g[25], f2 = g[26], f3 = g[27], f4 = g[28], f5 = g[29];
    const double i00 = inv[0], i01 = inv[1], i02 = inv[2], i10 = inv[3], i11 = inv[4], i12 = inv[5],
                 i20 = inv[6], i21 = inv[7], i22 = inv[8];
    /* b = -A_d^-1 (A' u) */
    const double b0 = -(i00 * e0 + i01 * e1 + i02 * e2);
    const double b1 = -(i10 * e0 + i11 * e1 + i12 * e2);
    const double b2 = -(i20 * e0 + i21 * e1 + i22 * e2);
    /* P = M_dd C, Q = M_id C */
    const double p00 = m33 * c00 + m34 * c10 + m35 * c20;
    const double p01 = m33 * c01 + m34 * c11 + m35 * c21;
    const double p02 = m33 * c02 + m34 * c12 + m35 * c22;
    const double p10 = m34 * c00 + m44 * c10 + m45 * c20;
    const double p11 = m34 * c01 + m44 * c11 + m45 * c21;
    const double p12 = m34 * c02 + m44 * c12 + m45 * c22;
    const double p20 = m35 * c00 + m45 * c10 + m55 * c20;
    const double p21 = m35 * c01 + m45 * c11 + m55 * c21;
    const double p22 = m35 * c02 + m45 * c12 + m55 * c22;
    const double q00 = m03 * c00 + m04 * c10 + m05 * c20;
    const double q01 = m03 * c01 + m04 * c11 + m05 * c21;
    const double q02 = m03 * c02 + m04 * c12 + m05 * c22;
    const double q10 = m13 * c00 + m14 * c10 + m15 * c20;
    const double q11 = m13 * c01 + m14 * c11 + m15 * c21;
    const double q12 = m13 * c02 + m14 * c12 + m15 * c22;
    const double q20 = m23 * c00 + m24 * c10 + m25 * c20;
    const double q21 = m23 * c01 + m24 * c11 + m25 * c21;
    const double q22 = m23 * c02 + m24 * c12 + m25 * c22;
    /* reduced mass matrix M_ii + Q + Q^T + C^T P */
    const double r00 = m00 + 2.0 * q00 + c00 * p00 + c10 * p10 + c20 * p20;
    const double r01 = m01 + q01 + q10 + c00 * p01 + c10 * p11 + c20 * p21;
    const double r02 = m02 + q02 + q20 + c00 * p02 + c10 * p12 + c20 * p22;
    const double r11 = m11 + 2.0 * q11 + c01 * p01 + c11 * p11 + c21 * p21;
    const double r12 = m12 + q12 + q21 + c01 * p02 + c11 * p12 + c21 * p22;
    const double r22 = m22 + 2.0 * q22 + c02 * p02 + c12 * p12 + c22 * p22;
    /* reduced forcing F_i + C^T F_d - (M_id + C^T M_dd) b */
    const double g0 = f3 - (m33 * b0 + m34 * b1 + m35 * b2);
    const double g1 = f4 - (m34 * b0 + m44 * b1 + m45 * b2);
    const double g2 = f5 - (m35 * b0 + m45 * b1 + m55 * b2);
    const double h0 = f0 - (m03 * b0 + m04 * b1 + m05 * b2) + c00 * g0 + c10 * g1 + c20 * g2;
    const double h1 = f1 - (m13 * b0 + m14 * b1 + m15 * b2) + c01 * g0 + c11 * g1 + c21 * g2;
    const double h2 = f2 - (m23 * b0 + m24 * b1 + m25 * b2) + c02 * g0 + c12 * g1 + c22 * g2;
    status = inverse3(r00, r01, r02, r01, r11, r12, r02, r12, r22, n);
    if (status) return status;
    const double d0 = n[0] * h0 + n[1] * h1 + n[2] * h2;
    const double d1 = n[3] * h0 + n[4] * h1 + n[5] * h2;
    const double d2 = n[6] * h0 + n[7] * h1 + n[8] * h2;
    u[0] = u_roll; u[1] = u_steer; u[2] = u_rear; u[3] = v0; u[4] = v1; u[5] = v2;
    du[0] = d0; du[1] = d1; du[2] = d2;
    du[3] = c00 * d0 + c01 * d1 + c02 * d2 + b0;
    du[4] = c10 * d0 + c11 * d1 + c12 * d2 + b1;
    du[5] = c20 * d0 + c21 * d1 + c22 * d2 + b2;
    return BK_OK;
}

/* model.reduced_rhs, with `inputs` held */
static int rhs(bk_model *m, const double *y, const double *inputs, double *dy)
{
    double pitch, u[6], du[6];
    m->n_rhs++;
    int status = pitch_from_zero(m, y[3], y[4], &pitch);
    if (status) return status;
    status = bk_accelerations(m, y[3], pitch, y[4], y[7], y[8], y[9], inputs, u, du);
    if (status) return status;
    const double v = m->rR * (u[2] + u[4]);
    dy[0] = v * cos(y[2]);
    dy[1] = v * sin(y[2]);
    dy[2] = u[3];
    dy[3] = u[0];
    dy[4] = u[1];
    dy[5] = u[2];
    dy[6] = u[5];
    dy[7] = du[0];
    dy[8] = du[1];
    dy[9] = du[2];
    return BK_OK;
}

/* model.reduced_rhs */
int bk_rhs(bk_model *m, const double *y, double *dy) { return rhs(m, y, m->inputs, dy); }

/* -- integrator.DormandPrince --------------------------------------------------------------- */

/* the nodes c are not needed: the equations are autonomous */
static const double A[7][6] = {
    {0},
    {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
static const double E[7] = {71.0 / 57600, 0.0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525,
                            -1.0 / 40};

static double square(double x) { return x * x; }

static int all_finite(const double *v)
{
    for (int i = 0; i < BK_N; i++) {
        if (!isfinite(v[i])) return 0;
    }
    return 1;
}

/* _stages: k[0] = f; y_new and k[6] = f(y_new) */
static int stages(bk_model *m, double t, const double *y, const double *f, double h, double k[7][BK_N],
                  double *y_new)
{
    (void)t; /* the equations are autonomous */
    memcpy(k[0], f, sizeof k[0]);
    double yi[BK_N];
    for (int i = 1; i < 7; i++) {
        memcpy(yi, y, sizeof yi);
        for (int j = 0; j < i; j++) {
            const double aij = A[i][j];
            if (aij != 0.0) {
                const double ha = h * aij;
                for (int n = 0; n < BK_N; n++) yi[n] += ha * k[j][n];
            }
        }
        int status = bk_rhs(m, yi, k[i]);
        if (status) return status;
    }
    memcpy(y_new, yi, sizeof yi);
    return BK_OK;
}

/* _error and _norm */
static double error_norm(const bk_solver *s, double h, double k[7][BK_N], const double *y0, const double *y1)
{
    double e[BK_N] = {0};
    for (int j = 0; j < 7; j++) {
        if (E[j] != 0.0) {
            for (int n = 0; n < BK_N; n++) e[n] += h * E[j] * k[j][n];
        }
    }
    double sum = 0.0;
    for (int n = 0; n < BK_N; n++) {
        const double sc = s->atol + s->rtol * fmax(fabs(y0[n]), fabs(y1[n]));
        const double q = e[n] / sc;
        sum += q * q;
    }
    return sqrt(sum / BK_N);
}

/* _initial_step */
static int initial_step(bk_solver *s, double *h_out)
{
    const double *y0 = s->y, *f0 = s->f;
    double a = 0.0, b = 0.0;
    for (int n = 0; n < BK_N; n++) a += square(y0[n] / (s->atol + s->rtol * fabs(y0[n])));
    for (int n = 0; n < BK_N; n++) b += square(f0[n] / (s->atol + s->rtol * fabs(y0[n])));
    const double d0 = sqrt(a / BK_N), d1 = sqrt(b / BK_N);
    const double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    double y1[BK_N], f1[BK_N];
    for (int n = 0; n < BK_N; n++) y1[n] = y0[n] + h0 * f0[n];
    int status = bk_rhs(&s->model, y1, f1);
    if (status) return status;
    double c = 0.0;
    for (int n = 0; n < BK_N; n++) c += square((f1[n] - f0[n]) / (s->atol + s->rtol * fabs(y0[n])));
    const double d2 = sqrt(c / BK_N) / h0;
    const double dmax = fmax(d1, d2);
    const double h1 = dmax <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / dmax, 0.2);
    *h_out = fmin(100.0 * h0, h1);
    return BK_OK;
}

int bk_solver_init(bk_solver *s, const double *p, double t0, const double *y0, double rtol, double atol,
                   double roll_limit, const double *inputs)
{
    memset(s, 0, sizeof *s);
    bk_model_init(&s->model, p);
    memcpy(s->model.inputs, inputs, sizeof s->model.inputs);
    s->rtol = rtol;
    s->atol = atol;
    s->roll_limit = roll_limit;
    s->t = t0;
    memcpy(s->y, y0, sizeof s->y);
    int status = bk_rhs(&s->model, s->y, s->f);
    if (status) return status;
    if (!all_finite(s->f)) return BK_NONFINITE;
    return initial_step(s, &s->h);
}

/* simulator.Simulator._set_inputs: new inputs, new derivative at the current state */
int bk_set_inputs(bk_solver *s, const double *inputs)
{
    if (memcmp(inputs, s->model.inputs, sizeof s->model.inputs) == 0) return BK_OK;
    memcpy(s->model.inputs, inputs, sizeof s->model.inputs);
    return bk_rhs(&s->model, s->y, s->f);
}

/* step(t_limit); *landed: the step ended on t_limit */
static int step(bk_solver *s, double t_limit, int *landed)
{
    double k[7][BK_N], y_new[BK_N];
    const double t = s->t;
    double h_proposal = s->h;
    for (;;) {
        const double remaining = t_limit - t;
        const int clipped = h_proposal >= remaining * (1.0 - 1e-12);
        const double h = clipped ? remaining : h_proposal;
        if (h <= 1e-14 * fmax(1.0, fabs(t))) {
            s->fail_t = t;
            return BK_STEP;
        }
        int status = stages(&s->model, t, s->y, s->f, h, k, y_new);
        if (status == BK_PITCH || status == BK_SINGULAR) { /* a stage left the configurations: smaller */
            h_proposal = h * FAC_MIN;
            s->n_rejected++;
            continue;
        }
        if (status) {
            s->fail_t = t;
            return status;
        }
        const double err = error_norm(s, h, k, s->y, y_new);
        if (!isfinite(err) || !all_finite(k[6])) {
            h_proposal = h * FAC_MIN;
            s->n_rejected++;
            continue;
        }
        if (err <= 1.0) {
            const double fac = err == 0.0 ? FAC_MAX : fmin(FAC_MAX, fmax(FAC_MIN, SAFETY * pow(err, -0.2)));
            double h_next = h * fac;
            if (clipped) h_next = fmax(h_next, h_proposal);
            s->t = clipped ? t_limit : t + h;
            memcpy(s->y, y_new, sizeof s->y);
            memcpy(s->f, k[6], sizeof s->f);
            s->h = h_next;
            s->n_steps++;
            *landed = clipped;
            return BK_OK;
        }
        s->n_rejected++;
        h_proposal = h * fmin(1.0, fmax(FAC_MIN, SAFETY * pow(err, -0.2)));
    }
}

/* simulator.Simulator._event */
static double event(bk_solver *s, const double *y)
{
    const double g = fmin(s->roll_limit - fabs(y[3]), STEER_LIMIT - fabs(y[4]));
    double measure;
    if (bk_singularity_measure(&s->model, y[3], y[4], &measure) != BK_OK || !isfinite(measure)) return g;
    return fmin(g, measure - SINGULARITY_LIMIT);
}

/* The fall events of `event` one by one, for an integrator of the host's: each is zero at its fall and
   positive before it.  Where no pitch puts the front wheel on the ground (beyond the fold, where
   det A_d vanishes too), the third is that of det A_d = 0. */
static void indicators(bk_solver *s, const double *y, double *z)
{
    double measure;
    z[0] = s->roll_limit - fabs(y[3]);
    z[1] = STEER_LIMIT - fabs(y[4]);
    int status = bk_singularity_measure(&s->model, y[3], y[4], &measure);
    z[2] = (status == BK_OK && isfinite(measure) ? measure : 0.0) - SINGULARITY_LIMIT;
}

int bk_equations(void *solver, const double *inputs, const double *y, double *dy, double *z, double *out)
{
    bk_solver *s = solver;
    if (z) indicators(s, y, z);
    int status = dy ? rhs(&s->model, y, inputs, dy) : BK_OK;
    if (status == BK_OK && dy) {
        for (int i = 0; i < BK_N; i++) {
            if (!isfinite(dy[i])) return BK_NONFINITE;
        }
    }
    if (status == BK_OK && out) status = bk_outputs(&s->model, y, out);
    return status;
}

static int crossed(const bk_solver *s, double g0, double g1)
{
    return s->roll_limit > 0.0 && (g0 * g1 < 0.0 || (g1 == 0.0 && g0 != 0.0));
}

typedef struct {
    double t, h, y[BK_N], f[BK_N];
    long n_steps, n_rejected;
} saved_state;

static void save(const bk_solver *s, saved_state *v)
{
    v->t = s->t;
    v->h = s->h;
    memcpy(v->y, s->y, sizeof v->y);
    memcpy(v->f, s->f, sizeof v->f);
    v->n_steps = s->n_steps;
    v->n_rejected = s->n_rejected;
}

static void restore(bk_solver *s, const saved_state *v)
{
    s->t = v->t;
    s->h = v->h;
    memcpy(s->y, v->y, sizeof s->y);
    memcpy(s->f, v->f, sizeof s->f);
    s->n_steps = v->n_steps;
    s->n_rejected = v->n_rejected;
}

/* _locate: the sign change of the event inside the last step (Illinois method) */
static int locate(bk_solver *s, const saved_state *saved, double g0, double g1)
{
    const double t_end = s->t, h_next = s->h;
    double after_y[BK_N], after_f[BK_N], k[7][BK_N], y_c[BK_N];
    memcpy(after_y, s->y, sizeof after_y);
    memcpy(after_f, s->f, sizeof after_f);
    restore(s, saved);
    const double t0 = s->t;
    double a = 0.0, b = t_end - t0, fa = g0, fb = g1, after_h = b;
    int side = 0;
    for (int i = 0; i < 200; i++) {
        if (b - a <= EVENT_TOL) break;
        double c = (a * fb - b * fa) / (fb - fa);
        if (!(a < c && c < b)) c = 0.5 * (a + b);
        int status = stages(&s->model, s->t, s->y, s->f, c, k, y_c);
        if (status == BK_PITCH || status == BK_SINGULAR) { /* no state there: beyond the crossing */
            b = c;
            continue;
        }
        if (status) {
            s->fail_t = t0;
            return status;
        }
        const double fc = event(s, y_c);
        if (fc == 0.0 || fc * fb > 0.0) {
            b = c;
            fb = fc;
            after_h = c;
            memcpy(after_y, y_c, sizeof after_y);
            memcpy(after_f, k[6], sizeof after_f);
            if (fc == 0.0) break;
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = c;
            fa = fc;
            if (side == 1) fb *= 0.5;
            side = 1;
        }
    }
    s->t = t0 + after_h;
    memcpy(s->y, after_y, sizeof s->y);
    memcpy(s->f, after_f, sizeof s->f);
    s->h = h_next;
    s->n_steps++;
    return BK_OK;
}

/* advance_to(t_end, event): BK_OK at t_end, BK_EVENT at the fall (no events if roll_limit <= 0), or an
   error (the state is then undefined: the caller restores it) */
int bk_advance(bk_solver *s, double t_end)
{
    double g0 = event(s, s->y);
    const double limit = bk_step_budget(t_end - s->t);
    long taken = 0;
    saved_state saved;
    while (s->t < t_end) {
        if (++taken > limit) {
            s->fail_t = s->t;
            return BK_TOO_MANY;
        }
        save(s, &saved);
        int landed = 0;
        int status = step(s, t_end, &landed);
        if (status) return status;
        const double g1 = event(s, s->y);
        if (crossed(s, g0, g1)) {
            status = locate(s, &saved, g0, g1);
            return status ? status : BK_EVENT;
        }
        g0 = g1;
    }
    return BK_OK;
}

/* simulator.Simulator._compute_outputs (without "fallen"):
   x y yaw roll pitch steer chi_r chi_f yaw_rate roll_rate pitch_rate steer_rate rear_wheel_rate speed
   front_contact_x front_contact_y kinetic_energy potential_energy */
int bk_outputs(bk_model *m, const double *y, double *out)
{
    double pitch, inv[9], c[9], fc[2], en[2];
    int status = pitch_from_zero(m, y[3], y[4], &pitch);
    if (status) return status;
    status = speed_map(m, y[3], pitch, y[4], inv, c);
    if (status) return status;
    const double u_roll = y[7], u_steer = y[8], u_rear = y[9];
    const double u_yaw = c[0] * u_roll + c[1] * u_steer + c[2] * u_rear;
    const double u_pitch = c[3] * u_roll + c[4] * u_steer + c[5] * u_rear;
    const double u_front = c[6] * u_roll + c[7] * u_steer + c[8] * u_rear;
    whipple_front_contact(y[2], y[3], pitch, y[4], m->k, fc);
    whipple_energy(y[3], pitch, y[4], u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front, m->k, en);
    const double values[BK_N_OUTPUTS] = {
        y[0], y[1], y[2], y[3], pitch, y[4], y[5], y[6], u_yaw, u_roll, u_pitch, u_steer, u_rear,
        m->rR * (u_rear + u_pitch), y[0] + fc[0], y[1] + fc[1], en[0], en[1]};
    memcpy(out, values, sizeof values);
    return BK_OK;
}

/* simulator.Simulator.advance with the native backend, in one call: hold `inputs` (the derivative
   follows if they changed), advance to t_end with the fall events, and write the outputs.  On an
   error everything (state, inputs, derivative) is as it was before the call. */
int bk_step(bk_solver *s, double t_end, const double *inputs, double *out)
{
    bk_solver before;
    memcpy(&before, s, sizeof before);
    int status = bk_set_inputs(s, inputs);
    int advanced = status ? status : bk_advance(s, t_end);
    if (advanced == BK_OK || advanced == BK_EVENT) {
        status = bk_outputs(&s->model, s->y, out);
        if (status == BK_OK) return advanced;
    } else {
        status = advanced;
    }
    const double fail_t = s->fail_t;
    const long n_rhs = s->model.n_rhs;
    memcpy(s, &before, sizeof *s);
    s->fail_t = fail_t;
    s->model.n_rhs = n_rhs;
    return status;
}
