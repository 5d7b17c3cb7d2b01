/*
 * rider_kernel.c - the native twin of the rider's per-step control law; see rider_kernel.h.
 *
 * Every function mirrors a Python one (named in its comment) in the order of its floating-point
 * operations, with Python's semantics where C's differ (max and min, the float remainder), so that both
 * paths agree bit for bit (built with -ffp-contract=off: no fused multiply-adds; the libm functions are
 * the ones Python's math module calls).
 */
#include "rider_kernel.h"

#include <math.h>
#include <string.h>

static const double PI = 3.141592653589793; /* math.pi */
static const double TWO_PI = 2.0 * 3.141592653589793; /* manoeuvres.TWO_PI */
#define PREVIEW_STEPS 8   /* manoeuvres._PREVIEW_STEPS */
#define PROJECT_STEPS 30  /* Newton steps of _Graph._project */

/* sin and cos as Python's math module calls them, one function each: read through volatile pointers
   so that the compiler cannot merge a sin and a cos of the same angle into one sincos call (a libm is
   not bound to make sincos agree with sin and cos to the last bit) */
static double (*volatile const libm_sin)(double) = sin;
static double (*volatile const libm_cos)(double) = cos;

int rk_version(void) { return RK_VERSION; }

size_t rk_sizeof_rider(void) { return sizeof(rk_rider); }

/* -- Python's semantics --------------------------------------------------------------------------- */

/* max(a, b): b if b > a else a (the first of equal or unordered values) */
static double py_max(double a, double b) { return b > a ? b : a; }

/* min(a, b): b if b < a else a */
static double py_min(double a, double b) { return b < a ? b : a; }

/* a % w for floats (w != 0): fmod, then the sign of w; a zero remainder is copysign(0, w) */
static double py_mod(double a, double w)
{
    double mod = fmod(a, w);
    if (mod != 0.0) { /* true for a NaN too, as Python's `if (mod)` */
        if ((w < 0.0) != (mod < 0.0)) mod += w;
    } else {
        mod = copysign(0.0, w);
    }
    return mod;
}

