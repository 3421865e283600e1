"""Derive the spatial free-floating satellite-manipulator model in CasADi SX.

Everything is built by recursions over the chain (forward kinematics, composite inertias from the
tip inward, Newton-Euler for the velocity terms), never by expanding symbolic matrices, so the
expression graph (and the generated C) grows about linearly with the number of joints n, plus
the O(n^2) joint-space inertia entries and the O(n^3) Cholesky solve of the reduced dynamics.

Frames and conventions
----------------------
* **Satellite axes**: the frame fixed to the satellite, with its origin at the satellite's own CoM
  (as the robot file gives it, before the arm's base links are added).  ``base_link`` is bolted to
  it at the mount; base_link and every link fixed to it are part of body 0 (the satellite body),
  whose CoM is therefore slightly off the origin.
* **Inertial axes**: a non-rotating frame whose origin is the satellite CoM at the start (the same
  convention as the planar model); the system CoM ``com`` is fixed in it.
* **Attitude**: a unit quaternion ε = (w, x, y, z), Hamilton convention, scalar first, that rotates
  satellite axes into inertial axes: v_inertial = R(ε) v_satellite.  With ω the satellite angular
  velocity in satellite axes, ε̇ = ½ ε ⊗ (0, ω).
* **Spatial vectors** are written at the satellite origin in satellite axes, linear part first:
  a twist (v, ω) with v the velocity of the (body point at the) origin, a wrench (f, n) with n the
  moment about the origin.  A body's spatial inertia there is (m, h = m c, J) with c its CoM and
  J its rotational inertia about the origin; it maps a twist to the momentum (m v + ω × h, h × v + J ω).
* **Joint axes**: body k's frame is its URDF joint frame; joint k turns (or slides) about its axis
  a_k.  Its motion subspace is S_k = (p_k × a_k, a_k) for a revolute joint through p_k and
  (a_k, 0) for a prismatic one.

Because every quantity is expressed in satellite axes, none of them depends on the attitude or the
satellite position: they are functions of the joint angles q alone.

The equations
-------------
* **Momentum.**  The satellite twist V0 = (v0, ω0) (satellite axes) and the joint rates give the
  momentum h = H_b V0 + H_bm q̇.  H_b is the composite spatial inertia of the whole system
  (mass M, first moment M r with r = r0g(q) the system CoM relative to the satellite origin,
  rotational inertia J about the origin) and column k of H_bm is C_k S_k, C_k the composite inertia of
  bodies k..n (the Umetani-Yoshida momentum maps).  Both are blocks of the (6+n) mass matrix.
* **Zero momentum** (the system starts at rest and no external force acts): with P_q, L_q the linear
  and angular rows of H_bm and I_g = J − M (|r|² 1 − r rᵀ) the system's inertia about its own
  CoM, ω0 = J_ω q̇ with J_ω = −I_g⁻¹ (L_q − r × P_q), and v0 = r × ω0 − P_q q̇ / M.
* **CoM reconstruction.**  The system CoM is fixed, so the satellite origin sits at
  r0 = com − R(ε) r0g(q).
* **Generalised Jacobian.**  The tip twist (linear velocity of the tip point, angular velocity) in
  inertial axes is R(ε) J*(q) q̇ with J* = J_m + [[1, −[p_e]×], [0, 1]] [J_v; J_ω], J_m the
  fixed-base Jacobian of the tip point p_e in satellite axes.
* **Reduced dynamics** (Routh reduction at zero momentum): H* = H_mm − H_bmᵀ H_b⁻¹ H_bm and
  H* q̈ + c* = τ, where c* = b_m − H_bmᵀ H_b⁻¹ b_b with b = (b_b, b_m) the velocity terms of the full
  system (a Newton-Euler pass with zero accelerations) at the zero-momentum satellite twist.  This is
  the same c* as the Christoffel symbols of H* give, but linear in n to build.
* **Full (6+n) system** (for verification): coordinates (r0 inertial, ε, q), velocities
  (v0, ω0 in satellite axes, q̇) as a free-flyer joint has them; M_full [V̇0; q̈] + b = (0, τ), solved
  by the same Schur complement.  A uniform field acceleration g (inertial axes) enters as a base
  acceleration −R(ε)ᵀ g.
* **Attitude along a joint path** is path dependent (non-holonomic): ``attitude_increment``
  integrates δ' = ½ δ ⊗ (0, J_ω(q(s)) (q1 − q0)) along the straight segment q(s) = q0 + s (q1 − q0),
  s in [0, 1], by RK4 steps (renormalised); then ε(q1) = ε(q0) ⊗ δ.
* **PVM extension** toward a seed (ε_s, q_s): pseudo-velocities ω_pv = G1 log(ε⁻¹ ⊗ ε_s) (the
  rotation vector of the shortest rotation, satellite axes) and q̇_pv = G1 (q_s − q), scaled down
  together so that no component exceeds vmax; the achievable joint rate minimising
  |J_ω θ̇ − ω_pv|² + |θ̇ − q̇_pv|² is θ̇* = (1 + J_ωᵀ J_ω)⁻¹ (q̇_pv + J_ωᵀ ω_pv); the torque
  u = Gu (θ̇* − q̇) (or Gu H* (θ̇* − q̇)) saturated at each joint's max torque, then RK4 with that
  constant torque.  direction = −1 (tree 2) flips both the pseudo-velocity and the torque and
  integrates backward in time, as in the planar model.

Node layout: X = (ε (4), q (n), ω (3), q̇ (n)); the ω entries are ignored on input (they are
recomputed from q̇) and filled in on output, for the planner's metric.
"""
from __future__ import annotations

