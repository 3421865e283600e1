"""Derive the planar free-floating satellite-manipulator model.

Two stages:

* :func:`derive_symbolic` (SymPy): kinematics relative to the satellite CoM, the CoM
  reconstruction (paper Eq. 15), the barycentric mass matrix of the reduced coordinates
  (Θ, θ) and the full (3+n)x(3+n) mass matrix of (x_s, y_s, Θ, θ).  Parameters are folded in.
* :func:`build_functions` (CasADi SX): everything that needs differentiation, linear solves
  or integration (Coriolis terms, forward/inverse dynamics, RK4 propagation, the PVM
  extension), and the list of ``casadi.Function`` objects that :mod:`modelgen.emit` prints.

With zero linear momentum the system CoM is fixed; every body's position is then
``r_sys + ρ_b(Θ, θ) − s(Θ, θ)`` with ρ_b the body's offset from the satellite CoM and
``s = Σ m_b ρ_b / M``.  The kinetic energy of the reduced coordinates is
``½ q̇ᵀ M_red(θ) q̇`` and zero angular momentum is its first row: ``M_red[0,:] q̇ = 0``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from .nlp_blocks import generated_refine_functions, generated_separation_functions
from .settings import GAUSS_POINTS, REFINE_KINDS, RK4_SUBSTEPS, SEPARATION_MAX_JOINTS
from .spec import Robot

__all__ = ["SymbolicModel", "derive_symbolic", "build_functions", "build_parametric_functions",
           "FUNCTION_DOCS", "PARAMETRIC_DOCS"]


@dataclass(frozen=True)
class SymbolicModel:
    """SymPy expressions of one robot, in the symbols ``sat_angle`` and ``q``."""
    sat_angle: sp.Symbol
    q: tuple[sp.Symbol, ...]
    points_rel: sp.Matrix     # (n+2)x2: satellite CoM, joints 1..n, tip, relative to the satellite CoM
    com_offset: sp.Matrix     # 2x1: s = Σ m_b ρ_b / M (system CoM minus satellite CoM)
    tip_angle: sp.Expr
    body_rel: tuple[sp.Matrix, ...]    # CoM offsets ρ_b from the satellite CoM, b = 0..n
    body_angle: tuple[sp.Expr, ...]    # absolute angle of each body
    mass_red: sp.Matrix       # (1+n)x(1+n) in (Θ, θ), evaluated at Θ = 0 (it does not depend on Θ)
    mass_full: sp.Matrix      # (3+n)x(3+n) in (x_s, y_s, Θ, θ)


def _rot(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a)], [sp.sin(a), sp.cos(a)]])


def _frame_vectors(robot: Robot) -> list[list[sp.Matrix]]:
    """w[b][k]: the constant vector, in frame k, on the way from the satellite CoM to body b's CoM."""
    n = robot.n
    w = [[sp.zeros(2, 1) for _ in range(n + 1)] for _ in range(n + 1)]
    for b in range(1, n + 1):
        w[b][0] = sp.Matrix(robot.satellite.mount)
        for k in range(1, b):
            w[b][k] = sp.Matrix([robot.links[k - 1].length, 0])
        w[b][b] = sp.Matrix(robot.links[b - 1].com)
    return w


