/*
 * gain_schedule.c - the rider's gain table in C: the LQR gains and steady-turn ratios on a speed grid.
 *
 * What lqr.GainSchedule computes with numpy, here without it, so that the Rider FMU's initialization
 * needs neither numpy nor its import time.  The same equations, not the same operations: the
 * continuous-time algebraic Riccati equation is solved from the matrix sign function of the
 * Hamiltonian (Roberts 1971; Byers 1987, determinant scaling), instead of lqr.care's eigenvector
 * basis, and both are polished by the same Newton-Kleinman iterations (Kleinman 1968), each a
 * Lyapunov equation in its Kronecker form (16 x 16), which brings the residual to rounding level.
 * The two tables agree to about 1e-13 relative (tests/test_rider_native.py).
 *
 * Matrices are row-major arrays of doubles; n = 4 states (roll, steer, roll rate, steer rate), one
 * input (the steer torque).
 */
#include "rider_kernel.h"

#include <math.h>
#include <string.h>

#define N 4
#define H (2 * N)

/* Solve a x = b for x (n x n, m right-hand sides, both row-major, overwritten: b holds x); the
   determinant's absolute value in *det.  0, or -1 if a is singular. */
static int solve(int n, double *a, int m, double *b, double *det)
{
    double d = 1.0;
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++) {
            if (fabs(a[i * n + k]) > fabs(a[p * n + k])) p = i;
        }
        if (!(fabs(a[p * n + k]) > 0.0) || !isfinite(a[p * n + k])) return -1;
        if (p != k) {
            for (int j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            for (int j = 0; j < m; j++) {
                double t = b[k * m + j];
                b[k * m + j] = b[p * m + j];
                b[p * m + j] = t;
            }
        }
        d *= fabs(a[k * n + k]);
        for (int i = k + 1; i < n; i++) {
            double f = a[i * n + k] / a[k * n + k];
            if (f == 0.0) continue;
            for (int j = k; j < n; j++) a[i * n + j] -= f * a[k * n + j];
            for (int j = 0; j < m; j++) b[i * m + j] -= f * b[k * m + j];
        }
    }
    for (int k = n - 1; k >= 0; k--) {
        for (int j = 0; j < m; j++) {
            double s = b[k * m + j];
            for (int i = k + 1; i < n; i++) s -= a[k * n + i] * b[i * m + j];
            b[k * m + j] = s / a[k * n + k];
        }
    }
    if (det) *det = d;
    return 0;
}

/* (A, B) of the linearized bicycle at speed v: x = (roll, steer, roll rate, steer rate), u = steer torque,
   from M q'' + v C1 q' + (g K0 + v^2 K2) q = (0, u); canonical = M, C1, K0, K2 (2 x 2 each). */
static int state_space(const double *canonical, double g, double v, double *a, double *b)
{
    const double *m = canonical, *c1 = canonical + 4, *k0 = canonical + 8, *k2 = canonical + 12;
    double det = m[0] * m[3] - m[1] * m[2];
    if (!(det > 0.0)) return -1;
    const double inv[4] = {m[3] / det, -m[1] / det, -m[2] / det, m[0] / det};
    double k[4], c[4];
    for (int i = 0; i < 4; i++) {
        k[i] = g * k0[i] + v * v * k2[i];
        c[i] = v * c1[i];
    }
    memset(a, 0, sizeof(double) * N * N);
    a[0 * N + 2] = 1.0;
    a[1 * N + 3] = 1.0;
    for (int i = 0; i < 2; i++) {
        for (int j = 0; j < 2; j++) {
            a[(2 + i) * N + j] = -(inv[i * 2 + 0] * k[0 * 2 + j] + inv[i * 2 + 1] * k[1 * 2 + j]);
            a[(2 + i) * N + 2 + j] = -(inv[i * 2 + 0] * c[0 * 2 + j] + inv[i * 2 + 1] * c[1 * 2 + j]);
        }
    }
    b[0] = b[1] = 0.0;
    b[2] = inv[0 * 2 + 1];
    b[3] = inv[1 * 2 + 1];
    return 0;
}