import casadi as ca

from .nlp_blocks import generated_spatial_refine_functions
from .settings import ATTITUDE_STEPS, RK4_SUBSTEPS, SPATIAL_REFINE_KINDS, SPATIAL_SETTINGS
from .spatial_chain import Chain
from .spatial_math import (
    cholesky_solve,
    composite_matrix,
    cross,
    inertia_times,
    quat_conj,
    quat_matrix,
    quat_mul,
    rotation_vector,
    skew,
    sym_inv3,
)
from .spatial_spec import SpatialRobot

__all__ = ["FUNCTION_DOCS", "ATTITUDE_STEPS", "SETTINGS", "build_spatial_functions", "full_forward_dynamics_function",
           "NOT_SERIALIZED", "node_size"]

SETTINGS = SPATIAL_SETTINGS     # part of the cache key
# MX graphs the planner's C calls, and the refinement's compiled block (derived again from
# sat_rate_map where the planner needs it symbolically).
NOT_SERIALIZED = ("propagate", "extend_pvm", "attitude_increment", *SPATIAL_REFINE_KINDS)


def node_size(n: int) -> int:
    return 7 + 2 * n


# One line per generated function: what it computes (used in the C header and the binding).
FUNCTION_DOCS = {
    "sat_rate_map": "J_ω(q): satellite angular velocity (satellite axes) per joint rate, zero momentum (3 x n)",
    "sat_angular_velocity": "ω = J_ω(q) dq, the satellite angular velocity in satellite axes (3)",
    "sat_velocity": "velocity of the satellite CoM in inertial axes under zero momentum (3)",
    "sat_position": "satellite CoM in inertial axes from the CoM reconstruction, system CoM `com` (3)",
    "system_com": "system CoM in inertial axes relative to the satellite CoM (satellite CoM at the origin) (3)",
    "tip_pose": "tip point and orientation, inertial: [x, y, z, qw, qx, qy, qz] (7)",
    "tip_jacobian": "generalised Jacobian J*: tip (linear, angular) velocity in inertial axes per joint rate (6 x n)",
    "joint_positions": "rows: joint 1..n origins (body frame origins) and the tip point, inertial ((n+1) x 3)",
    "link_frames": "rows: satellite, bodies 1..n, tip frame: [position, rotation row-major], inertial ((n+2) x 12)",
    "reduced_inertia": "H*(q): Schur complement of the full mass matrix onto the joints (n x n)",
    "reduced_coriolis": "c*(q, dq) of the reduced dynamics H* ddq + c* = u",
    "forward_dynamics": "ddq of the reduced (zero-momentum) dynamics for joint torques u",
    "inverse_dynamics": "joint torques u for a joint acceleration ddq (reduced dynamics)",
    "full_mass_matrix": "mass matrix of the full (6+n) system, velocities (v0, ω0 satellite axes, dq)",
    "full_forward_dynamics": "(dv0, dω0, ddq) of the full system, torques u, uniform field acceleration acc (inertial)",
    "full_momentum": "linear momentum and angular momentum about the inertial origin, inertial axes (6)",
    "full_com": "system CoM of the full system, inertial (3)",
    "propagate": "RK4 with constant torque over signed dt: the states after each substep (S x (7+2n))",
    "extend_pvm": "PVM extension toward seed (quaternion, q); gains = (G1, Gu, dt, direction, vmax, inertia "
                  "scaling 0/1): saturated torque, then propagate (S x (7+2n), u)",
    "attitude_increment": "δ with ε(q1) = ε(q0) ⊗ δ along the straight joint path q0 -> q1 (quaternion, 4)",
    "pep_residual": "the PEP search's residual at a goal tip pose: tip position error and R(tip) - R(goal) "
                    "(12), and its Jacobian in q (12 x n)",
    "refine_attitude": "refinement NLP: the attitude defect of one segment, z = (q_k, e_k, q_k+1, e_k+1) "
                       "(modelgen.nlp_blocks.spatial_attitude_residual) (4)",
    "refine_attitude_jacobian": "refinement NLP: the nonzeros of that defect's Jacobian in z",
}