def derive_symbolic(robot: Robot) -> SymbolicModel:
    n = robot.n
    th = sp.Symbol("sat_angle")
    q = sp.symbols(f"q1:{n + 1}")
    masses = [sp.Float(robot.satellite.mass)] + [sp.Float(l.mass) for l in robot.links]
    inertias = [sp.Float(robot.satellite.inertia)] + [sp.Float(l.inertia) for l in robot.links]
    total = sum(masses)

    angles = [th]
    for qi in q:
        angles.append(angles[-1] + qi)
    joints = [_rot(th) * sp.Matrix(robot.satellite.mount)]
    body_rel = [sp.zeros(2, 1)]
    for i, link in enumerate(robot.links):
        r = _rot(angles[i + 1])
        body_rel.append(joints[i] + r * sp.Matrix(link.com))
        joints.append(joints[i] + r * sp.Matrix([link.length, 0]))
    com_offset = sum((m * rho for m, rho in zip(masses, body_rel)), sp.zeros(2, 1)) / total
    points_rel = sp.Matrix.vstack(sp.zeros(1, 2), *[p.T for p in joints])

    # Barycentric mass matrix.  Body b sits at ρ_b − s = Σ_k R(φ_k) a_bk (k = 0..b frames), so
    # its velocity is Σ_k R(φ_k) J a_bk dφ_k and the kinetic energy is ½ dφᵀ D dφ with
    # D_kl = Σ_b m_b a_bkᵀ R(φ_l − φ_k) a_bl (+ I_k on the diagonal): only relative angles
    # appear, which keeps the expressions (and the generated C) small.  M_red = Eᵀ D E with
    # dφ = E (dΘ, dθ), E lower-triangular ones.
    frame_vecs = _frame_vectors(robot)            # w[b][k]: body b's offset carried by frame k
    s_k = [sum((masses[b] * frame_vecs[b][k] for b in range(n + 1)), sp.zeros(2, 1)) / total
           for k in range(n + 1)]
    d = sp.zeros(n + 1, n + 1)
    for k in range(n + 1):
        for l in range(k, n + 1):
            dot = cross = sp.Float(0)
            for b in range(n + 1):
                ak, al = frame_vecs[b][k] - s_k[k], frame_vecs[b][l] - s_k[l]
                dot += masses[b] * (ak[0] * al[0] + ak[1] * al[1])
                cross += masses[b] * (ak[0] * al[1] - ak[1] * al[0])
            rel = sum(q[k:l], sp.Integer(0))       # φ_l − φ_k
            d[k, l] = d[l, k] = sp.cos(rel) * dot - sp.sin(rel) * cross + (inertias[k] if k == l else 0)
    e = sp.Matrix(n + 1, n + 1, lambda i, j: 1 if j <= i else 0)
    mass_red = e.T * d * e

    # Full coordinates (x_s, y_s, Θ, θ): body b at r_s + ρ_b.
    qred = sp.Matrix([th, *q])
    mass_full = sp.zeros(n + 3, n + 3)
    for b in range(n + 1):
        jac = sp.Matrix.hstack(sp.eye(2), body_rel[b].jacobian(qred))
        e = sp.Matrix([[0, 0, 1] + [1 if j < b else 0 for j in range(n)]])
        mass_full += masses[b] * jac.T * jac + inertias[b] * e.T * e
    return SymbolicModel(sat_angle=th, q=tuple(q), points_rel=points_rel, com_offset=com_offset,
                         tip_angle=angles[-1], body_rel=tuple(body_rel), body_angle=tuple(angles),
                         mass_red=mass_red, mass_full=mass_full)


class _ToCasadi:
    """Translate SymPy expressions to CasADi SX, sharing repeated subtrees."""

    def __init__(self, symbols: dict):
        self.cache = dict(symbols)

    def __call__(self, e):
        if isinstance(e, sp.MatrixBase):
            return ca.vertcat(*[ca.horzcat(*[self(e[i, j]) for j in range(e.cols)]) for i in range(e.rows)])
        hit = self.cache.get(e)
        if hit is not None:
            return hit
        if e.is_Number:
            out = ca.SX(float(e))
        elif e.is_Add:
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out + self(a)
        elif e.is_Mul:
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out * self(a)
        elif e.is_Pow:
            base, ex = self(e.args[0]), e.args[1]
            out = 1 / base if ex == -1 else base * base if ex == 2 else base ** float(ex)
        elif isinstance(e, sp.sin):
            out = ca.sin(self(e.args[0]))
        elif isinstance(e, sp.cos):
            out = ca.cos(self(e.args[0]))
        else:
            raise NotImplementedError(f"no CasADi translation for {type(e).__name__}")
        self.cache[e] = out
        return out