static double norm1(int n, const double *a)
{
    double best = 0.0;
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += fabs(a[i * n + j]);
        if (s > best) best = s;
    }
    return best;
}

/* The CARE residual's largest entry: A^T P + P A - P B B^T P / r + Q. */
static double residual(const double *a, const double *b, const double *q, double r, const double *p)
{
    double pb[N], worst = 0.0;
    for (int i = 0; i < N; i++) {
        pb[i] = 0.0;
        for (int k = 0; k < N; k++) pb[i] += p[i * N + k] * b[k];
    }
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            double s = q[i * N + j] - pb[i] * pb[j] / r;
            for (int k = 0; k < N; k++) s += a[k * N + i] * p[k * N + j] + p[i * N + k] * a[k * N + j];
            if (fabs(s) > worst || !isfinite(s)) worst = isfinite(s) ? fabs(s) : INFINITY;
        }
    }
    return worst;
}

/* The stabilizing solution P of A^T P + P A - P B B^T P / r + Q = 0 from the sign of the Hamiltonian. */
static int care_sign(const double *a, const double *b, const double *q, double r, double *p)
{
    double z[H * H], next[H * H], inv[H * H], work[H * H];
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            z[i * H + j] = a[i * N + j];                  /* A */
            z[i * H + N + j] = -b[i] * b[j] / r;          /* -B R^-1 B^T */
            z[(N + i) * H + j] = -q[i * N + j];           /* -Q */
            z[(N + i) * H + N + j] = -a[j * N + i];       /* -A^T */
        }
    }
    int converged = 0;
    for (int iteration = 0; iteration < 100 && !converged; iteration++) {
        double det;
        memcpy(work, z, sizeof work);
        for (int i = 0; i < H * H; i++) inv[i] = (i / H == i % H) ? 1.0 : 0.0;
        if (solve(H, work, H, inv, &det) != 0) return -1; /* an eigenvalue on the imaginary axis */
        double c = pow(det, -1.0 / H);
        if (!(c > 0.0) || !isfinite(c)) c = 1.0;
        for (int i = 0; i < H * H; i++) next[i] = 0.5 * (c * z[i] + inv[i] / c);
        double change = 0.0;
        for (int i = 0; i < H * H; i++) work[i] = next[i] - z[i];
        change = norm1(H, work);
        converged = change <= 1e-12 * norm1(H, next);
        memcpy(z, next, sizeof z);
    }
    if (!converged) return -1;
    /* P from [W12; W22 + I] P = -[W11 + I; W21]: the normal equations of the 8 x 4 system */
    double lhs[H * N], rhs[H * N], normal[N * N], right[N * N];
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            lhs[i * N + j] = z[i * H + N + j];
            lhs[(N + i) * N + j] = z[(N + i) * H + N + j] + (i == j ? 1.0 : 0.0);
            rhs[i * N + j] = -(z[i * H + j] + (i == j ? 1.0 : 0.0));
            rhs[(N + i) * N + j] = -z[(N + i) * H + j];
        }
    }
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            double s = 0.0, t = 0.0;
            for (int k = 0; k < H; k++) {
                s += lhs[k * N + i] * lhs[k * N + j];
                t += lhs[k * N + i] * rhs[k * N + j];
            }
            normal[i * N + j] = s;
            right[i * N + j] = t;
        }
    }
    if (solve(N, normal, N, right, NULL) != 0) return -1;
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) p[i * N + j] = 0.5 * (right[i * N + j] + right[j * N + i]);
    }
    return 0;
}

