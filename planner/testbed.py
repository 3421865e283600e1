"""The simulated air-bearing test bed (paper Sec. 4.4, Tables VIII-IX): a planned joint trajectory
executed by joint PID position control on the full, unreduced (3+n)-DoF dynamics.

The plant
    ``full_forward_dynamics(Q, dQ, u, acc)`` of the robot (Q = (x_s, y_s, Θ, θ)), started at rest
    at the trajectory's first row; ``acc`` is a uniform field acceleration, which is exactly what
    a tilted table does to every air bearing.  The torque is held constant between control ticks
    (zero-order hold) and the plant is integrated over each tick by ``substeps`` classical RK4
    steps unrolled into one CasADi function (``tick_integrator``).
The controller
    per joint, at ``control_rate`` (100 Hz as on the test bed): an encoder reading quantised to
    ``encoder_resolution``, a backward-difference rate through a first-order low-pass, and
    u = Kp e + Ki ∫e + Kd ė (+ the planned inverse-dynamics torque with ``feedforward``),
    saturated at the link's ``max_torque``, integration stopped while saturated (anti-windup).
    The gains put the three closed-loop poles of each joint, taken as a rigid inertia J_i (the
    nominal reduced inertia H*_ii at the start configuration), at s = -bandwidth:
    Kp = 3 J ω², Ki = J ω³, Kd = 3 J ω.  The controller knows only the nominal robot.
Disturbances (drawn per run from a generator; see :func:`draw_disturbance`)
    drift: a uniform acceleration, by default the paper's 1e-4 m/s² in its stated direction
    ("negative X and positive Y", 135°; a table tilt is a property of the set-up, not of a run),
    optionally a uniform random direction per run; mass and inertia errors of every body, the
    satellite included, uniform within ± the given percentage (default ±5 % and ±10 %, the order
    of a pendulum identification's accuracy): the plant's robot differs from the robot file that
    the controller and the planner used; encoder quantisation, by default one count of a 16-bit
    encoder (2π/2¹⁶ = 9.6e-5 rad).

A uniform field does not change the motion relative to the system CoM (the equivalence
principle holds for the full equations, and the joint controller sees only joint angles), so
drift adds exactly ½ a t² to every position: the paper corrected its marker data for this; here
``--drift 0`` gives the corrected numbers.

Pure computation: files are :mod:`planner.cli_simulate`'s job.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from modelgen.spec import Robot

from .collision import TOUCH, CollisionChecker
from .model import Model

__all__ = ["ENCODER_16BIT", "PAPER_DRIFT", "PAPER_DRIFT_DIRECTION_DEG", "SimulationOptions", "PlannedTrajectory",
           "Disturbance", "RunResult", "draw_disturbance", "perturbed_robot", "plant_dynamics",
           "tick_integrator", "pid_gains", "run_generator", "simulate_run", "summarise"]

ENCODER_16BIT = 2.0 * math.pi / 2 ** 16
"""rad: one count of a 16-bit absolute encoder on the joint axis (9.59e-5 rad)."""
PAPER_DRIFT = 1e-4
"""m/s²: the table-tilt drift the paper corrected its measurements for (Sec. 4.4)."""
PAPER_DRIFT_DIRECTION_DEG = 135.0
"""The paper's drift direction, "negative X and positive Y", taken as the diagonal."""


