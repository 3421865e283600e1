"""planner.testbed.ticks: the control ticks from a plan's first sample to its end plus the settling
time, the joint reference (the clamped spline through the plan's samples, held at rest after it), the
feed-forward as H* q̈ + c* of the nominal model, the refusal of a plan of another joint count, the tick
loop with a stand-in plant and controller (what is recorded when, a diverging plant named by run and
time) and the figures every run reports."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planner.model import load_model
from planner.testbed.options import Disturbance, SimulationOptions
from planner.testbed.ticks import control_reference, reference, run_figures, run_ticks
from planner.validity.geometry import TOUCH

ROBOT = Path(__file__).resolve().parents[3] / "params" / "robots" / "cbk_pan_planar_3dof.toml"


@pytest.fixture(scope="module")
def model():
    return load_model(ROBOT)


@pytest.fixture(scope="module")
def planned():
    """A plan sampled at 20 Hz from t = 0.5 s to 2.5 s (a plan need not start at zero)."""
    t = np.linspace(0.5, 2.5, 41)
    s = (t - 0.5) / 2.0
    q = np.column_stack([0.3 * s ** 2 * (3 - 2 * s), -0.2 * np.sin(np.pi * s), 0.1 + 0.4 * s ** 3])
    return SimpleNamespace(t=t, q=q)


def test_ticks_run_from_the_first_sample_to_the_end_plus_the_settling_time(model, planned):
    times, q_ref, dq_ref, ff = control_reference(model, planned, SimulationOptions(settle=0.3))
    # (2.5 + 0.3 - 0.5) s at 100 Hz: 230 periods, 231 ticks.
    assert len(times) == 231 and times[0] == 0.5 and times[-1] == pytest.approx(2.8, abs=1e-12)
    np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-12)
    assert q_ref.shape == dq_ref.shape == ff.shape == (231, 3)
    np.testing.assert_array_equal(ff, np.zeros((231, 3)))          # no feed-forward by default
    at_50hz = control_reference(model, planned, SimulationOptions(control_rate=50.0))[0]
    assert len(at_50hz) == 101 and at_50hz[-1] == pytest.approx(2.5)


def test_the_reference_passes_through_the_samples_at_rest_at_both_ends_and_is_held_after(planned):
    times = np.r_[planned.t, 2.6, 3.0]
    q, dq, ddq = reference(planned, times)
    np.testing.assert_allclose(q[:41], planned.q, atol=1e-14)
    np.testing.assert_allclose(dq[[0, 40]], 0.0, atol=1e-14)                  # clamped
    np.testing.assert_allclose(q[41:], np.tile(planned.q[-1], (2, 1)), atol=1e-15)
    np.testing.assert_array_equal(dq[41:], 0.0)
    np.testing.assert_array_equal(ddq[41:], 0.0)
    # Between the samples: the rate is the derivative of the reference.
    mid = np.array([1.0, 1.0 + 1e-6])
    qm, dqm, _ = reference(planned, mid)
    np.testing.assert_allclose((qm[1] - qm[0]) / 1e-6, dqm[0], rtol=1e-4, atol=1e-8)


def test_feedforward_is_the_nominal_reduced_inverse_dynamics(model, planned):
    times, q, dq, ff = control_reference(model, planned, SimulationOptions(feedforward=True))
    _, _, ddq = reference(planned, times)
    h, c = model.fn["reduced_inertia"], model.fn["reduced_coriolis"]
    expected = np.array([h(a) @ b + np.ravel(c(a, v)) for a, v, b in zip(q, dq, ddq)])
    np.testing.assert_allclose(ff, expected, rtol=1e-9, atol=1e-14)
    assert np.abs(ff).max() > 1e-4


def test_a_plan_of_another_joint_count_is_refused(model, planned):
    other = SimpleNamespace(t=planned.t, q=planned.q[:, :2])
    with pytest.raises(ValueError, match=r"planned trajectory has 2 joints, the robot .*cbk_pan_planar_3dof.toml "
                                         r"has 3"):
        control_reference(model, other, SimulationOptions())


class _Plant:
    """x' = x + u (one number per joint), as a CasADi function's result (.full())."""

    def __init__(self, blow_up_at=None):
        self.calls, self.blow_up_at = [], blow_up_at

    def __call__(self, x, u, acc):
        self.calls.append((x.copy(), u.copy(), acc))
        nxt = x + np.r_[u, 0.0]
        if len(self.calls) == self.blow_up_at:
            nxt[0] = np.nan
        return SimpleNamespace(full=lambda: nxt[:, None])


class _Controller:
    """u = q_ref - q + feedforward, recording what it was given."""

    def __init__(self):
        self.seen = []

    def torque(self, q, q_ref, dq_ref, ff):
        self.seen.append(q.copy())
        return q_ref - q + ff


def test_run_ticks_records_each_state_and_the_torque_applied_from_it():
    times = np.array([0.0, 0.1, 0.2, 0.3])
    q_ref = np.array([[1.0, 2.0], [1.0, 2.0], [3.0, 2.0], [3.0, 2.0]])
    ff = np.full((4, 2), 0.5)
    plant, pid = _Plant(), _Controller()
    states, torque, seconds = run_ticks(plant, pid, np.zeros(3), slice(0, 2), q_ref, np.zeros((4, 2)), ff, "acc",
                                        times, 1)
    # x0 = 0; u0 = (1.5, 2.5); x1 = u0; u1 = q_ref - x1 + 0.5 = (0, 0); x2 = x1; u2 = (2, 0); x3 = (3.5, 2.5).
    np.testing.assert_allclose(states[:, :2], [[0, 0], [1.5, 2.5], [1.5, 2.5], [3.5, 2.5]])
    np.testing.assert_allclose(torque, [[1.5, 2.5], [0, 0], [2, 0], [0, 0]])
    assert len(plant.calls) == 3 and all(acc == "acc" for _, _, acc in plant.calls)    # none after the last tick
    assert len(pid.seen) == 4 and seconds >= 0


def test_a_plant_state_that_is_not_finite_stops_the_run_naming_it_and_the_time():
    times = np.array([0.0, 0.25, 0.5, 0.75])
    with pytest.raises(FloatingPointError, match=r"run 7: the plant state is not finite at t = 0\.500 s"):
        run_ticks(_Plant(blow_up_at=2), _Controller(), np.zeros(3), slice(0, 2), np.zeros((4, 2)), np.zeros((4, 2)),
                  np.zeros((4, 2)), None, times, 7)


def test_run_figures_from_clearances_tracking_and_the_disturbance():
    d = Disturbance(drift=(-7e-5, 7e-5), mass_factors=(1.01, 0.98), inertia_factors=(1.1, 0.9))
    error = np.array([[0.001, -0.004], [0.002, 0.0005], [-0.0015, 0.0002]])
    f = run_figures(np.array([0.05, 0.012, 0.3]), 0.02, error, 0.25, [*d.drift, 0.0], d)
    assert f["min_clearance_m"] == 0.012 and not f["collision"] and f["margin_violated"]
    assert f["tracking"] == {"max_joint_error_rad": 0.004, "final_joint_error_rad": [0.0015, 0.0002],
                             "saturated_fraction": 0.25}
    assert f["disturbance"] == {"drift_m_s2": [-7e-5, 7e-5, 0.0], "mass_factors": [1.01, 0.98],
                                "inertia_factors": [1.1, 0.9]}
    # Touching is a collision; inside the margin is not one.
    assert run_figures(np.array([TOUCH]), 0.02, error, 0.0, d.drift, d)["collision"]
    clear = run_figures(np.array([2 * TOUCH, 1.0]), 0.0, error, 0.0, d.drift, d)
    assert not clear["collision"] and not clear["margin_violated"]
    assert run_figures(np.array([0.02]), 0.02, error, 0.0, d.drift, d)["margin_violated"] is False