# One line per generated function: what it computes (used in the C header and the binding).
FUNCTION_DOCS = {
    "sat_rate_map": "J_s(q): satellite angular rate per joint rate under zero momentum (1 x n)",
    "sat_rate": "zero-momentum satellite angular rate J_s(q) dq",
    "sat_position": "satellite CoM from the CoM reconstruction (Eq. 15) for system CoM `com`",
    "sat_velocity": "satellite CoM velocity (Eq. 16)",
    "tip_pose": "tip (x, y, angle)",
    "tip_jacobian": "d(tip x, y, angle)/dq at fixed satellite angle, with the CoM reconstruction (3 x n)",
    "dynamic_jacobian": "J_D: tip velocity per joint rate including the satellite's reaction (2 x n)",
    "joint_positions": "rows: satellite CoM, joints 1..n, tip ((n+2) x 2)",
    "reduced_inertia": "H*(q): Schur complement of the full mass matrix onto the joints (n x n)",
    "reduced_coriolis": "c*(q, dq) of the reduced dynamics H* ddq + c* = u",
    "forward_dynamics": "ddq of the reduced dynamics for joint torques u",
    "inverse_dynamics": "joint torques u for a joint acceleration ddq",
    "full_mass_matrix": "mass matrix of the full (3+n)-DoF system in (x_s, y_s, Θ, q)",
    "full_forward_dynamics": "ddQ of the full system for joint torques u and a uniform field acceleration acc",
    "full_momentum": "linear momentum (Px, Py) and angular momentum about the origin",
    "full_com": "system CoM of the full system",
    "propagate": "RK4 with constant torque over signed dt: the states after each substep (S x (2+2n))",
    "extend_pvm": "PVM extension toward a seed; gains = (G1, Gu, dt, direction, vmax, inertia scaling 0/1): "
                  "saturated torque, then propagate (S x (2+2n), u)",
    "pvm_torque": "the saturated torque of extend_pvm (Eqs. 22-24) toward a seed, for the same gains",
    "sat_angle_increment": "satellite-angle change along the straight joint path q0 -> q1 (line integral)",
    "refine_sat_angle": "refinement NLP: Θ_k+1 − Θ_k − sat_angle_increment(q_k, q_k+1) of z = (q_k, Θ_k, q_k+1, Θ_k+1)",
    "refine_sat_angle_jacobian": "refinement NLP: the nonzeros of that residual's Jacobian in z "
                                 "(modelgen.nlp_blocks.block_derivatives)",
    "refine_sat_angle_hessian": "refinement NLP: the nonzeros of the upper triangle of the Hessian of l times "
                                "that residual in z",
}


