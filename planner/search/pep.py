"""Potential end positions (paper Sec. 3.1, Algorithm 2): the roots of tree 2.

For every final satellite angle Θ_f sampled over the goal's range, the joint angles θ that put
the tip at the goal pose — with the satellite position from the CoM reconstruction, so this is
not the fixed-base inverse kinematics — are found by damped Newton–Raphson
(Levenberg–Marquardt) from random starts inside the joint limits.  All starts of all angles are
one batch: each iteration is one batched call of ``tip_pose`` and one of ``tip_jacobian``.

Solutions are wrapped to (−π, π], kept if they are inside the joint limits and collision-free,
and deduplicated per Θ_f.  A PEP is a node [Θ_f, θ_1..θ_n, 0, 0..0] (at rest).

IK branches are labelled by the signs of the "elbow" joints θ_2..θ_{n−1} (θ_2 for n ≤ 3):
for the non-redundant planar arm the two solutions of a wrist position are elbow-up and
elbow-down.  For a redundant arm the label groups a continuum of solutions and is only a summary.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from modelgen.spec import SpecError

from ..model import Model
from ..scenario import PlannerSettings, Scenario
from ..validity import CollisionChecker
from .batch_linalg import matmul, solve_spd

__all__ = ["NoPEPError", "PEPSummary", "PEPResult", "pep_angles", "solve_tip_pose", "find_peps",
           "generate_peps", "branch_labels", "wrap_angle"]

TOLERANCE = 1e-12        # converged when the residual norm (m, rad) is below this
SAME_BRANCH = 1e-6       # rad: solutions of one Θ_f closer than this (max over joints) are one
MAX_ITERATIONS = 100
MAX_STEP = 0.5           # rad: largest joint step of one Newton iteration (inf-norm)


class NoPEPError(SpecError):
    """No potential end position survives; ``reason`` is 'unreachable',
    'limits', 'collision' or 'limits+collision' (some solutions fail each check)."""

    def __init__(self, path, key: str, expected: str, reason: str):
        super().__init__(path, key, expected)
        self.reason = reason

    def __reduce__(self):
        return type(self), (self.path, self.key, self.expected, self.reason)


@dataclass(frozen=True)
class PEPSummary:
    """What the PEP search found, for the planner report."""
    count: int                          # PEPs kept
    angles_sampled: int                 # Θ_f values tried
    angles_with_peps: int               # Θ_f values with at least one PEP
    sat_angle_range_rad: list[float]    # smallest and largest Θ_f among the PEPs
    branches: dict = field(default_factory=dict)         # label -> number of PEPs
    branch_ranges_rad: dict = field(default_factory=dict)    # label -> [min Θ_f, max Θ_f]
    solutions: int = 0                  # distinct converged solutions before the limit/collision checks
    outside_limits: int = 0             # of those, outside the joint limits
    in_collision: int = 0               # of those inside the limits, in collision
    starts: int = 0                     # Newton starts in all
    seconds: float = 0.0


@dataclass(frozen=True)
class PEPResult:
    nodes: np.ndarray                   # (P, 2 + 2n)
    summary: PEPSummary


def wrap_angle(x):
    """Wrap to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(x, dtype=float), 2.0 * np.pi)


def pep_angles(sat_angle_range, step_deg: float) -> np.ndarray:
    """Θ_f every ``step_deg`` from the range's lower end; both ends are always included."""
    lo, hi = (float(v) for v in sat_angle_range)
    step = math.radians(step_deg)
    count = int(math.floor((hi - lo) / step + 1e-9)) + 1
    angles = lo + step * np.arange(count)
    if hi - angles[-1] > 1e-9 * max(1.0, abs(hi)):
        angles = np.append(angles, hi)
    else:
        angles[-1] = hi
    return angles