@dataclass(frozen=True)
class SimulationOptions:
    """Everything a test-bed run depends on besides the robot, the scenario and the plan."""
    drift: float = PAPER_DRIFT                  # m/s², magnitude of the uniform field acceleration
    drift_direction_deg: float | None = PAPER_DRIFT_DIRECTION_DEG   # None: uniform random per run
    mass_error_percent: float = 5.0             # plant masses uniform in nominal·(1 ± p/100), every body
    inertia_error_percent: float = 10.0         # the same for the moments of inertia
    encoder_resolution: float = ENCODER_16BIT   # rad; 0 reads the exact joint angle
    control_rate: float = 100.0                 # Hz of the joint controllers (and of the recorded states)
    bandwidth: float = 10.0                     # rad/s, triple closed-loop pole of each joint's PID loop
    rate_filter_hz: float = 20.0                # cut-off of the low-pass on the encoder-difference rate
    feedforward: bool = False                   # add the planned inverse-dynamics torque (nominal model)
    settle: float = 0.0                         # s of holding the final reference after the trajectory
    substeps: int = 2                           # RK4 steps of the plant per control period (5 ms)

    def __post_init__(self):
        def check(name, ok, expected):
            if not ok:
                raise ValueError(f"SimulationOptions.{name}: expected {expected}, got {getattr(self, name)!r}")
        finite = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        check("drift", finite(self.drift) and self.drift >= 0, "a non-negative number (m/s²)")
        check("drift_direction_deg", self.drift_direction_deg is None or finite(self.drift_direction_deg),
              "a number (deg) or None (random per run)")
        for name in ("mass_error_percent", "inertia_error_percent"):
            v = getattr(self, name)
            check(name, finite(v) and 0 <= v < 100, "a percentage in [0, 100)")
        check("encoder_resolution", finite(self.encoder_resolution) and self.encoder_resolution >= 0,
              "a non-negative number (rad)")
        for name in ("control_rate", "bandwidth", "rate_filter_hz"):
            v = getattr(self, name)
            check(name, finite(v) and v > 0, "a positive number")
        check("settle", finite(self.settle) and self.settle >= 0, "a non-negative number (s)")
        check("substeps", isinstance(self.substeps, int) and not isinstance(self.substeps, bool)
              and 1 <= self.substeps <= 1000, "an integer in [1, 1000]")
        check("feedforward", isinstance(self.feedforward, bool), "true or false")

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class PlannedTrajectory:
    """The columns of trajectory.csv that the test bed uses (DESIGN.md §4)."""
    t: np.ndarray               # (T,) s, strictly increasing
    sat_angle: np.ndarray       # (T,)
    q: np.ndarray               # (T, n)
    sat_position: np.ndarray    # (T, 2)
    tip: np.ndarray             # (T, 3) x, y, angle

    @classmethod
    def from_trajectory(cls, traj) -> "PlannedTrajectory":
        """From a :class:`planner.trajectory.Trajectory` (what ``planner.api.plan`` returns)."""
        return cls(t=np.asarray(traj.t, float), sat_angle=np.asarray(traj.sat_angle, float),
                   q=np.asarray(traj.q, float), sat_position=np.asarray(traj.sat_position, float),
                   tip=np.asarray(traj.tip, float))


@dataclass(frozen=True)
class Disturbance:
    """What one run's plant differs by from the nominal, noise-free test bed."""
    drift: tuple[float, float]              # m/s², the field acceleration vector
    mass_factors: tuple[float, ...]         # satellite, links 1..n: plant mass / nominal mass
    inertia_factors: tuple[float, ...]

    @property
    def nominal_parameters(self) -> bool:
        return all(f == 1.0 for f in self.mass_factors + self.inertia_factors)


@dataclass(frozen=True)
class RunResult:
    """One executed run: recorded states at the control ticks and the figures of Tables VIII-IX."""
    index: int
    t: np.ndarray               # (K+1,)
    states: np.ndarray          # (K+1, 2(n+3)): Q = (x_s, y_s, Θ, θ), then dQ
    torque: np.ndarray          # (K+1, n) applied (saturated) torque from each tick on; last row repeats
    reference_q: np.ndarray     # (K+1, n) the joint reference at the ticks
    tip: np.ndarray             # (K+1, 3) executed tip pose
    planned_tip: np.ndarray     # (K+1, 3) the plan's tip at the same times
    metrics: dict               # final values, errors, clearance, tracking, parameters, timing


# --------------------------------------------------------------------------------------------
# Disturbances and the plant.

def run_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of run ``index`` of a campaign with ``seed``: runs are independent and each
    can be reproduced alone."""
    return np.random.default_rng([int(seed), int(index)])


def draw_disturbance(robot: Robot, options: SimulationOptions, rng: np.random.Generator) -> Disturbance:
    """Always the same draws in the same order (direction, n+1 mass, n+1 inertia variates), so a
    seed gives the same relative errors whatever the percentages and direction mode are."""
    bodies = robot.n + 1
    angle = rng.uniform(0.0, 2.0 * math.pi)
    mass_u, inertia_u = rng.uniform(-1.0, 1.0, bodies), rng.uniform(-1.0, 1.0, bodies)
    mass_e, inertia_e = options.mass_error_percent / 100.0, options.inertia_error_percent / 100.0
    if options.drift_direction_deg is not None:
        angle = math.radians(options.drift_direction_deg)
    drift = (options.drift * math.cos(angle), options.drift * math.sin(angle))
    return Disturbance(drift=drift,
                       mass_factors=tuple(float(v) for v in 1.0 + mass_e * mass_u),
                       inertia_factors=tuple(float(v) for v in 1.0 + inertia_e * inertia_u))


def perturbed_robot(robot: Robot, disturbance: Disturbance) -> Robot:
    """The plant's robot: masses and inertias scaled, geometry unchanged.  Its ``sha256`` is a hash
    of the nominal file's hash and the factors (it names these parameters, not a file)."""
    mf, jf = disturbance.mass_factors, disturbance.inertia_factors
    sat = dataclasses.replace(robot.satellite, mass=robot.satellite.mass * mf[0],
                              inertia=robot.satellite.inertia * jf[0])
    links = tuple(dataclasses.replace(link, mass=link.mass * mf[i + 1], inertia=link.inertia * jf[i + 1])
                  for i, link in enumerate(robot.links))
    key = hashlib.sha256(repr((robot.sha256, mf, jf)).encode()).hexdigest()
    return dataclasses.replace(robot, satellite=sat, links=links, sha256=key)