def build_functions(robot: Robot, sym: SymbolicModel | None = None) -> list[ca.Function]:
    """Every generated function, named ``<robot>_<kind>``; parameters folded in."""
    sym = sym or derive_symbolic(robot)
    n = robot.n
    th = ca.SX.sym("sat_angle")
    q = ca.SX.sym("q", n)
    conv = _ToCasadi({sym.sat_angle: th, **{s: q[i] for i, s in enumerate(sym.q)}})
    points_rel = conv(sym.points_rel)
    s_off = conv(sym.com_offset)
    tip_angle = conv(sym.tip_angle)
    mass_red = conv(sym.mass_red)
    mass_full_fn = ca.Function("mf", [th, q], [conv(sym.mass_full)])
    body_rel = [conv(b) for b in sym.body_rel]
    body_angle = [conv(a) for a in sym.body_angle]

    dq = ca.SX.sym("dq", n)
    ddq = ca.SX.sym("ddq", n)
    u = ca.SX.sym("u", n)
    com = ca.SX.sym("com", 2)
    dth = ca.SX.sym("dsat_angle")

    js = -mass_red[0, 1:] / mass_red[0, 0]
    hstar = mass_red[1:, 1:] + mass_red[1:, 0] @ js
    hstar = 0.5 * (hstar + hstar.T)
    # Reduced Coriolis term from the (1+n) Euler-Lagrange equations of (Θ, θ) with dΘ = J_s dq:
    # row 0 (angular momentum) eliminates ddΘ, leaving H* ddq + c* = u with
    # c* = b_m − M_m0 b_0 / M_00 (M_red does not depend on Θ, so only dq-derivatives enter).
    dth_free = ca.SX.sym("dth_free")         # dΘ as an independent velocity while differentiating
    dqred = ca.vertcat(dth_free, dq)
    kin = 0.5 * ca.dot(dqred, mass_red @ dqred)
    bias = ca.jacobian(mass_red @ dqred, q) @ dq - ca.vertcat(0, ca.gradient(kin, q))
    bias = ca.substitute(bias, dth_free, js @ dq)
    coriolis = bias[1:] - mass_red[1:, 0] * (bias[0] / mass_red[0, 0])
    accel = ca.solve(hstar, u - coriolis)
    f_js = ca.Function("js", [q], [js])
    f_acc = ca.Function("acc", [q, dq, u], [accel])

    tip_rel = points_rel[n + 1, :].T
    tip_xy = com - s_off + tip_rel
    tip = ca.vertcat(tip_xy, tip_angle)
    qred = ca.vertcat(th, q)
    d_tipxy = ca.jacobian(tip_rel - s_off, qred)
    v_s = -(ca.jacobian(s_off, qred) @ ca.vertcat(dth, dq))
    points = ca.repmat((com - s_off).T, n + 2, 1) + points_rel

    # Full (3+n) system: Q = (x_s, y_s, Θ, q).
    Q = ca.SX.sym("Q", n + 3)
    dQ = ca.SX.sym("dQ", n + 3)
    acc_field = ca.SX.sym("acc", 2)
    mass_full = mass_full_fn(Q[2], Q[3:])
    kin_full = 0.5 * ca.dot(dQ, mass_full @ dQ)
    bias_full = ca.jacobian(mass_full @ dQ, Q) @ dQ - ca.gradient(kin_full, Q)
    body_abs = [Q[:2] + ca.substitute(r, ca.vertcat(th, q), Q[2:]) for r in body_rel]
    body_ang = [ca.substitute(a, ca.vertcat(th, q), Q[2:]) for a in body_angle]
    masses = [robot.satellite.mass] + [l.mass for l in robot.links]
    inertias = [robot.satellite.inertia] + [l.inertia for l in robot.links]
    gen_force = ca.vertcat(ca.SX.zeros(3), u)
    momentum_lin = ca.SX.zeros(2)
    momentum_ang = ca.SX(0)
    com_full = ca.SX.zeros(2)
    for m, inertia, r, a in zip(masses, inertias, body_abs, body_ang):
        jac = ca.jacobian(r, Q)
        v = jac @ dQ
        gen_force += m * jac.T @ acc_field
        momentum_lin += m * v
        momentum_ang += m * (r[0] * v[1] - r[1] * v[0]) + inertia * ca.dot(ca.gradient(a, Q), dQ)
        com_full += m * r / robot.total_mass
    accel_full = ca.solve(mass_full, gen_force - bias_full)

    # RK4 propagation of the reduced state z = (Θ, q, dq) under constant torque.
    x0 = ca.SX.sym("x0", 2 + 2 * n)   # node layout (Θ, q, dΘ, dq); the dΘ entry is ignored

    # The right-hand side and the satellite rate of a state are SX functions; the RK4 below is an MX
    # graph that calls them, so the C holds one copy of the dynamics instead of 4 x RK4_SUBSTEPS
    # inlined ones (which made most of the compile time).  The arithmetic is the same, operation
    # for operation, as when it was inlined.
    zs, us = ca.SX.sym("z", 1 + 2 * n), ca.SX.sym("u", n)
    f_rhs = ca.Function(f"{robot.c_name}_rhs", [zs, us],
                        [ca.cse(ca.vertcat(f_js(zs[1:n + 1]) @ zs[n + 1:], zs[n + 1:],
                                           f_acc(zs[1:n + 1], zs[n + 1:], us)))], ["z", "u"], ["dz"])
    f_rate = ca.Function(f"{robot.c_name}_rate", [zs], [ca.cse(f_js(zs[1:n + 1]) @ zs[n + 1:])],
                         ["z"], ["dsat_angle"])

    def rk4_states(node, torque, step_total):
        z = ca.vertcat(node[:n + 1], node[n + 2:])
        h = step_total / RK4_SUBSTEPS
        rows = []
        k1 = f_rhs(z, torque)
        for step in range(RK4_SUBSTEPS):
            k2 = f_rhs(z + h / 2 * k1, torque)
            k3 = f_rhs(z + h / 2 * k2, torque)
            k4 = f_rhs(z + h * k3, torque)
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            # A row's satellite rate is the next substep's k1[0] (the same expression of the same
            # state): only the last row evaluates f_rate.
            last = step == RK4_SUBSTEPS - 1
            if not last:
                k1 = f_rhs(z, torque)
            rows.append(ca.vertcat(z[:n + 1], f_rate(z) if last else k1[0], z[n + 1:]).T)
        return ca.vertcat(*rows)

    # PVM (paper Eqs. 22-24): pseudo-velocity toward the seed, the achievable joint rate
    # closest to it in closed form, a saturated torque.  direction = -1 for tree 2.
    seed = ca.SX.sym("seed", 1 + n)
    gains = ca.SX.sym("gains", 6)     # G1, Gu, dt, direction, largest pseudo-velocity, inertia scaling
    g1, gu, step, direction, vmax, by_inertia = (gains[i] for i in range(6))
    qv_pv = direction * g1 * (seed - x0[:n + 1])
    # Scaled down (direction kept) so that no component exceeds vmax: node velocities stay in
    # the bounded velocity box that seeds are drawn from, so the metric's rate terms stay comparable.
    qv_pv = qv_pv * ca.fmin(1, vmax / ca.fmax(ca.mmax(ca.fabs(qv_pv)), 1e-300))
    a = f_js(x0[1:n + 1]).T
    rhs_pv = qv_pv[1:] + a * qv_pv[0]
    qdot_star = rhs_pv - a * (ca.dot(a, rhs_pv) / (1 + ca.dot(a, a)))   # (I + a aᵀ)⁻¹ by Sherman-Morrison
    umax = ca.DM([l.max_torque for l in robot.links])
    # Eq. 24, u = Gu (θ̇* − θ̇); with inertia scaling (by_inertia = 1) u = Gu H* (θ̇* − θ̇), which
    # makes the velocity correction per unit time the same for light and heavy joints.
    rate_error = qdot_star - x0[n + 2:]
    h_near = ca.substitute(hstar, q, x0[1:n + 1])
    shaped = by_inertia * (h_near @ rate_error) + (1 - by_inertia) * rate_error
    torque = ca.fmin(ca.fmax(direction * gu * shaped, -umax), umax)

    # Satellite-angle change along a straight joint segment: ∫ J_s(q(s)) (q1 - q0) ds.
    q0, q1 = ca.SX.sym("q0", n), ca.SX.sym("q1", n)
    nodes, weights = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    increment = sum(float(w) / 2 * (f_js(q0 + (float(x) + 1) / 2 * (q1 - q0)) @ (q1 - q0))
                    for x, w in zip(nodes, weights))

    d = ca.densify
    specs = {
        "sat_rate_map": ([q], ["q"], [js], ["J_s"]),
        "sat_rate": ([q, dq], ["q", "dq"], [js @ dq], ["dsat_angle"]),
        "sat_position": ([th, q, com], ["sat_angle", "q", "com"], [com - s_off], ["r_s"]),
        "sat_velocity": ([th, q, dth, dq], ["sat_angle", "q", "dsat_angle", "dq"], [v_s], ["v_s"]),
        "tip_pose": ([th, q, com], ["sat_angle", "q", "com"], [tip], ["tip"]),
        "tip_jacobian": ([th, q], ["sat_angle", "q"],
                         [ca.vertcat(ca.jacobian(tip_rel - s_off, q), ca.SX.ones(1, n))], ["J"]),
        "dynamic_jacobian": ([th, q], ["sat_angle", "q"], [d_tipxy[:, 1:] + d_tipxy[:, 0] @ js], ["J_D"]),
        "joint_positions": ([th, q, com], ["sat_angle", "q", "com"], [points], ["points"]),
        "reduced_inertia": ([q], ["q"], [hstar], ["H"]),
        "reduced_coriolis": ([q, dq], ["q", "dq"], [coriolis], ["c"]),
        "forward_dynamics": ([q, dq, u], ["q", "dq", "u"], [accel], ["ddq"]),
        "inverse_dynamics": ([q, dq, ddq], ["q", "dq", "ddq"], [hstar @ ddq + coriolis], ["u"]),
        "full_mass_matrix": ([Q], ["Q"], [mass_full], ["M"]),
        "full_forward_dynamics": ([Q, dQ, u, acc_field], ["Q", "dQ", "u", "acc"], [accel_full], ["ddQ"]),
        "full_momentum": ([Q, dQ], ["Q", "dQ"], [ca.vertcat(momentum_lin, momentum_ang)], ["PL"]),
        "full_com": ([Q], ["Q"], [com_full], ["com"]),
        "propagate": None,      # MX graphs, below
        "extend_pvm": None,
        "pvm_torque": None,     # the very function extend_pvm calls (the lane extension calls it too)
        "sat_angle_increment": ([q0, q1], ["q0", "q1"], [increment], ["dsat_angle"]),
    }
    f_torque = ca.Function(f"{robot.c_name}_pvm_torque", [x0, seed, gains], [ca.cse(torque)],
                           ["x0", "seed", "gains"], ["u"])
    mx_x0, mx_u, mx_dt = ca.MX.sym("x0", 2 + 2 * n), ca.MX.sym("u", n), ca.MX.sym("dt")
    mx_seed, mx_gains = ca.MX.sym("seed", 1 + n), ca.MX.sym("gains", 6)
    mx_torque = f_torque(mx_x0, mx_seed, mx_gains)
    graphs = {
        "propagate": ca.Function(f"{robot.c_name}_propagate", [mx_x0, mx_u, mx_dt],
                                 [rk4_states(mx_x0, mx_u, mx_dt)], ["x0", "u", "dt"], ["states"]),
        "extend_pvm": ca.Function(f"{robot.c_name}_extend_pvm", [mx_x0, mx_seed, mx_gains],
                                  [rk4_states(mx_x0, mx_torque, mx_gains[3] * mx_gains[2]), mx_torque],
                                  ["x0", "seed", "gains"], ["states", "u"]),
        "pvm_torque": f_torque,
    }
    assert set(specs) | set(REFINE_KINDS) == set(FUNCTION_DOCS)
    funcs = []
    for kind, spec in specs.items():
        if spec is None:
            funcs.append(graphs[kind])
            continue
        ins, in_names, outs, out_names = spec
        outs = [ca.cse(d(o)) for o in outs]
        funcs.append(ca.Function(f"{robot.c_name}_{kind}", ins, outs, in_names, out_names))
    # The refinement's satellite-angle block, from the very function the planner deserialises.
    increment_fn = funcs[list(specs).index("sat_angle_increment")]
    funcs = funcs + generated_refine_functions(f"{robot.c_name}_", increment_fn, n)
    if n <= SEPARATION_MAX_JOINTS:      # its separation blocks, from the joint_positions the planner deserialises
        points_fn = funcs[list(specs).index("joint_positions")]
        funcs += generated_separation_functions(f"{robot.c_name}_", points_fn, [link.length for link in robot.links],
                                                robot.satellite.size)
    return funcs


