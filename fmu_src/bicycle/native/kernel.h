/*
 * kernel.h - the native kernel of the bicycle package (hand-written part).
 *
 * The same algorithms as the Python modules, operation for operation:
 * eom.Whipple (pitch by Newton, the 3 x 3 constraint elimination),
 * model.reduced_rhs, integrator.DormandPrince (error control, exact step ends,
 * event location) and simulator.Simulator (fall events, outputs).  The
 * equations themselves are whipple_generated.c, written by
 * derivation/build_eom.py from the same common-subexpression elimination as
 * _whipple_generated.py.  Loaded with ctypes by bicycle/native.py.
 */
#ifndef BICYCLE_KERNEL_H
#define BICYCLE_KERNEL_H

#include <stddef.h>

#include "whipple_generated.h"

#define BK_N 10            /* reduced state: x, y, yaw, roll, steer, chi_r, chi_f, u_roll, u_steer, u_rear */
#define BK_N_PARAMETERS 26 /* Meijaard's parameters, bicycle.parameters order */
#define BK_N_INPUTS 4      /* steer torque, roll torque, drive torque, lateral force */
#define BK_N_OUTPUTS 18    /* simulator.OUTPUT_NAMES without "fallen" */

/* Status codes (what the Python side raises for each). */
enum {
    BK_OK = 0,
    BK_PITCH = 1,     /* PitchError: no pitch puts the front wheel on the ground */
    BK_SINGULAR = 2,  /* ZeroDivisionError: a singular 3 x 3 matrix */
    BK_STEP = 3,      /* IntegrationError: step size too small */
    BK_TOO_MANY = 4,  /* IntegrationError: more steps in one advance than its budget (bk_step_budget) */
    BK_NONFINITE = 5, /* IntegrationError: non-finite derivative */
    BK_EVENT = 6      /* advance: stopped at the fall event */
};

typedef struct {
    double k[WHIPPLE_N_CONSTANTS];
    double rR;
    double inputs[BK_N_INPUTS];
    long n_rhs; /* right-hand-side evaluations, for the record */
    double det_upright; /* det A_d upright (roll = steer = 0); NAN if the front wheel cannot touch the ground */
    /* The last pitch solved from guess 0 and the last constraint matrix, with their arguments: both
       are pure functions of their arguments, asked for again at the same configuration within a step
       (the last stage, the fall event, new inputs, the outputs), and answered from here then. */
    double pitch_at[2], pitch; /* roll, steer -> pitch */
    int pitch_known;
    double constraint_at[3], constraint[18]; /* roll, pitch, steer -> whipple_constraint */
    int constraint_known;
} bk_model;

typedef struct {
    bk_model model;
    double t, h, rtol, atol, roll_limit; /* roll_limit <= 0: no fall events */
    double y[BK_N], f[BK_N];
    long n_steps, n_rejected;
    double fail_t; /* time at which the last failure happened */
} bk_solver;

int bk_version(void);
size_t bk_sizeof_solver(void);
double bk_step_budget(double interval);
void bk_model_init(bk_model *m, const double *p);
int bk_pitch(const bk_model *m, double roll, double steer, double guess, double *pitch);
int bk_accelerations(bk_model *m, double roll, double pitch, double steer, double u_roll, double u_steer,
                     double u_rear, const double *inputs, double *u, double *du);
int bk_rhs(bk_model *m, const double *y, double *dy);
int bk_solver_init(bk_solver *s, const double *p, double t0, const double *y0, double rtol, double atol,
                   double roll_limit, const double *inputs);
int bk_set_inputs(bk_solver *s, const double *inputs);
int bk_advance(bk_solver *s, double t_end);
int bk_outputs(bk_model *m, const double *y, double *out);
int bk_singularity_measure(bk_model *m, double roll, double steer, double *measure);
int bk_step(bk_solver *s, double t_end, const double *inputs, double *out);
/* The equations for an integrator of the host's (an FMU's Model Exchange), at the state y (BK_N) of the
   solver's bicycle with `inputs` held: the derivatives dy (BK_N, those of bk_rhs), the three fall events
   z (those of bk_advance one by one, each zero at its fall: rollLimit - |roll|, pi/2 - |steer|, the
   singularity measure - SINGULARITY_LIMIT) and the outputs out (those of bk_outputs).  Any of dy, z and
   out may be NULL; z is always made, the status is that of dy and out.  The solver itself is not
   advanced (only its caches change). */
#define BK_N_INDICATORS 3
int bk_equations(void *solver, const double *inputs, const double *y, double *dy, double *z, double *out);

/* Meijaard's canonical matrices in closed form (canonical.c): out = M, C1, K0, K2, each 2 x 2 row-major,
   of the parameters p[26] (bicycle.parameters order). */
void bk_canonical(const double *p, double *out);

#endif /* BICYCLE_KERNEL_H */
