"""Potential end positions of a spatial robot: joint values that put the tip at the goal's 6-D pose,
for satellite attitudes sampled within the goal's tilt ball around the start attitude.

For each sampled attitude, damped Gauss-Newton (Levenberg-Marquardt, minimum-norm steps for a
redundant arm) runs from random starts within the joint limits, all attitudes and starts in one
batch; a redundant arm's different starts land on different points of its self-motion, so each
attitude contributes several PEPs.  The residual is the tip position error and the rotation
error R − R_g (9 entries: zero only at the goal attitude, where the 3-entry vee form vanishes
at half turns as well), its Jacobian exact (the model's generated ``pep_residual``);
a root is kept if its geodesic angle to the goal is below tolerance too, it is within the limits
and it is valid.

Attitude-consistent roots (beyond the planar method).  A PEP's attitude is only reachable if some
joint path from the start turns the satellite there; a root at an arbitrary attitude of the tilt
ball is usually several degrees from every attitude the arm's motion can produce (the satellite
turns by a few degrees at most), and that gap is what the trees then cannot close.  So each
solution is moved to a fixed point: the attitude is replaced by the one the straight joint path
from the start would give, ε ← ε₀ ⊗ attitude_increment(q₀, q), and the joints re-solved there,
until the attitude moves by less than CONSISTENT_TOLERANCE.  The sampled attitudes seed the
self-motion and the starts, the fixed points are the roots.
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..resources import SPATIAL_PEP_ATTITUDES
from ..spatial.quaternion import quat_angle
from ..validity.spatial import SpatialChecker
from .batch_linalg import matmul, solve_spd
from .pep import NoPEPError

__all__ = ["SpatialPEPs", "sample_attitudes", "find_spatial_peps"]

TOLERANCE = 1e-11           # residual norm (m, rad) of a root
MAX_ITERATIONS = 100
MAX_STEP = 0.5              # rad: largest joint step of one iteration (inf-norm)
SAME = 1e-6                 # solutions of one attitude closer than this (max over joints) are one
CONSISTENT_ROUNDS = 12      # fixed-point rounds of the attitude-consistent roots
CONSISTENT_TOLERANCE = 1e-6     # rad: attitude change of the last round


@dataclass(frozen=True)
class SpatialPEPs:
    nodes: np.ndarray           # (P, 7 + 2n): attitude, joints, zero rates
    attitudes_sampled: int
    solutions: int
    outside_limits: int
    in_collision: int
    seconds: float
    consistent: bool = True     # the roots are attitude-consistent (False: the sampled attitudes' fallback)


@functools.lru_cache(maxsize=8)
def _angle_cdf(max_tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """The tilt angle's CDF on a grid of the ball's radii (the search samples two attitudes an
    iteration, so it is kept rather than computed for each)."""
    grid = np.linspace(0.0, max_tilt, 4001)
    cdf = (grid - np.sin(grid)) / (max_tilt - math.sin(max_tilt))
    grid.flags.writeable = cdf.flags.writeable = False
    return grid, cdf


def sample_attitudes(center, max_tilt: float, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` attitudes (w, x, y, z) uniform (Haar measure) in the geodesic ball of radius
    ``max_tilt`` around ``center``, the center itself first.  The angle of a uniform rotation has
    density (1 − cos θ)/π; its CDF (θ − sin θ)/π is inverted numerically."""
    grid, cdf = _angle_cdf(float(max_tilt))
    angles = np.interp(rng.random(count - 1), cdf, grid)
    axes = rng.normal(size=(count - 1, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    delta = np.column_stack([np.cos(angles / 2), np.sin(angles / 2)[:, None] * axes])
    c = np.asarray(center, dtype=float)
    w, v = c[0], c[1:]
    out = np.empty((count, 4))
    out[0] = c
    out[1:, 0] = w * delta[:, 0] - _dot3(delta[:, 1:], v)
    out[1:, 1:] = w * delta[:, 1:] + delta[:, :1] * v + _cross(v, delta[:, 1:])
    return out


def _dot3(d: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``d @ v`` of rows of 3 and a 3-vector, summed in order (``@`` is BLAS's, whose kernels vary by CPU)."""
    return d[:, 0] * v[0] + d[:, 1] * v[1] + d[:, 2] * v[2]


def _cross(v: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``np.cross(v, d)`` of a 3-vector and rows of 3, by the same products and differences
    (np.cross takes 60 us for its axis handling, a third of a two-attitude sample)."""
    out = np.empty_like(d)
    out[:, 0] = v[1] * d[:, 2] - v[2] * d[:, 1]
    out[:, 1] = v[2] * d[:, 0] - v[0] * d[:, 2]
    out[:, 2] = v[0] * d[:, 1] - v[1] * d[:, 0]
    return out


def _solve(residual, att, q):
    """Batched Levenberg-Marquardt on q from every start (attitudes fixed); ``residual(att, q)``
    gives the residuals (N, 12) and their Jacobians (N, 12, n) of a batch.  A trial step is
    evaluated at the rows still iterating only: the others keep their values."""
    N = len(q)
    r, J = residual(att, q)
    # Kept in the layouts of CasADi's batched results, which the search used until generator 14:
    # the sums below (a row's norm, J^T J) then run in the same order and give the same roots.
    r, J = np.asfortranarray(r), np.ascontiguousarray(J.transpose(1, 0, 2)).transpose(1, 0, 2)
    norm, lam = np.linalg.norm(r, axis=1), np.full(N, 1e-3)
    for _ in range(MAX_ITERATIONS):
        active = (norm >= TOLERANCE) & (lam < 1e8)
        if not active.any():
            break
        rows = np.flatnonzero(active)
        # The step of the rows still iterating only (each row's doubles are its own), and not by @
        # and np.linalg.solve: BLAS's kernels vary by CPU, and so would the PEPs (batch_linalg).
        damping = (lam * (1 + np.sum(J * J, axis=(1, 2))))[rows]      # summed in J's layout, as always
        Ja, Jt = J[rows], np.swapaxes(J[rows], 1, 2)
        A = matmul(Jt, Ja) + damping[:, None, None] * np.eye(J.shape[2])
        step = -solve_spd(A, matmul(Jt, r[rows][..., None]))[..., 0]
        step *= np.minimum(1.0, MAX_STEP / np.maximum(np.abs(step).max(axis=1), 1e-300))[:, None]
        trial = q.copy()
        trial[rows] += step
        r_t, J_t = r.copy(order="K"), J.copy(order="K")
        r_t[rows], J_t[rows] = residual(att[rows], trial[rows])
        n_t = np.linalg.norm(r_t, axis=1)
        better = active & (n_t < norm)
        q = np.where(better[:, None], trial, q)
        r, J, norm = np.where(better[:, None], r_t, r), np.where(better[:, None, None], J_t, J), \
            np.where(better, n_t, norm)
        lam = np.where(better, np.maximum(lam * 0.1, 1e-16), np.where(active, lam * 10.0, lam))
    return q, norm


def _residual(model, goal, com):
    """(att, q) -> the model's pep_residual at the goal pose: (N, 12) and (N, 12, n)."""
    fn = model.fn["pep_residual"]
    position, quat = np.asarray(goal.tip_position, float), np.asarray(goal.tip_quat, float)
    return lambda att, q: fn.batch(att, q, com, position, quat)


def find_spatial_peps(model, scenario, checker: SpatialChecker, com, *, attitudes: int = SPATIAL_PEP_ATTITUDES,
                      starts: int | None = None, seed: int | None = None, consistent: bool = True) -> SpatialPEPs:
    """The PEPs of a spatial scenario: the attitude-consistent ones unless ``consistent`` is False
    or none of them survives (a goal at the edge of the workspace may be out of reach at every
    consistent attitude); :class:`NoPEPError` if no PEP survives."""
    t0 = time.perf_counter()
    s, goal, n = scenario.settings, scenario.goal, model.n
    starts = s.pep_starts if starts is None else starts
    rng = np.random.default_rng(s.seed if seed is None else seed)
    sampled = np.repeat(sample_attitudes(scenario.start.sat_quat, goal.satellite_max_tilt, attitudes, rng), starts,
                        axis=0)
    residual = _residual(model, goal, com)
    q, norm = _solve(residual, sampled, rng.uniform(checker.lower, checker.upper, (attitudes * starts, n)))
    found, used_consistent = _roots(model, scenario, checker, com, sampled, q, norm), False
    if consistent:
        moved = _consistent(model, residual, np.asarray(scenario.start.sat_quat, float),
                            np.asarray(scenario.start.joints, float), sampled, q, norm)
        fixed = _roots(model, scenario, checker, com, *moved)
        if len(fixed[0]) or not len(found[0]):
            found, used_consistent = fixed, True
    nodes, counts = found
    if not len(nodes):
        _raise_none(scenario, attitudes, starts, *counts)
    return SpatialPEPs(nodes, attitudes, *counts, seconds=time.perf_counter() - t0, consistent=used_consistent)


def _roots(model, scenario, checker: SpatialChecker, com, att, q, norm):
    """The nodes of the converged, distinct, within-limits, valid solutions, and the counts
    (solutions, outside the limits, in collision)."""
    goal, n = scenario.goal, model.n
    tip = model.fn["tip_pose"].batch(att, q, com)
    angle = quat_angle(tip[:, 3:], np.asarray(goal.tip_quat))
    tilt = quat_angle(att, np.asarray(scenario.start.sat_quat))
    converged = np.flatnonzero((norm < TOLERANCE) & (angle < 1e-6) & (tilt <= goal.satellite_max_tilt))
    keep = _distinct(np.column_stack([att, q]), converged)
    inside = checker.within_limits(q[keep]) if len(keep) else np.zeros(0, bool)
    keep_l = keep[inside]
    valid = np.zeros(0, bool)
    if len(keep_l):
        e, qq = att[keep_l], q[keep_l]
        valid = checker.valid_states(e, model.fn["sat_position"].batch(e, qq, com),
                                     model.fn["joint_positions"].batch(e, qq, com))
    final = keep_l[valid]
    nodes = np.zeros((len(final), 7 + 2 * n))
    nodes[:, :4], nodes[:, 4:4 + n] = att[final], q[final]
    return nodes, (len(keep), int((~inside).sum()), int((~valid).sum()))


def _distinct(rows: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """The candidates (indices of rows) that differ from every earlier kept one by SAME or more."""
    keep: list[int] = []
    for i in candidates:
        if not keep or np.abs(rows[keep] - rows[i]).max(axis=1).min() >= SAME:
            keep.append(int(i))
    return np.array(keep, dtype=int)


def _consistent(model, residual, e0, q0, att, q, norm):
    """Move each solution to its attitude-consistent fixed point (see the module docstring)."""
    increment = model.fn["attitude_increment"]
    for _ in range(CONSISTENT_ROUNDS):
        delta = increment.batch(np.tile(q0, (len(q), 1)), np.ascontiguousarray(q))
        w0, v0 = e0[0], e0[1:]
        new = np.column_stack([w0 * delta[:, 0] - _dot3(delta[:, 1:], v0),
                               w0 * delta[:, 1:] + delta[:, :1] * v0 + np.cross(v0, delta[:, 1:])])
        new /= np.linalg.norm(new, axis=1, keepdims=True)
        moved = quat_angle(new, att)
        att = new
        q, norm = _solve(residual, att, q)
        if moved.max() < CONSISTENT_TOLERANCE:
            break
    return att, q, norm


def _raise_none(scenario, attitudes, starts, solutions, outside, colliding):
    where = (f"for {attitudes} satellite attitudes within {math.degrees(scenario.goal.satellite_max_tilt):g} deg "
             f"of the start ({starts} starts each)")
    if solutions == 0:
        raise NoPEPError(scenario.path, "goal.tip_position", f"a goal pose the arm can reach; no inverse-kinematics "
                                                             f"solution {where}", "unreachable")
    raise NoPEPError(scenario.path, "goal.tip_position",
                     f"a goal pose with a collision-free potential end position; of {solutions} solutions {where}, "
                     f"{outside} are outside the joint limits and {colliding} in collision", "limits+collision")