def plant_dynamics(model: Model, disturbance: Disturbance):
    """The plant's ``full_forward_dynamics`` as a ``casadi.Function``.

    Nominal parameters: the model's own serialised function (the expression the compiled C was
    generated from).  Perturbed parameters: the robot's masses and inertias are folded into the
    generated expressions, so a perturbed plant is re-derived: ``modelgen.derive.build_functions``
    (SymPy + CasADi, ~0.5 s, no C compilation) and evaluated in CasADi's virtual machine.
    Compiling it instead (``modelgen.build``, 3-4 s) would pay off only after ~10 s of simulated
    VM time per parameter set, and every run draws a new set.  SymPy is imported only here.
    """
    if disturbance.nominal_parameters:
        return model.casadi("full_forward_dynamics")
    from modelgen.derive import build_functions

    robot = perturbed_robot(model.robot, disturbance)
    name = f"{robot.c_name}_full_forward_dynamics"
    return next(f for f in build_functions(robot) if f.name() == name)


def tick_integrator(dynamics, n: int, period: float, substeps: int):
    """casadi.Function ``(x, u, acc) -> x`` over one control period: ``substeps`` RK4 steps with the
    torque held (x = (Q, dQ), 2(n+3) numbers).  One call per tick keeps the Python overhead to
    ~50 us; the VM costs ~2 ns per instruction (~8000 per RK4 step for n = 3)."""
    import casadi as ca

    size = n + 3
    x = ca.SX.sym("x", 2 * size)
    u = ca.SX.sym("u", n)
    acc = ca.SX.sym("acc", 2)
    h = period / substeps

    def rhs(z):
        return ca.vertcat(z[size:], dynamics(z[:size], z[size:], u, acc))

    z = x
    for _ in range(substeps):
        k1 = rhs(z)
        k2 = rhs(z + h / 2 * k1)
        k3 = rhs(z + h / 2 * k2)
        k4 = rhs(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant_tick", [x, u, acc], [z], ["x", "u", "acc"], ["x_next"])


def pid_gains(model: Model, q0, bandwidth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Kp, Ki, Kd) per joint: closed-loop poles of J s³ + Kd s² + Kp s + Ki at s = -bandwidth (triple),
    J = the nominal reduced inertia's diagonal at ``q0``."""
    inertia = np.diag(np.asarray(model.reduced_inertia(np.asarray(q0, float)), dtype=float)).copy()
    w = float(bandwidth)
    return 3.0 * inertia * w ** 2, inertia * w ** 3, 3.0 * inertia * w


# --------------------------------------------------------------------------------------------
# One run.

def _wrap(a):
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def _reference(planned: PlannedTrajectory, times: np.ndarray):
    """Joint reference, its rate and acceleration at ``times`` (a cubic spline through the plan's
    samples, clamped at rest at both ends; held at the final sample after it)."""
    spline = CubicSpline(planned.t, planned.q, bc_type="clamped")
    inside = np.minimum(times, planned.t[-1])
    q, dq, ddq = spline(inside), spline(inside, 1), spline(inside, 2)
    after = times > planned.t[-1]
    dq[after], ddq[after] = 0.0, 0.0
    return q, dq, ddq


def _planned_tip_at(planned: PlannedTrajectory, times: np.ndarray) -> np.ndarray:
    inside = np.minimum(times, planned.t[-1])
    angle = np.unwrap(planned.tip[:, 2])
    return np.column_stack([np.interp(inside, planned.t, planned.tip[:, 0]),
                            np.interp(inside, planned.t, planned.tip[:, 1]),
                            np.interp(inside, planned.t, angle)])


def body_points(model: Model, sat_angle: np.ndarray, q: np.ndarray, sat_position: np.ndarray) -> np.ndarray:
    """(K, n+2, 2) satellite CoM, joints, tip, placed by the satellite CoM's position (geometry is
    never perturbed: the points relative to the satellite CoM need no masses)."""
    zero = np.zeros(2)
    rel = model.fn["joint_positions"].batch(sat_angle, q, zero) - \
        model.fn["sat_position"].batch(sat_angle, q, zero)[:, None, :]
    return rel + np.asarray(sat_position)[:, None, :]


def _points(model: Model, states: np.ndarray) -> np.ndarray:
    """body_points of the plant's states (x_s, y_s, Θ, θ, ...)."""
    return body_points(model, states[:, 2], states[:, 3:3 + model.n], states[:, :2])


def simulate_run(model: Model, scenario, planned: PlannedTrajectory, options: SimulationOptions,
                 disturbance: Disturbance, index: int = 0, plant=None) -> RunResult:
    """Execute ``planned`` once on the plant that ``disturbance`` describes.

    ``plant`` may pass a ready :func:`tick_integrator` (it must match the disturbance's
    parameters and the options' rate and substeps); by default it is built here.
    """
    t_wall = time.perf_counter()
    n, robot = model.n, model.robot
    if planned.q.ndim != 2 or planned.q.shape[1] != n:
        raise ValueError(f"planned trajectory has {planned.q.shape[-1]} joints, the robot {robot.path} has {n}")
    period = 1.0 / options.control_rate
    end = float(planned.t[-1]) + options.settle
    ticks = int(round((end - planned.t[0]) / period))
    times = planned.t[0] + period * np.arange(ticks + 1)
    q_ref, dq_ref, ddq_ref = _reference(planned, times)
    feedforward = (model.fn["inverse_dynamics"].batch(q_ref, dq_ref, ddq_ref) if options.feedforward
                   else np.zeros((ticks + 1, n)))
    kp, ki, kd = pid_gains(model, planned.q[0], options.bandwidth)
    u_max = np.array([link.max_torque for link in robot.links])
    res = options.encoder_resolution
    quantise = (lambda q: res * np.round(q / res)) if res > 0 else (lambda q: q)
    # First-order low-pass of the rate estimate, discretised exactly at the tick period.
    alpha = 1.0 - math.exp(-2.0 * math.pi * options.rate_filter_hz * period)

    t_build = time.perf_counter()
    if plant is None:
        plant = tick_integrator(plant_dynamics(model, disturbance), n, period, options.substeps)
    build_s = time.perf_counter() - t_build

    x = np.concatenate([planned.sat_position[0], [planned.sat_angle[0]], planned.q[0], np.zeros(n + 3)])
    acc = np.asarray(disturbance.drift, dtype=float)
    states = np.empty((ticks + 1, x.size))
    torque = np.empty((ticks + 1, n))
    integral, rate = np.zeros(n), np.zeros(n)
    previous = quantise(x[3:3 + n])
    saturated_ticks = 0
    t_loop = time.perf_counter()
    for k in range(ticks + 1):
        states[k] = x
        measured = quantise(x[3:3 + n])
        rate += alpha * ((measured - previous) / period - rate)
        previous = measured
        error = q_ref[k] - measured
        demand = kp * error + ki * integral + kd * (dq_ref[k] - rate) + feedforward[k]
        u = np.clip(demand, -u_max, u_max)
        clipped = u != demand
        saturated_ticks += bool(clipped.any())
        # Anti-windup: no integration where the output is saturated and the error pushes further.
        integral += np.where(clipped & (np.sign(error) == np.sign(demand)), 0.0, error * period)
        torque[k] = u
        if k < ticks:
            x = plant(x, u, acc).full().ravel()
            if not np.all(np.isfinite(x)):
                raise FloatingPointError(f"run {index}: the plant state is not finite at t = {times[k + 1]:.3f} s")
    loop_s = time.perf_counter() - t_loop

    points = _points(model, states)
    tip = np.column_stack([points[:, -1], np.unwrap(states[:, 2] + states[:, 3:3 + n].sum(axis=1))])
    planned_tip = _planned_tip_at(planned, times)
    checker = CollisionChecker(robot, scenario.obstacles, scenario.margin)
    clearance = checker.clearance(states[:, 2], points) if scenario.obstacles else np.full(len(times), np.inf)
    # The planner's validity on the executed points (not the compiled kernel: it places the bodies by
    # the nominal CoM reconstruction, which drift and parameter errors no longer obey).
    valid = bool(np.all(checker.valid_points(states[:, 2], points))
                 and np.all(checker.within_limits(states[:, 3:3 + n])))
    metrics = _metrics(scenario, planned, disturbance, states, tip, planned_tip, clearance, q_ref,
                       saturated_ticks / (ticks + 1))
    metrics["valid"] = valid
    metrics.update(index=int(index), plant_build_s=build_s, loop_s=loop_s, wall_time_s=time.perf_counter() - t_wall)
    return RunResult(index=int(index), t=times, states=states, torque=torque, reference_q=q_ref, tip=tip,
                     planned_tip=planned_tip, metrics=metrics)


def _metrics(scenario, planned, disturbance, states, tip, planned_tip, clearance, q_ref,
             saturated_fraction) -> dict:
    n = q_ref.shape[1]
    goal = scenario.goal
    final_tip, final_sat = tip[-1], float(states[-1, 2])
    plan_tip, plan_sat = planned.tip[-1], float(planned.sat_angle[-1])
    joint_error = states[:, 3:3 + n] - q_ref
    lo, hi = goal.sat_angle_range
    min_clearance = float(np.min(clearance))
    return {
        "final": {"tip_x_m": float(final_tip[0]), "tip_y_m": float(final_tip[1]),
                  "tip_angle_rad": float(_wrap(final_tip[2])), "sat_angle_rad": final_sat,
                  "sat_x_m": float(states[-1, 0]), "sat_y_m": float(states[-1, 1])},
        # Errors are executed minus desired; angles signed and wrapped to [-π, π).
        "goal_error": {"tip_position_m": float(np.hypot(*(final_tip[:2] - np.asarray(goal.tip_position)))),
                       "tip_dx_m": float(final_tip[0] - goal.tip_position[0]),
                       "tip_dy_m": float(final_tip[1] - goal.tip_position[1]),
                       "tip_angle_rad": float(_wrap(final_tip[2] - goal.tip_angle)),
                       "sat_angle_in_range": bool(lo <= final_sat <= hi)},
        "reference_error": {"tip_position_m": float(np.hypot(*(final_tip[:2] - plan_tip[:2]))),
                            "tip_angle_rad": float(_wrap(final_tip[2] - plan_tip[2])),
                            "sat_angle_rad": float(_wrap(final_sat - plan_sat)),
                            "max_tip_deviation_m": float(np.hypot(*(tip[:, :2] - planned_tip[:, :2]).T).max())},
        "min_clearance_m": min_clearance,
        "collision": bool(min_clearance <= TOUCH),
        "margin_violated": bool(min_clearance < scenario.margin),
        "tracking": {"max_joint_error_rad": float(np.abs(joint_error).max()),
                     "final_joint_error_rad": np.abs(joint_error[-1]).tolist(),
                     "saturated_fraction": float(saturated_fraction)},
        "disturbance": {"drift_m_s2": list(disturbance.drift), "mass_factors": list(disturbance.mass_factors),
                        "inertia_factors": list(disturbance.inertia_factors)},
    }


# --------------------------------------------------------------------------------------------

SUMMARY_FIELDS = {
    "goal_tip_position_error_m": ("goal_error", "tip_position_m"),
    "goal_tip_angle_error_rad": ("goal_error", "tip_angle_rad"),
    "reference_tip_position_error_m": ("reference_error", "tip_position_m"),
    "reference_tip_angle_error_rad": ("reference_error", "tip_angle_rad"),
    "reference_sat_angle_error_rad": ("reference_error", "sat_angle_rad"),
    "final_sat_angle_rad": ("final", "sat_angle_rad"),
    "min_clearance_m": ("min_clearance_m",),
    "max_joint_error_rad": ("tracking", "max_joint_error_rad"),
}


def _field(metrics: dict, path: tuple) -> float:
    value = metrics
    for key in path:
        value = value[key]
    return float(value)


def summarise(metrics: list[dict]) -> dict:
    """min / mean / max over the runs of the figures of Tables VIII-IX, plus counts."""
    out = {}
    for name, path in SUMMARY_FIELDS.items():
        values = np.array([_field(m, path) for m in metrics])
        out[name] = {"min": float(values.min()), "mean": float(values.mean()), "max": float(values.max())}
    out["runs"] = len(metrics)
    out["collisions"] = int(sum(m["collision"] for m in metrics))
    out["margin_violations"] = int(sum(m["margin_violated"] for m in metrics))
    out["invalid"] = int(sum(not m["valid"] for m in metrics))
    out["sat_angle_in_range"] = int(sum(m["goal_error"]["sat_angle_in_range"] for m in metrics))
    return out
