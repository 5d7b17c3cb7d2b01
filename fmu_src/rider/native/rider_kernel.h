/*
 * rider_kernel.h - the native twin of the rider's per-step control law.
 *
 * The same arithmetic as the Python modules, operation for operation:
 * control.Rider (commands, references, path_point, _speed_terms, derivatives,
 * advance), manoeuvres (wrap, _smoothstep, the paths Straight, LaneChange, Turn
 * and Slalom, _Graph._project and _Graph._preview) and lqr.GainSchedule
 * (_weights, gain, steady), so that both agree bit for bit.  The gain table
 * is computed by rk_gain_schedule (gain_schedule.c: the LQR without numpy, to
 * about 1e-13 of lqr.GainSchedule's) or handed in from lqr.GainSchedule, by
 * pointer.  Loaded with ctypes by rider/native/__init__.py; the Rider FMU's
 * front calls rk_step through a function pointer.
 */
#ifndef RIDER_KERNEL_H
#define RIDER_KERNEL_H

#include <stddef.h>

#define RK_VERSION 2
#define RK_N_MEASUREMENTS 8 /* x y yaw roll roll_rate steer steer_rate speed (control.Measurements order) */
#define RK_N_OUTPUTS 7      /* steer_torque drive_torque roll_reference heading_reference lateral_error
                               path_x path_y */

/* Status codes (what the Python side raises for each: ValueError). */
enum {
    RK_OK = 0,
    RK_MEASUREMENT = 1, /* a measurement is not finite */
    RK_STEP = 2,        /* the step h is not finite or negative */
    RK_OUTPUT = 3,      /* an output is not finite */
    RK_STATE = 4,       /* rk_step: the advanced internal state is not finite */
    RK_RIDER = 5,       /* the struct is not a valid rider (manoeuvre kind, table size or pointers) */
    RK_SCHEDULE = 6,    /* rk_gain_schedule: fewer than two speeds, or speeds not finite and increasing */
    RK_NO_TURN = 7,     /* rk_gain_schedule: no steady turn at the speed *at (or changes sign at it) */
    RK_NO_LQR = 8       /* rk_gain_schedule: no stabilizing Riccati solution at the speed *at */
};

/* Manoeuvres (RiderSettings.maneuver). */
enum { RK_STRAIGHT = 0, RK_LANE_CHANGE = 1, RK_TURN = 2, RK_SLALOM = 3 };

/* The complete mutable state and the constants of one rider; only pointers to constant data (the gain
   table, owned by the caller), so that a memcpy of the struct saves and restores the state. */
typedef struct {
    /* settings used per step (RiderSettings fields) */
    double target_speed, max_steer_torque, max_drive_torque, speed_kp, speed_ki, speed_tracking_time;
    double gain_speed_min, preview_time, min_preview_distance, heading_time, curvature_preview_time,
        max_roll_reference, g;
    /* start pose and its rotation */
    double start_x, start_y, start_yaw, cos0, sin0;
    /* path: kind 0 straight, 1 lane change, 2 turn, 3 slalom, and its parameters */
    int maneuver;
    double path_start, lane_offset, lane_change_length, turn_radius, slalom_amplitude, slalom_wavelength;
    /* gain table (constant, owned by the caller): n speeds, n x 4 gains, n x 2 (steer/roll, torque/roll) */
    long n;
    const double *grid, *gains, *feedforward;
    /* the state */
    double t;              /* time of the state [s] */
    double drive_integral; /* the speed loop's integral term [N m] */
} rk_rider;

int rk_version(void);
size_t rk_sizeof_rider(void);

/* Rider.commands and Rider.path_point at the measurements m[8]: out[7] (written even when RK_OUTPUT is
   returned; not written on RK_MEASUREMENT or RK_RIDER). */
int rk_commands(const rk_rider *r, const double *m, double *out);

/* Rider.derivatives: dx[0] = d drive_integral / dt at the measurements m[8]. */
int rk_derivatives(const rk_rider *r, const double *m, double *dx);

/* Rider.advance: the internal state over [t, t + h] with m held (exact solution).  r->t is not changed.
   On an error (RK_STEP, RK_MEASUREMENT, RK_RIDER) r is unchanged. */
int rk_advance(rk_rider *r, double h, const double *m);

/* One communication step: advance over h = t_end - r->t with m held, set r->t = t_end, then
   rk_commands at m into out[7].  Returns RK_OK, or an error with r and out unchanged: a measurement or
   h = t_end - r->t not finite, h negative, the advanced state or an output not finite. */
int rk_step(rk_rider *r, double t_end, const double *m, double *out);

/* lqr.GainSchedule's table at the n increasing speeds: gains[n][4] (u = -K x) from the LQR with
   Q = diag(weights[4]) and R = r, or hand[4] at every speed where hand is not NULL; feedforward[n][2]
   the steady-turn ratios (steer / roll, steer torque / roll).  canonical: M, C1, K0, K2, each 2 x 2,
   row-major.  RK_OK, or RK_SCHEDULE, RK_NO_TURN or RK_NO_LQR with *at the index of the speed. */
int rk_gain_schedule(const double *canonical, double g, const double *speeds, long n, const double *weights,
                     double r, const double *hand, double *gains, double *feedforward, long *at);

#endif /* RIDER_KERNEL_H */