/* One Newton-Kleinman step: P <- the solution X of Ak^T X + X Ak + Q + K^T r K = 0, K = B^T P / r. */
static int newton_step(const double *a, const double *b, const double *q, double r, double *p)
{
    double k[N], ak[N * N], qk[N * N], op[N * N * N * N], x[N * N];
    for (int j = 0; j < N; j++) {
        k[j] = 0.0;
        for (int i = 0; i < N; i++) k[j] += b[i] * p[i * N + j];
        k[j] /= r;
    }
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            ak[i * N + j] = a[i * N + j] - b[i] * k[j];
            qk[i * N + j] = q[i * N + j] + k[i] * r * k[j];
        }
    }
    /* row-major vec: vec(Ak^T X) = (Ak^T kron I) vec X, vec(X Ak) = (I kron Ak^T) vec X */
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) {
            for (int l = 0; l < N; l++) {
                for (int m = 0; m < N; m++) {
                    op[(i * N + j) * N * N + l * N + m] = (j == m ? ak[l * N + i] : 0.0) + (i == l ? ak[m * N + j] : 0.0);
                }
            }
            x[i * N + j] = -qk[i * N + j];
        }
    }
    if (solve(N * N, op, 1, x, NULL) != 0) return -1;
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) p[i * N + j] = 0.5 * (x[i * N + j] + x[j * N + i]);
    }
    return 0;
}

/* The LQR gain K (u = -K x) of one speed. */
static int lqr_gain(const double *a, const double *b, const double *q, double r, double *gain)
{
    double p[N * N];
    if (care_sign(a, b, q, r, p) != 0) return -1;
    double best = residual(a, b, q, r, p);
    for (int step = 0; step < 3; step++) { /* lqr.care's three refinements, each kept only if it helps */
        double trial[N * N];
        memcpy(trial, p, sizeof trial);
        if (newton_step(a, b, q, r, trial) != 0) break;
        double res = residual(a, b, q, r, trial);
        if (!(res <= best)) break;
        memcpy(p, trial, sizeof p);
        best = res;
    }
    for (int j = 0; j < N; j++) {
        gain[j] = 0.0;
        for (int i = 0; i < N; i++) gain[j] += b[i] * p[i * N + j];
        gain[j] /= r;
        if (!isfinite(gain[j])) return -1;
    }
    return 0;
}

int rk_gain_schedule(const double *canonical, double g, const double *speeds, long n, const double *weights,
                     double r, const double *hand, double *gains, double *feedforward, long *at)
{
    *at = -1;
    const double *k0 = canonical + 8, *k2 = canonical + 12;
    if (n < 2) return RK_SCHEDULE;
    for (long i = 0; i < n; i++) {
        if (!isfinite(speeds[i]) || (i > 0 && !(speeds[i] > speeds[i - 1]))) return RK_SCHEDULE;
    }
    /* the static steer -> roll coupling keeps its sign over the grid, or there is a speed without a steady turn */
    for (long i = 0; i < n; i++) {
        double coupling = g * k0[1] + speeds[i] * speeds[i] * k2[1];
        double first = g * k0[1] + speeds[0] * speeds[0] * k2[1];
        if (!(coupling > 0.0 ? first > 0.0 : coupling < 0.0 && first < 0.0)) {
            *at = i;
            return RK_NO_TURN;
        }
    }
    double q[N * N] = {0.0};
    for (int i = 0; i < N; i++) q[i * N + i] = weights ? weights[i] : 0.0;
    for (long i = 0; i < n; i++) {
        double v = speeds[i], a[N * N], b[N];
        *at = i;
        if (state_space(canonical, g, v, a, b) != 0) return RK_NO_LQR;
        if (hand) memcpy(gains + 4 * i, hand, sizeof(double) * N);
        else if (lqr_gain(a, b, q, r, gains + 4 * i) != 0) return RK_NO_LQR;
        /* lqr.steady_turn */
        double kk[4];
        for (int j = 0; j < 4; j++) kk[j] = g * k0[j] + v * v * k2[j];
        if (fabs(kk[1]) < 1e-12 * fmax(1.0, fabs(kk[0]))) return RK_NO_TURN;
        double steer_per_roll = -kk[0] / kk[1];
        feedforward[2 * i] = steer_per_roll;
        feedforward[2 * i + 1] = kk[2] + kk[3] * steer_per_roll;
    }
    *at = -1;
    return RK_OK;
}