PARAMETRIC_DOCS = {
    "full_forward_dynamics_params": "ddQ of the full system for torques u, a uniform field acceleration acc and "
                                    "the bodies' masses and inertias as inputs (satellite, links 1..n)",
}
"""Functions with the inertial parameters as inputs: serialised for CasADi only, not compiled.  The
test bed's plant with parameter errors evaluates them, so nothing is derived at run time."""


def build_parametric_functions(robot: Robot, sym: SymbolicModel | None = None) -> list[ca.Function]:
    """The :data:`PARAMETRIC_DOCS` functions: the full (3+n) equations with masses and inertias as
    inputs.  Body positions relative to the satellite CoM depend on the geometry only, so the
    mass matrix is Σ_b m_b J_bᵀ J_b + I_b e_b e_bᵀ (J_b the Jacobian of body b's CoM position,
    e_b that of its absolute angle) and the bias its Christoffel terms."""
    sym = sym or derive_symbolic(robot)
    n = robot.n
    th, q = ca.SX.sym("sat_angle"), ca.SX.sym("q", n)
    conv = _ToCasadi({sym.sat_angle: th, **{s: q[i] for i, s in enumerate(sym.q)}})
    Q, dQ = ca.SX.sym("Q", n + 3), ca.SX.sym("dQ", n + 3)
    u, acc = ca.SX.sym("u", n), ca.SX.sym("acc", 2)
    mass, inertia = ca.SX.sym("mass", n + 1), ca.SX.sym("inertia", n + 1)
    reduced = ca.vertcat(th, q)
    mass_matrix = ca.SX.zeros(n + 3, n + 3)
    force = ca.vertcat(ca.SX.zeros(3), u)
    for b, (rel, angle) in enumerate(zip(sym.body_rel, sym.body_angle)):
        position = Q[:2] + ca.substitute(conv(rel), reduced, Q[2:])
        jac = ca.jacobian(position, Q)
        rate = ca.gradient(ca.substitute(conv(angle), reduced, Q[2:]), Q)
        mass_matrix += mass[b] * (jac.T @ jac) + inertia[b] * (rate @ rate.T)
        force += mass[b] * jac.T @ acc
    kinetic = 0.5 * ca.dot(dQ, mass_matrix @ dQ)
    bias = ca.jacobian(mass_matrix @ dQ, Q) @ dQ - ca.gradient(kinetic, Q)
    accel = ca.solve(mass_matrix, force - bias)
    return [ca.Function(f"{robot.c_name}_full_forward_dynamics_params", [Q, dQ, u, acc, mass, inertia],
                        [ca.cse(ca.densify(accel))], ["Q", "dQ", "u", "acc", "mass", "inertia"], ["ddQ"])]
