"""Symbolic derivation of the nonlinear Carvallo-Whipple bicycle (Kane's method).

The bicycle is the Frosali-Ricci model with trail: four rigid bodies (rear wheel
R, rear frame B, front frame H, front wheel F), knife-edge wheels rolling
without slip on flat ground, general inertia tensors of the frames, steer-axis
tilt and trail.  Parameters are Meijaard et al. (2007), Table 1; coordinates
and sign conventions are the paper's (see ``docs/conventions.md``).

Why Kane's method: the rolling constraints are nonholonomic, and Kane's method
takes them through the choice of generalized speeds and partial velocities
without Lagrange multipliers; the rear-wheel rolling is embedded directly in
the velocity of the rear hub, and the three front-contact constraints are kept
as velocity constraints that the generated code eliminates numerically.  This
keeps the symbolic expressions small (no symbolic inversion of the constraint
matrix), which keeps the generated module fast.  The paper's own method, the
constrained Lagrangian with the nonholonomic Lagrange equations, is used for
the zero-caster model in ``derivation/seed.py``: the two derivations are
independent.

What this module returns (``derive()``): symbolic expressions for

* the mass matrix ``M`` (6 x 6) and forcing ``F`` (6) of Kane's equations
  ``M u' = F`` for the generalized speeds
  ``u = [roll rate, steer rate, rear wheel rate, yaw rate, pitch rate,
  front wheel rate]`` *before* the front-contact constraints are imposed;
* the velocity constraints of the front contact, ``A u = 0`` (3 x 6), and
  ``A' u`` (3), so that ``A u' = -A' u``;
* the holonomic constraint (height of the front contact, ``f(roll, pitch,
  steer) = 0``) and its partial derivative with respect to pitch;
* kinetic and potential energy, the front contact position, and the position
  of every body's mass centre (for plots and animation).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sm
import sympy.physics.mechanics as me

__all__ = ["INPUT_SYMBOLS", "PARAMETER_SYMBOLS", "Derivation", "derive"]

# Meijaard et al. (2007), Table 1, in the order of bicycle.parameters.PARAMETER_TABLE.
PARAMETER_NAMES = [
    "w", "c", "lam", "g", "rR", "mR", "IRxx", "IRyy", "xB", "zB", "mB", "IBxx", "IByy", "IBzz", "IBxz",
    "xH", "zH", "mH", "IHxx", "IHyy", "IHzz", "IHxz", "rF", "mF", "IFxx", "IFyy",
]
PARAMETER_SYMBOLS = sm.symbols(PARAMETER_NAMES, real=True)
INPUT_NAMES = ("steer_torque", "roll_torque", "drive_torque", "lateral_force")
INPUT_SYMBOLS = sm.symbols(INPUT_NAMES, real=True)


@dataclass
class Derivation:
    """Symbolic results of the derivation (see the module docstring)."""

    q: list  # [yaw, roll, pitch, steer, rear wheel angle, front wheel angle]
    u: list  # [roll rate, steer rate, rear wheel rate, yaw rate, pitch rate, front wheel rate]
    mass_matrix: sm.Matrix
    forcing: sm.Matrix
    constraint: sm.Matrix  # A (3 x 6)
    constraint_dot_u: sm.Matrix  # A' u (3)
    holonomic: sm.Expr
    holonomic_dpitch: sm.Expr
    kinetic_energy: sm.Expr
    potential_energy: sm.Expr
    rear_contact_speed: sm.Expr  # forward speed of the rear contact point
    front_contact: sm.Matrix  # (X, Y) of the front contact relative to the rear contact
    mass_centres: sm.Matrix  # 4 x 3: R, B, H, F mass centres relative to the rear contact


def derive() -> Derivation:
    """Derive the equations of motion; see the module docstring."""
    (w, c, lam, g, rR, mR, IRxx, IRyy, xB, zB, mB, IBxx, IByy, IBzz, IBxz,
     xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy) = PARAMETER_SYMBOLS
    T_steer, T_roll, T_drive, F_lat = INPUT_SYMBOLS

    yaw, roll, pitch, steer, chi_r, chi_f = me.dynamicsymbols("yaw roll pitch steer chi_r chi_f")
    u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front = me.dynamicsymbols(
        "u_roll u_steer u_rear u_yaw u_pitch u_front")
    q = [yaw, roll, pitch, steer, chi_r, chi_f]
    u = [u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front]
    qd_to_u = {yaw.diff(): u_yaw, roll.diff(): u_roll, pitch.diff(): u_pitch,
               steer.diff(): u_steer, chi_r.diff(): u_rear, chi_f.diff(): u_front}

    # -- frames ---------------------------------------------------------------
    # N: inertial, X forward, Y left, Z up.  A: yawed (heading) frame.
    # L: rolled; roll is positive leaning left, i.e. a negative rotation
    # about the forward axis A.x (the paper's R_x(-alpha)).
    # Bf: rear frame, pitched about L.y; pitch positive when the front end
    # lowers.  Its axes coincide with N in the nominal configuration.
    # S: steer-axis frame fixed in Bf, S.z along the steer axis pointing up,
    # tilted back by lam.  Hf: front frame, steered about S.z (positive left).
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [yaw, N.z])
    L = A.orientnew("L", "Axis", [-roll, A.x])
    Bf = L.orientnew("Bf", "Axis", [pitch, L.y])
    S = Bf.orientnew("S", "Axis", [-lam, Bf.y])
    Hf = S.orientnew("Hf", "Axis", [steer, S.z])
    Rw = Bf.orientnew("Rw", "Axis", [chi_r, Bf.y])
    Fw = Hf.orientnew("Fw", "Axis", [chi_f, Hf.y])

    A.set_ang_vel(N, u_yaw * N.z)
    L.set_ang_vel(A, -u_roll * A.x)
    Bf.set_ang_vel(L, u_pitch * L.y)
    S.set_ang_vel(Bf, 0 * Bf.x)
    Hf.set_ang_vel(S, u_steer * S.z)
    Rw.set_ang_vel(Bf, u_rear * Bf.y)
    Fw.set_ang_vel(Hf, u_front * Hf.y)

    # -- points ---------------------------------------------------------------
    # Positions in the nominal configuration (Meijaard's Table 1 converted
    # to X forward, Z up): rear contact origin, rear hub (0, rR), front hub
    # (w, rF), steer axis through the ground at (w + c, 0), frame mass
    # centres (xB, -zB) and (xH, -zH).
    def in_steer_frame(vec_x: sm.Expr, vec_z: sm.Expr) -> tuple[sm.Expr, sm.Expr]:
        """Components along (Hf.x, Hf.z) of a nominal vector (vec_x, vec_z) in Bf."""
        return (vec_x * sm.cos(lam) + vec_z * sm.sin(lam),
                -vec_x * sm.sin(lam) + vec_z * sm.cos(lam))

    rear_contact = me.Point("P")
    rear_contact.set_vel(N, 0)  # as a material point of the rear wheel
    rear_hub = rear_contact.locatenew("R_o", rR * L.z)
    # Rolling without slip: the material contact point is at rest.
    rear_hub.set_vel(N, Rw.ang_vel_in(N).cross(rR * L.z))
    b_o = rear_hub.locatenew("B_o", xB * Bf.x + (-zB - rR) * Bf.z)
    b_o.v2pt_theory(rear_hub, N, Bf)
    steer_point = rear_hub.locatenew("S_o", (w + c) * Bf.x - rR * Bf.z)
    steer_point.v2pt_theory(rear_hub, N, Bf)
    hub_x, hub_z = in_steer_frame(-c, rF)
    front_hub = steer_point.locatenew("F_o", hub_x * Hf.x + hub_z * Hf.z)
    front_hub.v2pt_theory(steer_point, N, Hf)
    h_x, h_z = in_steer_frame(xH - w - c, -zH)
    h_o = steer_point.locatenew("H_o", h_x * Hf.x + h_z * Hf.z)
    h_o.v2pt_theory(steer_point, N, Hf)

    # Front contact: the lowest point of the front wheel, rF from the hub
    # along the unit vector of the wheel plane that points most downward.
    ez = A.z  # = N.z; written in A so that yaw drops out
    ey = Hf.y
    down = ez - ez.dot(ey) * ey  # not normalised: |down| = sqrt(1 - (ez.ey)^2)
    down_norm = sm.sqrt(1 - ez.dot(ey) ** 2)
    front_contact = front_hub.locatenew("F_c", -rF * down / down_norm)
    v_fc = front_hub.vel(N) + Fw.ang_vel_in(N).cross(front_contact.pos_from(front_hub))

    # -- velocity constraints -------------------------------------------------
    # The material point of the front wheel at the contact is at rest: three
    # components, taken along the front frame's axes (any basis will do; this
    # one gives the shortest expressions).
    basis = (Hf.x, Hf.y, Hf.z)
    v_fc_components = [sm.expand(v_fc.dot(e)) for e in basis]
    constraint = sm.Matrix([[vc.coeff(ui) for ui in u] for vc in v_fc_components])
    for vc, row in zip(v_fc_components, constraint.tolist()):
        if sm.expand(vc - sum(ci * ui for ci, ui in zip(row, u))) != 0:
            msg = "front-contact velocity is not linear in the speeds"
            raise RuntimeError(msg)
    # A u' + A' u = 0 is the time derivative of A u = 0.  On the constraint
    # manifold (v_fc = 0) the derivative of the components is the component
    # of the derivative, so A' u is the contact point's acceleration at zero
    # u': d/dt (v_Fo + w x r) = a_Fo + w' x r + w x r', r = contact - hub.
    r_fc = front_contact.pos_from(front_hub)
    acc_fc = (front_hub.acc(N) + Fw.ang_acc_in(N).cross(r_fc)
              + Fw.ang_vel_in(N).cross(r_fc.dt(N)))
    no_udot = {ui.diff(): 0 for ui in u}
    constraint_dot_u = sm.Matrix([me.msubs(acc_fc.dot(e), no_udot, qd_to_u) for e in basis])

    # -- holonomic constraint -------------------------------------------------
    holonomic = front_contact.pos_from(rear_contact).dot(A.z)
    holonomic_dpitch = holonomic.diff(pitch)

    # -- bodies and loads -----------------------------------------------------
    rear_wheel = me.RigidBody("rear_wheel", rear_hub, Rw, mR,
                              (me.inertia(Bf, IRxx, IRyy, IRxx), rear_hub))
    rear_frame = me.RigidBody("rear_frame", b_o, Bf, mB,
                              (me.inertia(Bf, IBxx, IByy, IBzz, 0, 0, -IBxz), b_o))
    # The front-frame tensor is given in the nominal axes; express it in Hf.
    nominal = me.inertia(Bf, IHxx, IHyy, IHzz, 0, 0, -IHxz)
    Sx, Sz = S.x, S.z
    ihxx = sm.simplify(Sx.dot(nominal.dot(Sx)))
    ihzz = sm.simplify(Sz.dot(nominal.dot(Sz)))
    ihxz = sm.simplify(Sx.dot(nominal.dot(Sz)))
    front_frame = me.RigidBody("front_frame", h_o, Hf, mH,
                               (me.inertia(Hf, ihxx, IHyy, ihzz, 0, 0, ihxz), h_o))
    front_wheel = me.RigidBody("front_wheel", front_hub, Fw, mF,
                               (me.inertia(Hf, IFxx, IFyy, IFxx), front_hub))
    bodies = [rear_wheel, rear_frame, front_frame, front_wheel]

    loads = [
        (rear_hub, -mR * g * A.z),
        (b_o, -mB * g * A.z + F_lat * A.y),
        (h_o, -mH * g * A.z),
        (front_hub, -mF * g * A.z),
        (Hf, T_steer * S.z),
        (Bf, -T_steer * S.z - T_roll * A.x - T_drive * Bf.y),
        (Rw, T_drive * Bf.y),
    ]

    kane = me.KanesMethod(N, q_ind=q, u_ind=u,
                          kd_eqs=[qi.diff() - qd_to_u[qi.diff()] for qi in q])
    kane.kanes_equations(bodies, loads)
    mass_matrix = kane.mass_matrix
    forcing = kane.forcing

    kinetic = sum(body.kinetic_energy(N) for body in bodies)
    potential = g * sum(body.mass * body.masscenter.pos_from(rear_contact).dot(A.z)
                        for body in bodies)

    rear_speed = sm.expand(rear_hub.vel(N).dot(A.x)
                           - (L.ang_vel_in(N).cross(rR * L.z)).dot(A.x))
    fc = front_contact.pos_from(rear_contact)
    centres = sm.Matrix([[b.masscenter.pos_from(rear_contact).dot(e) for e in (N.x, N.y, N.z)]
                         for b in bodies])
    return Derivation(
        q=q, u=u, mass_matrix=mass_matrix, forcing=forcing, constraint=constraint,
        constraint_dot_u=constraint_dot_u, holonomic=holonomic,
        holonomic_dpitch=holonomic_dpitch, kinetic_energy=kinetic,
        potential_energy=potential, rear_contact_speed=rear_speed,
        front_contact=sm.Matrix([fc.dot(N.x), fc.dot(N.y)]), mass_centres=centres)


if __name__ == "__main__":
    import time
    t0 = time.perf_counter()
    d = derive()
    print("derived in", time.perf_counter() - t0, "s")
    print(sm.count_ops(d.mass_matrix), sm.count_ops(d.forcing), sm.count_ops(d.constraint),
          sm.count_ops(d.constraint_dot_u))
    print(d.rear_contact_speed)