# ----------------------------------------------------------------------------------------------
# Small helpers (numeric constants are NumPy; symbolic values SX).


# ----------------------------------------------------------------------------------------------

def _full_accelerations(robot: SpatialRobot, Q, dQ, u, acc_field):
    """(v̇0, ω̇0, q̈) of the full (6+n) system at (Q, dQ) for torques u and a uniform field
    acceleration (inertial axes), by the Schur complement; also the chain and R(ε) it built."""
    fch = Chain(robot, Q[7:])
    fR = quat_matrix(Q[3:7])
    v0, dqf = dQ[:6], dQ[6:]
    a_field = ca.vertcat(-(fR.T @ acc_field), ca.DM.zeros(3))
    c_full, bb = fch.schur_bias(v0, dqf, a_field)
    ddq_full = cholesky_solve(fch.reduced_inertia(), u - c_full)
    dv0 = -fch.base_solve(bb + fch.Hbm @ ddq_full)
    return ca.vertcat(dv0, ddq_full), fch, fR


def full_forward_dynamics_function(robot: SpatialRobot) -> ca.Function:
    """``full_forward_dynamics`` alone, ``(Q, dQ, u, acc) -> ddQ`` in CasADi SX, the parameters of
    ``robot`` folded in: the same expression the generated model holds, built in well under a
    second, so a simulated plant with other masses and inertias needs no generated library."""
    n = robot.n
    Q, dQ, u, acc = ca.SX.sym("Q", 7 + n), ca.SX.sym("dQ", 6 + n), ca.SX.sym("u", n), ca.SX.sym("acc", 3)
    accel, _, _ = _full_accelerations(robot, Q, dQ, u, acc)
    return ca.Function(f"{robot.c_name}_full_forward_dynamics", [Q, dQ, u, acc], [ca.cse(ca.densify(accel))],
                       ["Q", "dQ", "u", "acc"], ["ddQ"])