/* bisect.bisect_right(a[0:n], x) */
static long bisect_right(const double *a, long n, double x)
{
    long lo = 0, hi = n;
    while (lo < hi) {
        const long mid = lo + (hi - lo) / 2;
        if (x < a[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    return lo;
}

/* -- manoeuvres ------------------------------------------------------------------------------------ */

/* manoeuvres.wrap: the angle in [-pi, pi) */
static double wrap(double angle) { return py_mod(angle + PI, TWO_PI) - PI; }

/* manoeuvres.PathPoint */
typedef struct {
    double xi, eta, heading, curvature, lateral_error, heading_ahead;
} path_point;

/* manoeuvres._smoothstep: s = (S, S', S'') */
static void smoothstep(double u, double *s)
{
    if (u <= 0.0) {
        s[0] = 0.0;
        s[1] = 0.0;
        s[2] = 0.0;
        return;
    }
    if (u >= 1.0) {
        s[0] = 1.0;
        s[1] = 0.0;
        s[2] = 0.0;
        return;
    }
    const double u2 = u * u;
    s[0] = u2 * u * (10.0 + u * (-15.0 + 6.0 * u));
    s[1] = 30.0 * u2 * (1.0 - u) * (1.0 - u);
    s[2] = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
}

/* LaneChange.f */
static void lane_change_f(const rk_rider *r, double xi, double *f)
{
    double s[3];
    smoothstep((xi - r->path_start) / r->lane_change_length, s);
    f[0] = r->lane_offset * s[0];
    f[1] = r->lane_offset * s[1] / r->lane_change_length;
    f[2] = r->lane_offset * s[2] / (r->lane_change_length * r->lane_change_length);
}

/* LaneChange.slope (the same arithmetic as the f' of LaneChange.f) */
static double lane_change_slope(const rk_rider *r, double xi)
{
    const double u = (xi - r->path_start) / r->lane_change_length;
    if (u <= 0.0 || u >= 1.0) return r->lane_offset * 0.0 / r->lane_change_length;
    return r->lane_offset * (30.0 * (u * u) * (1.0 - u) * (1.0 - u)) / r->lane_change_length;
}

/* Slalom.f */
static void slalom_f(const rk_rider *r, double xi, double *f)
{
    const double lam = r->slalom_wavelength;
    const double d = xi - r->path_start;
    if (d <= 0.0) {
        f[0] = 0.0;
        f[1] = 0.0;
        f[2] = 0.0;
        return;
    }
    const double k = TWO_PI / lam;
    double w[3];
    smoothstep(d / lam, w);
    const double w0 = w[0], w1 = w[1] / lam, w2 = w[2] / (lam * lam);
    const double s = libm_sin(k * d), c = libm_cos(k * d);
    const double a = r->slalom_amplitude;
    f[0] = a * w0 * s;
    f[1] = a * (w1 * s + w0 * k * c);
    f[2] = a * (w2 * s + 2.0 * w1 * k * c - w0 * k * k * s);
}

/* _Graph.f of the lane change or the slalom */
static void graph_f(const rk_rider *r, double xi, double *f)
{
    if (r->maneuver == RK_LANE_CHANGE) {
        lane_change_f(r, xi, f);
    } else {
        slalom_f(r, xi, f);
    }
}

/* _Graph.slope (LaneChange.slope; the slalom's is the base class's, f(xi)[1]) */
static double graph_slope(const rk_rider *r, double xi)
{
    if (r->maneuver == RK_LANE_CHANGE) return lane_change_slope(r, xi);
    double f[3];
    slalom_f(r, xi, f);
    return f[1];
}

/* LaneChange.flat, Slalom.flat */
static int graph_flat(const rk_rider *r, double a, double b)
{
    if (r->maneuver == RK_LANE_CHANGE) return b <= r->path_start || a >= r->path_start + r->lane_change_length;
    return b <= r->path_start;
}

/* _Graph._dxi_ds (LaneChange._dxi_ds inlines the same arithmetic) */
static double dxi_ds(const rk_rider *r, double xi)
{
    const double slope = graph_slope(r, xi);
    return 1.0 / sqrt(1.0 + slope * slope);
}

/* _Graph._preview with dxi_ds = _one (flat) or _dxi_ds (LaneChange._preview inlines the same stages) */
static double preview(const rk_rider *r, int flat, double u, double ds)
{
    double u_a = u;
    for (int i = 0; i < PREVIEW_STEPS; i++) {
        double k1, k2, k3, k4;
        if (flat) {
            k1 = 1.0;
            k2 = 1.0;
            k3 = 1.0;
            k4 = 1.0;
        } else {
            k1 = dxi_ds(r, u_a);
            k2 = dxi_ds(r, u_a + 0.5 * ds * k1);
            k3 = dxi_ds(r, u_a + 0.5 * ds * k2);
            k4 = dxi_ds(r, u_a + ds * k3);
        }
        u_a += ds * (k1 + 2.0 * (k2 + k3) + k4) / 6.0;
    }
    return u_a;
}

/* _Graph._project */
static void graph_project(const rk_rider *r, double xi, double eta, double ahead, path_point *pp)
{
    double f[3];
    double u = xi;
    for (int i = 0; i < PROJECT_STEPS; i++) {
        graph_f(r, u, f);
        const double res = (u - xi) + (f[0] - eta) * f[1];
        double slope = 1.0 + f[1] * f[1] + (f[0] - eta) * f[2];
        slope = py_max(slope, 0.25);
        double step = res / slope;
        step = py_max(-2.0, py_min(2.0, step));
        u -= step;
        if (fabs(step) <= 1e-13 * py_max(1.0, fabs(u))) break;
    }
    graph_f(r, u, f);
    const double heading = atan(f[1]);
    const double sec = sqrt(1.0 + f[1] * f[1]);
    const double curvature = f[2] / (sec * sec * sec);
    const double lateral = (-(xi - u) * f[1] + (eta - f[0])) / sec;
    const int flat = graph_flat(r, py_min(u, u + ahead), py_max(u, u + ahead));
    const double u_a = preview(r, flat, u, ahead / PREVIEW_STEPS);
    const double heading_ahead = atan(graph_slope(r, u_a));
    pp->xi = u;
    pp->eta = f[0];
    pp->heading = heading;
    pp->curvature = curvature;
    pp->lateral_error = lateral;
    pp->heading_ahead = heading_ahead;
}

/* Turn._project (with Turn._circle and Turn._circle_heading) */
static void turn_project(const rk_rider *r, double xi, double eta, double ahead, double turned, path_point *pp)
{
    const double rad = r->turn_radius;
    /* _circle */
    const double dx = xi - r->path_start, dy = eta - rad;
    const double rho = sqrt(dx * dx + dy * dy);
    const double beta = atan2(dy, dx);
    const double lat_c = rad > 0.0 ? fabs(rad) - rho : rho - fabs(rad);
    const int on_line = xi <= r->path_start && turned * copysign(1.0, rad) < 0.5 * PI;
    const double kappa = 1.0 / rad;
    if (on_line) {
        const double beyond = py_max(0.0, xi + ahead - r->path_start);
        pp->xi = xi;
        pp->eta = 0.0;
        pp->heading = 0.0;
        pp->curvature = 0.0;
        pp->lateral_error = eta;
        pp->heading_ahead = beyond * kappa;
        return;
    }
    const double heading = rad > 0.0 ? wrap(beta + 0.5 * PI) : wrap(beta - 0.5 * PI);
    const double px = r->path_start + fabs(rad) * libm_cos(beta);
    const double py = rad + fabs(rad) * libm_sin(beta);
    pp->xi = px;
    pp->eta = py;
    pp->heading = heading;
    pp->curvature = kappa;
    pp->lateral_error = lat_c;
    pp->heading_ahead = heading + ahead * kappa;
}

/* Path.project (without its cache: it returns what a fresh projection does) */
static void project(const rk_rider *r, double xi, double eta, double ahead, double turned, path_point *pp)
{
    switch (r->maneuver) {
    case RK_LANE_CHANGE:
    case RK_SLALOM:
        graph_project(r, xi, eta, ahead, pp);
        return;
    case RK_TURN:
        turn_project(r, xi, eta, ahead, turned, pp);
        return;
    default: /* Straight._project */
        pp->xi = xi;
        pp->eta = 0.0;
        pp->heading = 0.0;
        pp->curvature = 0.0;
        pp->lateral_error = eta;
        pp->heading_ahead = 0.0;
        return;
    }
}

/* -- lqr.GainSchedule ------------------------------------------------------------------------------- */

/* GainSchedule._weights: row i and weight f of row i + 1 */
static void weights(const rk_rider *r, double v, long *i, double *f)
{
    const double *grid = r->grid;
    if (!isfinite(v) || v <= grid[0]) {
        *i = 0;
        *f = 0.0;
    } else if (v >= grid[r->n - 1]) {
        *i = r->n - 2;
        *f = 1.0;
    } else {
        *i = bisect_right(grid, r->n, v) - 1;
        *f = (v - grid[*i]) / (grid[*i + 1] - grid[*i]);
    }
}

/* GainSchedule.gain */
static void gain(const rk_rider *r, double v, double *k)
{
    long i;
    double f;
    weights(r, v, &i, &f);
    const double *a = r->gains + 4 * i, *b = a + 4, g = 1.0 - f;
    for (int j = 0; j < 4; j++) k[j] = g * a[j] + f * b[j];
}

/* GainSchedule.steady: (steer / roll, steer torque / roll) */
static void steady(const rk_rider *r, double v, double *ff)
{
    long i;
    double f;
    weights(r, v, &i, &f);
    const double *a = r->feedforward + 2 * i, *b = a + 2, g = 1.0 - f;
    ff[0] = g * a[0] + f * b[0];
    ff[1] = g * a[1] + f * b[1];
}

/* -- control.Rider ---------------------------------------------------------------------------------- */

/* control._clip */
static double clip(double value, double limit) { return py_max(-limit, py_min(limit, value)); }

static int valid(const rk_rider *r)
{
    return r->maneuver >= RK_STRAIGHT && r->maneuver <= RK_SLALOM && r->n >= 2 && r->grid != NULL &&
           r->gains != NULL && r->feedforward != NULL;
}

/* Measurements.check */
static int finite_measurements(const double *m)
{
    for (int i = 0; i < RK_N_MEASUREMENTS; i++) {
        if (!isfinite(m[i])) return 0;
    }
    return 1;
}

/* Rider._speed_terms: (speed error, unsaturated drive torque, saturated drive torque) */
static void speed_terms(const rk_rider *r, const double *m, double *err, double *raw, double *sat)
{
    *err = r->target_speed - m[7];
    *raw = r->speed_kp * *err + r->drive_integral;
    *sat = clip(*raw, r->max_drive_torque);
}

/* The path point of Rider.references and Rider.path_point (both project the same point) */
static void closest(const rk_rider *r, const double *m, double *v, double *ahead, path_point *pp)
{
    *v = py_max(m[7], r->gain_speed_min);
    const double dx = m[0] - r->start_x, dy = m[1] - r->start_y;
    const double xi = r->cos0 * dx + r->sin0 * dy;
    const double eta = -r->sin0 * dx + r->cos0 * dy;
    *ahead = *v * r->curvature_preview_time;
    project(r, xi, eta, *ahead, m[2] - r->start_yaw, pp);
}

/* Rider.commands and Rider.path_point */
int rk_commands(const rk_rider *r, const double *m, double *out)
{
    if (!valid(r)) return RK_RIDER;
    if (!finite_measurements(m)) return RK_MEASUREMENT;
    /* Rider.references */
    double v, ahead;
    path_point pp;
    closest(r, m, &v, &ahead, &pp);
    const double kappa = ahead > 0.0 ? (pp.heading_ahead - pp.heading) / ahead : pp.curvature;
    const double preview_distance = py_max(r->min_preview_distance, v * r->preview_time);
    const double heading_error =
        wrap(r->start_yaw + pp.heading - atan(pp.lateral_error / preview_distance) - m[2]);
    const double yaw_rate = v * kappa + heading_error / r->heading_time;
    const double roll_ref = clip(atan(v * yaw_rate / r->g), r->max_roll_reference);
    const double heading_ref = m[2] + heading_error;
    /* the balance loop */
    double k[4], ff[2];
    gain(r, m[7], k);
    steady(r, m[7], ff);
    const double u = ff[1] * roll_ref - (k[0] * (m[3] - roll_ref) + k[1] * (m[5] - ff[0] * roll_ref) +
                                         k[2] * m[4] + k[3] * m[6]);
    double err, raw, drive;
    speed_terms(r, m, &err, &raw, &drive);
    out[0] = clip(u, r->max_steer_torque);
    out[1] = drive;
    out[2] = roll_ref;
    out[3] = heading_ref;
    out[4] = pp.lateral_error;
    /* Rider.path_point */
    out[5] = r->start_x + r->cos0 * pp.xi - r->sin0 * pp.eta;
    out[6] = r->start_y + r->sin0 * pp.xi + r->cos0 * pp.eta;
    for (int i = 0; i < RK_N_OUTPUTS; i++) {
        if (!isfinite(out[i])) return RK_OUTPUT;
    }
    return RK_OK;
}

/* Rider.derivatives */
int rk_derivatives(const rk_rider *r, const double *m, double *dx)
{
    if (!valid(r)) return RK_RIDER;
    if (!finite_measurements(m)) return RK_MEASUREMENT;
    double err, raw, sat;
    speed_terms(r, m, &err, &raw, &sat);
    dx[0] = r->speed_ki * err + (sat - raw) / r->speed_tracking_time;
    return RK_OK;
}

/* Rider.advance */
int rk_advance(rk_rider *r, double h, const double *m)
{
    if (!(isfinite(h) && h >= 0.0)) return RK_STEP;
    if (!valid(r)) return RK_RIDER;
    if (!finite_measurements(m)) return RK_MEASUREMENT;
    const double e = r->target_speed - m[7];
    const double c = r->speed_kp * e;
    const double a = r->speed_ki * e;
    const double tmax = r->max_drive_torque, tt = r->speed_tracking_time;
    double i_term = r->drive_integral;
    double remaining = h;
    for (int n = 0; n < 6; n++) {
        if (remaining <= 0.0) break;
        const double u = c + i_term;
        if (u > tmax || (u == tmax && a > 0.0)) { /* upper saturation */
            const double target = tmax - c + a * tt;
            const double edge = tmax - c;
            if (target < edge && i_term > edge) { /* leaves the saturation */
                const double t_exit = tt * log((i_term - target) / (edge - target));
                if (t_exit < remaining) {
                    i_term = edge;
                    remaining = remaining - t_exit;
                    continue;
                }
            }
            i_term = target + (i_term - target) * exp(-remaining / tt);
            break;
        }
        if (u < -tmax || (u == -tmax && a < 0.0)) { /* lower saturation */
            const double target = -tmax - c + a * tt;
            const double edge = -tmax - c;
            if (target > edge && i_term < edge) {
                const double t_exit = tt * log((target - i_term) / (target - edge));
                if (t_exit < remaining) {
                    i_term = edge;
                    remaining = remaining - t_exit;
                    continue;
                }
            }
            i_term = target + (i_term - target) * exp(-remaining / tt);
            break;
        }
        /* linear range: I grows at the constant rate a until c + I reaches a limit */
        if (a == 0.0) break;
        const double edge = (a > 0.0 ? tmax : -tmax) - c;
        const double t_hit = (edge - i_term) / a;
        if (t_hit >= remaining) {
            i_term += a * remaining;
            break;
        }
        i_term = edge;
        remaining = remaining - t_hit;
    }
    r->drive_integral = i_term;
    return RK_OK;
}

/* One communication step (what the Rider FMU's doStep does): Rider.advance over [r->t, t_end], then
   Rider.commands and Rider.path_point at t_end; r and out unchanged on an error */
int rk_step(rk_rider *r, double t_end, const double *m, double *out)
{
    const double h = t_end - r->t;
    if (!(isfinite(h) && h >= 0.0)) return RK_STEP;
    if (!valid(r)) return RK_RIDER;
    if (!finite_measurements(m)) return RK_MEASUREMENT;
    rk_rider next;
    memcpy(&next, r, sizeof next);
    int status = rk_advance(&next, h, m);
    if (status) return status;
    if (!isfinite(next.drive_integral)) return RK_STATE;
    next.t = t_end;
    double values[RK_N_OUTPUTS];
    status = rk_commands(&next, m, values);
    if (status) return status;
    memcpy(r, &next, sizeof *r);
    memcpy(out, values, sizeof values);
    return RK_OK;
}
