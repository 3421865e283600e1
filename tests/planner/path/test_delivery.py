"""planner.path.delivery: of the candidate paths, the first whose timed trajectory the validator accepts is
delivered (the rejected labels listed before it), else the last with collision_free False; the delivered
trajectory is timed from that candidate over the scenario's duration; max_torque_fraction is max |u| / max_torque
worked out by hand.  A stand-in context (Scenario A's model, a validator that refuses chosen end points)."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from timed_moves import planar_start

from planner.path.delivery import Candidate, deliver, max_torque_fraction

DURATION, RATE = 4.0, 25.0


class Validator:
    """Refuses the trajectories that end at one of ``refused`` (joint angles); records what it was asked."""

    def __init__(self, refused=()):
        self.refused, self.seen = [np.asarray(r) for r in refused], []

    def valid_path(self, configs):
        self.seen.append(configs)
        return not any(np.allclose(configs[-1, 1:], r) for r in self.refused)


@pytest.fixture(scope="module")
def setup():
    sc, model, q0, com = planar_start()
    s = np.linspace(0.0, 1.0, 12)[:, None]
    candidates = [Candidate(q0 + s * np.array(step), label) for step, label in
                  (([0.2, -0.1, 0.1], "refined"), ([0.1, 0.1, -0.1], "smoothed"), ([-0.1, 0.2, 0.0], "resampled"))]
    return sc, model, com, candidates


def _ctx(setup, validator):
    sc, model, com, _ = setup
    scenario = SimpleNamespace(duration=DURATION, settings=SimpleNamespace(sample_rate=RATE))
    return SimpleNamespace(scenario=scenario, model=model, com=com, sat0=sc.start.sat_angle, validator=validator)


def test_the_first_accepted_candidate_is_delivered(setup):
    *_, candidates = setup
    validator = Validator([candidates[0].points[-1]])
    d = deliver(_ctx(setup, validator), candidates)
    assert d.candidate is candidates[1] and d.collision_free and d.rejected == ("refined",)
    assert len(validator.seen) == 2                       # the third was never timed nor checked
    traj = d.trajectory
    # Timed over the duration at the sample rate, through the candidate's ends, at rest at both.
    assert len(traj.t) == int(DURATION * RATE) + 1 and traj.t[0] == 0.0 and traj.t[-1] == DURATION
    np.testing.assert_allclose(traj.q[[0, -1]], candidates[1].points[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(traj.dq[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_array_equal(validator.seen[1], traj.configs)
    assert traj.sat_angle[0] == setup[0].start.sat_angle


def test_when_none_is_accepted_the_last_goes_out_marked(setup):
    *_, candidates = setup
    d = deliver(_ctx(setup, Validator([c.points[-1] for c in candidates])), candidates)
    assert d.candidate is candidates[-1] and not d.collision_free
    assert d.rejected == ("refined", "smoothed", "resampled")
    np.testing.assert_allclose(d.trajectory.q[-1], candidates[-1].points[-1], atol=1e-12)


def test_the_timing_history_is_the_largest_torque_fraction_of_each_round(setup):
    sc, model, com, candidates = setup
    d = deliver(_ctx(setup, Validator()), candidates[:1])
    limits = np.array([link.max_torque for link in model.robot.links])
    # A gentle path: the first (uniform) round keeps the limits, so it is the only one.
    assert len(d.timing_history) == 1
    assert d.timing_history[0] == pytest.approx(float((np.abs(d.trajectory.torque) / limits).max()), rel=1e-12)
    assert d.timing_history[0] < 0.95


def test_max_torque_fraction_is_the_largest_torque_over_its_limit():
    links = [SimpleNamespace(max_torque=m) for m in (2.0, 1.0, 0.5)]
    ctx = SimpleNamespace(model=SimpleNamespace(robot=SimpleNamespace(links=links)))
    torque = np.array([[1.0, -0.2, 0.1], [-1.5, 0.3, -0.4], [0.2, 0.9, 0.0]])
    # |u| / limit per sample: row 2 gives 0.75, 0.3, 0.8; row 3 0.9 on joint 2, the largest.
    assert max_torque_fraction(ctx, SimpleNamespace(torque=torque)) == pytest.approx(0.9)
    assert max_torque_fraction(ctx, SimpleNamespace(torque=-2 * torque)) == pytest.approx(1.8)