def _pep_residual(name: str, tip_pose: ca.Function, e, q, com) -> ca.Function:
    """The residual of the PEP search (planner/search/pep_spatial.py) and its exact Jacobian in q:
    the tip position error and the rotation error R(tip) − R(goal), 9 entries, zero only at the
    goal attitude (a 3-entry vee form also vanishes at half turns).  Built on the generated
    tip_pose, called, as the search built it with CasADi until generator 14 with the goal and the
    CoM folded in as constants: it computes the same doubles."""
    goal_position, goal_quat = ca.SX.sym("goal_position", 3), ca.SX.sym("goal_quat", 4)
    pose = tip_pose(e, q, com)
    res = ca.vertcat(pose[:3] - goal_position, ca.vec(quat_matrix(pose[3:]) - quat_matrix(goal_quat)))
    return ca.Function(f"{name}_pep_residual", [e, q, com, goal_position, goal_quat],
                       [res, ca.densify(ca.jacobian(res, q))],
                       ["sat_quat", "q", "com", "goal_position", "goal_quat"], ["r", "J"])


def build_spatial_functions(robot: SpatialRobot) -> list[ca.Function]:
    """Every generated function of a spatial robot, named ``<robot>_<kind>``; parameters folded in."""
    n, name = robot.n, robot.c_name
    q, dq, ddq, u = (ca.SX.sym(s, n) for s in ("q", "dq", "ddq", "u"))
    e = ca.SX.sym("sat_quat", 4)
    com = ca.SX.sym("com", 3)
    ch = Chain(robot, q)
    R0 = quat_matrix(e)
    r_off = ch.r
    r0 = com - R0 @ r_off

    hstar = ch.reduced_inertia()
    cstar, _ = ch.reduced_bias(dq)
    accel = cholesky_solve(hstar, u - cstar)
    omega = ch.J_w @ dq

    # Tip: pose and the generalised Jacobian.
    tip_q = quat_mul(e, ch.tip_quaternion())
    tip = ca.vertcat(r0 + R0 @ ch.tip, tip_q)
    jm = ch.fixed_base_jacobian(ch.tip)
    jstar_lin = jm[:3, :] + ch.J_v - skew(ch.tip) @ ch.J_w
    jstar_ang = jm[3:, :] + ch.J_w
    jstar = ca.vertcat(R0 @ jstar_lin, R0 @ jstar_ang)

    points = ca.vertcat(*[(r0 + R0 @ ch.pos[k]).T for k in range(1, n + 1)], (r0 + R0 @ ch.tip).T)

    def frame_row(p, r):
        return ca.horzcat((r0 + R0 @ p).T, ca.reshape((R0 @ r).T, 1, 9))
    frames = ca.vertcat(frame_row(ca.DM.zeros(3), ca.DM.eye(3)),
                        *[frame_row(ch.pos[k], ch.rot[k]) for k in range(1, n + 1)],
                        frame_row(ch.tip, ch.tip_rot))

    # Full (6+n) system: Q = (r0, ε, q), dQ = (v0, ω0, dq), base velocities in satellite axes.
    Q = ca.SX.sym("Q", 7 + n)
    dQ = ca.SX.sym("dQ", 6 + n)
    acc_field = ca.SX.sym("acc", 3)
    mass_full = ca.vertcat(ca.horzcat(composite_matrix(ch.composite[0]), ch.Hbm),
                           ca.horzcat(ch.Hbm.T, ch.joint_inertia()))
    accel_full, fch, fR = _full_accelerations(robot, Q, dQ, u, acc_field)
    v0, dqf = dQ[:6], dQ[6:]
    h_sat = inertia_times(fch.composite[0], v0) + fch.Hbm @ dqf
    p_in = fR @ h_sat[:3]
    l_in = fR @ h_sat[3:] + cross(Q[:3], p_in)
    com_full = Q[:3] + fR @ fch.r

    # Reduced-state right-hand side and RK4 (an MX graph calling one SX function: one copy in C).
    z = ca.SX.sym("z", 4 + 2 * n)                   # (ε, q, dq)
    zq, zv = z[4:4 + n], z[4 + n:]
    zch = Chain(robot, zq)
    zc, _ = zch.reduced_bias(zv)
    zacc = cholesky_solve(zch.reduced_inertia(), u - zc)
    zw = zch.J_w @ zv
    f_rhs = ca.Function(f"{name}_rhs", [z, u], ca.cse([ca.vertcat(0.5 * quat_mul(z[:4], ca.vertcat(0, zw)), zv, zacc),
                                                       zw]), ["z", "u"], ["dz", "omega"])
    f_omega = ca.Function(f"{name}_omega", [q, dq], [ca.cse(omega)], ["q", "dq"], ["omega"])

    def rk4_states(node, torque, step_total):
        zz = ca.vertcat(node[:4 + n], node[7 + n:])
        h = step_total / RK4_SUBSTEPS
        rows = []
        k1, _ = f_rhs(zz, torque)
        for step in range(RK4_SUBSTEPS):
            k2 = f_rhs(zz + h / 2 * k1, torque)[0]
            k3 = f_rhs(zz + h / 2 * k2, torque)[0]
            k4 = f_rhs(zz + h * k3, torque)[0]
            zz = zz + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            zz = ca.vertcat(zz[:4] / ca.norm_2(zz[:4]), zz[4:])
            # A row's ω is what the next substep's k1 computes at the same state (the same
            # expression, J_ω(q) dq): only the last row evaluates f_omega.
            if step < RK4_SUBSTEPS - 1:
                k1, omega = f_rhs(zz, torque)
            else:
                omega = f_omega(zz[4:4 + n], zz[4 + n:])
            rows.append(ca.vertcat(zz[:4 + n], omega, zz[4 + n:]).T)
        return ca.vertcat(*rows)

    # PVM torque (SX), then the MX propagation.
    x0s = ca.SX.sym("x0", node_size(n))
    seeds = ca.SX.sym("seed", 4 + n)
    gains = ca.SX.sym("gains", 6)
    g1, gu, step, direction, vmax, by_inertia = (gains[i] for i in range(6))
    pch = Chain(robot, x0s[4:4 + n])
    rel = quat_mul(quat_conj(x0s[:4]), seeds[:4])
    w_pv = direction * g1 * rotation_vector(rel)
    q_pv = direction * g1 * (seeds[4:] - x0s[4:4 + n])
    pv = ca.vertcat(w_pv, q_pv)
    pv = pv * ca.fmin(1, vmax / ca.fmax(ca.mmax(ca.fabs(pv)), 1e-300))
    w_pv, q_pv = pv[:3], pv[3:]
    jw = pch.J_w
    y = q_pv + jw.T @ w_pv
    # (1 + JᵀJ)⁻¹ y = y − Jᵀ (1 + J Jᵀ)⁻¹ J y: a 3x3 solve instead of an n x n one.
    qdot_star = y - jw.T @ (sym_inv3(ca.DM.eye(3) + jw @ jw.T) @ (jw @ y))
    rate_error = qdot_star - x0s[7 + n:]
    shaped = by_inertia * (pch.reduced_inertia() @ rate_error) + (1 - by_inertia) * rate_error
    umax = ca.DM([l.max_torque for l in robot.links])
    torque = ca.fmin(ca.fmax(direction * gu * shaped, -umax), umax)
    f_torque = ca.Function(f"{name}_pvm_torque", [x0s, seeds, gains], [ca.cse(torque)],
                           ["x0", "seed", "gains"], ["u"])

    mx_x0, mx_u, mx_dt = ca.MX.sym("x0", node_size(n)), ca.MX.sym("u", n), ca.MX.sym("dt")
    mx_seed, mx_gains = ca.MX.sym("seed", 4 + n), ca.MX.sym("gains", 6)
    mx_torque = f_torque(mx_x0, mx_seed, mx_gains)
    propagate = ca.Function(f"{name}_propagate", [mx_x0, mx_u, mx_dt], [rk4_states(mx_x0, mx_u, mx_dt)],
                            ["x0", "u", "dt"], ["states"])
    extend = ca.Function(f"{name}_extend_pvm", [mx_x0, mx_seed, mx_gains],
                         [rk4_states(mx_x0, mx_torque, mx_gains[3] * mx_gains[2]), mx_torque],
                         ["x0", "seed", "gains"], ["states", "u"])

    # Attitude change along a straight joint segment (RK4 in the path parameter s).
    mq0, mq1 = ca.MX.sym("q0", n), ca.MX.sym("q1", n)
    dqs = mq1 - mq0
    delta = ca.MX(ca.DM([1.0, 0.0, 0.0, 0.0]))
    hs = 1.0 / ATTITUDE_STEPS
    w_prev = f_omega(mq0, dqs)
    for k in range(ATTITUDE_STEPS):
        w_mid = f_omega(mq0 + (k + 0.5) * hs * dqs, dqs)
        w_end = f_omega(mq0 + (k + 1) * hs * dqs, dqs)
        d1 = 0.5 * quat_mul(delta, ca.vertcat(0, w_prev))
        d2 = 0.5 * quat_mul(delta + hs / 2 * d1, ca.vertcat(0, w_mid))
        d3 = 0.5 * quat_mul(delta + hs / 2 * d2, ca.vertcat(0, w_mid))
        d4 = 0.5 * quat_mul(delta + hs * d3, ca.vertcat(0, w_end))
        delta = delta + hs / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
        delta = delta / ca.norm_2(delta)
        w_prev = w_end
    increment = ca.Function(f"{name}_attitude_increment", [mq0, mq1], [delta], ["q0", "q1"], ["delta"])

    d = ca.densify
    specs = {
        "sat_rate_map": ([q], ["q"], [ch.J_w], ["J_w"]),
        "sat_angular_velocity": ([q, dq], ["q", "dq"], [omega], ["omega"]),
        "sat_velocity": ([e, q, dq], ["sat_quat", "q", "dq"], [R0 @ (ch.J_v @ dq)], ["v_s"]),
        "sat_position": ([e, q, com], ["sat_quat", "q", "com"], [r0], ["r_s"]),
        "system_com": ([e, q], ["sat_quat", "q"], [R0 @ r_off], ["com"]),
        "tip_pose": ([e, q, com], ["sat_quat", "q", "com"], [tip], ["tip"]),
        "tip_jacobian": ([e, q], ["sat_quat", "q"], [jstar], ["J"]),
        "joint_positions": ([e, q, com], ["sat_quat", "q", "com"], [points], ["points"]),
        "link_frames": ([e, q, com], ["sat_quat", "q", "com"], [frames], ["frames"]),
        "reduced_inertia": ([q], ["q"], [hstar], ["H"]),
        "reduced_coriolis": ([q, dq], ["q", "dq"], [cstar], ["c"]),
        "forward_dynamics": ([q, dq, u], ["q", "dq", "u"], [accel], ["ddq"]),
        "inverse_dynamics": ([q, dq, ddq], ["q", "dq", "ddq"], [hstar @ ddq + cstar], ["u"]),
        "full_mass_matrix": ([q], ["q"], [mass_full], ["M"]),
        "full_forward_dynamics": ([Q, dQ, u, acc_field], ["Q", "dQ", "u", "acc"], [accel_full], ["ddQ"]),
        "full_momentum": ([Q, dQ], ["Q", "dQ"], [ca.vertcat(p_in, l_in)], ["PL"]),
        "full_com": ([Q], ["Q"], [com_full], ["com"]),
    }
    funcs = []
    for kind, (ins, in_names, outs, out_names) in specs.items():
        outs = [ca.cse(d(o)) for o in outs]
        funcs.append(ca.Function(f"{name}_{kind}", ins, outs, in_names, out_names))
    funcs += [propagate, extend, increment, _pep_residual(name, funcs[list(specs).index("tip_pose")], e, q, com)]
    funcs += generated_spatial_refine_functions(f"{name}_", funcs[list(specs).index("sat_rate_map")], n)
    assert [f.name()[len(name) + 1:] for f in funcs] == list(FUNCTION_DOCS)
    return funcs