def branch_labels(q) -> np.ndarray:
    """IK-branch label of each row of q (N, n): the signs of θ_2..θ_{max(2, n−1)}, e.g. 'elbow+'."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[1]
    if n < 2:
        return np.full(q.shape[0], "single", dtype=object)
    signs = np.where(q[:, 1:max(2, n - 1)] >= 0.0, "+", "-")
    return np.array(["elbow" + "".join(row) for row in signs], dtype=object)


def _residual(model: Model, sat, q, com, target):
    pose = model.tip_pose(sat, q, com)
    r = pose - target
    r[:, 2] = wrap_angle(r[:, 2])
    return r


def _step(J, r, damping):
    """Damped Gauss–Newton step: −Jᵀ(JJᵀ + λI)⁻¹r for n ≥ 3 (minimum norm for n > 3),
    −(JᵀJ + λI)⁻¹Jᵀr for n < 3 (least squares); the two agree for n = 3."""
    m, n = J.shape[1], J.shape[2]
    Jt = np.swapaxes(J, 1, 2)
    # Not @ and np.linalg.solve: BLAS's kernels vary by CPU, and so would the PEPs (batch_linalg).
    if n >= m:
        A = matmul(J, Jt) + damping[:, None, None] * np.eye(m)
        return -matmul(Jt, solve_spd(A, r[..., None]))[..., 0]
    A = matmul(Jt, J) + damping[:, None, None] * np.eye(n)
    return -solve_spd(A, matmul(Jt, r[..., None]))[..., 0]


def _satellite_column(model: Model, sat, q, com):
    """d(tip x, y, angle)/dΘ at fixed joints: the whole system turns about its fixed CoM."""
    tip = model.tip_pose(sat, q, com)
    return np.column_stack([-(tip[:, 1] - com[1]), tip[:, 0] - com[0], np.ones(len(tip))])


def solve_tip_pose(model: Model, sat, q0, com, target, *, tol=TOLERANCE, max_iterations=MAX_ITERATIONS,
                   free_satellite: bool = False):
    """Solve tip_pose(sat[k], q, com) = target for q from each start q0[k] (batched
    Levenberg–Marquardt with step acceptance; λ → 0 near a root gives Newton's quadratic rate).
    With ``free_satellite`` the satellite angle is an unknown too, started at ``sat[k]``: an arm of
    fewer than 3 joints matches a planar tip pose only at particular satellite angles.

    Returns (q (N, n) wrapped to (−π, π], residual norm (N,), converged (N,) bool), and with
    ``free_satellite`` the satellite angles (N,) first.
    """
    com = np.asarray(com, dtype=float)
    x = wrap_angle(np.array(q0, dtype=float))
    if free_satellite:
        x = np.column_stack([np.asarray(sat, dtype=float), x])
    target = np.asarray(target, dtype=float)

    def split(v):
        return (np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1:])) if free_satellite else (sat_fixed, v)

    def jacobian(sa, qa):
        J = model.tip_jacobian(sa, qa)
        return np.concatenate([_satellite_column(model, sa, qa, com)[:, :, None], J], axis=2) if free_satellite else J

    sat_fixed = np.ascontiguousarray(sat, dtype=float)
    N = x.shape[0]
    r = _residual(model, *split(x), com, target)
    norm = np.linalg.norm(r, axis=1)
    lam = np.full(N, 1e-3)
    active = np.flatnonzero(norm >= tol)
    for _ in range(max_iterations):
        if not active.size:
            break
        xa, ra = x[active], r[active]
        sa, qa = (xa[:, 0].copy(), xa[:, 1:].copy()) if free_satellite else (sat_fixed[active], xa)
        J = jacobian(sa, qa)
        dx = _step(J, ra, lam[active] * (1.0 + np.sum(J * J, axis=(1, 2))))
        big = np.max(np.abs(dx), axis=1)
        dx *= np.minimum(1.0, MAX_STEP / np.maximum(big, 1e-300))[:, None]
        x_try = wrap_angle(xa + dx)
        st, qt = (x_try[:, 0].copy(), x_try[:, 1:].copy()) if free_satellite else (sa, x_try)
        r_try = _residual(model, st, qt, com, target)
        n_try = np.linalg.norm(r_try, axis=1)
        better = n_try < norm[active]
        acc = active[better]
        x[acc], r[acc], norm[acc] = x_try[better], r_try[better], n_try[better]
        lam[acc] = np.maximum(lam[acc] * 0.1, 1e-16)
        rej = active[~better]
        lam[rej] = lam[rej] * 10.0
        # Stop the hopeless (λ huge: no descent left — a local minimum of |r|) and the converged.
        active = active[(norm[active] >= tol) & (lam[active] < 1e8)]
    converged = norm < tol
    # One polishing Newton step for the converged: from < tol to the rounding floor.
    done = np.flatnonzero(converged)
    if done.size:
        sd, qd = (x[done, 0].copy(), x[done, 1:].copy()) if free_satellite else (sat_fixed[done], x[done])
        x_try = wrap_angle(x[done] + _step(jacobian(sd, qd), r[done], np.full(done.size, 1e-14)))
        st, qt = (x_try[:, 0].copy(), x_try[:, 1:].copy()) if free_satellite else (sd, x_try)
        n_try = np.linalg.norm(_residual(model, st, qt, com, target), axis=1)
        better = n_try < norm[done]
        x[done[better]], norm[done[better]] = x_try[better], n_try[better]
    if free_satellite:
        return x[:, 0].copy(), x[:, 1:].copy(), norm, converged
    return x, norm, converged


def _dedupe(groups, q, tol=SAME_BRANCH):
    """Indices of the first of each cluster (max-abs wrapped distance < tol) within each group."""
    keep = []
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        qs = q[idx]
        # The first solution of each cluster: no earlier one in the group within tol.
        d = np.max(np.abs(wrap_angle(qs[:, None, :] - qs[None, :, :])), axis=2)
        dup = np.tril(d < tol, k=-1).any(axis=1)
        keep.extend(idx[~dup])
    return np.asarray(keep, dtype=int)


def find_peps(model: Model, scenario: Scenario, checker: CollisionChecker, com,
              settings: PlannerSettings | None = None) -> PEPResult:
    """Potential end positions and a summary; raises :class:`NoPEPError` if none survive."""
    t0 = time.perf_counter()
    s = scenario.settings if settings is None else settings
    n = model.n
    com = np.asarray(com, dtype=float)
    goal = scenario.goal
    target = np.array([goal.tip_position[0], goal.tip_position[1], goal.tip_angle])
    angles = pep_angles(goal.sat_angle_range, s.pep_angle_step_deg)
    lower, upper = checker.joint_lower, checker.joint_upper        # the limits that are checked

    rng = np.random.default_rng(s.seed)
    starts = rng.uniform(lower, upper, size=(angles.size, s.pep_starts, n)).reshape(-1, n)
    group = np.repeat(np.arange(angles.size), s.pep_starts)
    sat = angles[group]
    if n >= 3:
        q, _, converged = solve_tip_pose(model, sat, starts, com, target)
    else:
        # Fewer joints than pose equations: the satellite angle is an unknown too, and only
        # solutions inside the goal's range count; each is filed under its nearest sampled angle.
        sat, q, _, converged = solve_tip_pose(model, sat, starts, com, target, free_satellite=True)
        lo, hi = goal.sat_angle_range
        converged &= (sat >= lo - 1e-12) & (sat <= hi + 1e-12)
        group = np.abs(sat[:, None] - angles[None, :]).argmin(axis=1)

    idx = np.flatnonzero(converged)
    keys = q if n >= 3 else np.column_stack([sat, q])
    idx = idx[_dedupe(group[idx] if n >= 3 else np.zeros(idx.size, int), keys[idx])] if idx.size else idx
    solutions = idx.size
    in_limits = checker.within_limits(q[idx]) if idx.size else np.zeros(0, bool)
    outside_limits = int(np.count_nonzero(~in_limits))
    idx = idx[in_limits]
    free = checker.valid_configurations(model, sat[idx], q[idx], com) if idx.size else np.zeros(0, bool)
    in_collision = int(np.count_nonzero(~free))
    idx = idx[free]

    if not idx.size:
        _raise_none(scenario, angles, s, solutions, outside_limits, in_collision)

    order = np.lexsort(tuple(q[idx, k] for k in range(n - 1, -1, -1)) + (group[idx],))
    idx = idx[order]
    nodes = np.zeros((idx.size, 2 + 2 * n))
    nodes[:, 0] = sat[idx]
    nodes[:, 1:1 + n] = q[idx]

    labels = branch_labels(q[idx])
    names = sorted(set(labels))
    summary = PEPSummary(
        count=int(idx.size), angles_sampled=int(angles.size), angles_with_peps=int(np.unique(group[idx]).size),
        sat_angle_range_rad=[float(nodes[:, 0].min()), float(nodes[:, 0].max())],
        branches={k: int(np.count_nonzero(labels == k)) for k in names},
        branch_ranges_rad={k: [float(nodes[labels == k, 0].min()), float(nodes[labels == k, 0].max())]
                           for k in names},
        solutions=int(solutions), outside_limits=outside_limits, in_collision=in_collision,
        starts=int(starts.shape[0]), seconds=time.perf_counter() - t0)
    return PEPResult(nodes=nodes, summary=summary)


def generate_peps(model: Model, scenario: Scenario, checker: CollisionChecker, com,
                  settings: PlannerSettings | None = None) -> np.ndarray:
    """The PEP nodes (P, 2 + 2n), sorted by Θ_f; see :func:`find_peps`."""
    return find_peps(model, scenario, checker, com, settings).nodes


def _raise_none(scenario: Scenario, angles, s: PlannerSettings, solutions, outside_limits, in_collision):
    lo, hi = (math.degrees(v) for v in scenario.goal.sat_angle_range)
    where = (f"for final satellite angles [{lo:g}, {hi:g}] deg ({angles.size} angles x {s.pep_starts} "
             f"Newton starts)")
    if solutions == 0:
        reason, why = "unreachable", (f"Newton-Raphson found no tip pose solution {where}: the goal pose "
                                      f"looks out of the arm's reach")
    elif in_collision == 0:
        reason, why = "limits", (f"all {solutions} inverse-kinematics solutions {where} are outside the "
                                 f"joint limits")
    elif outside_limits == 0:
        reason, why = "collision", (f"all {solutions} inverse-kinematics solutions {where} are in collision")
    else:
        reason, why = "limits+collision", (f"of {solutions} inverse-kinematics solutions {where}, {outside_limits} are "
                                    f"outside the joint limits and the other {in_collision} in collision")
    raise NoPEPError(scenario.path, "goal.tip_position",
                     f"a goal pose with at least one collision-free potential end position; {why}", reason)
