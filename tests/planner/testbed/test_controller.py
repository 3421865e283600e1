"""planner.testbed.controller: the joint PID tick by tick against values worked out by hand — encoder
quantisation, the low-pass rate estimate's closed-form step response, the PID sum with its integral
one tick behind, feed-forward, saturation, per-joint anti-windup (held only while the error pushes
the saturated torque further) and the inertia-decoupled torque H*(q) times the PID output."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planner.testbed.controller import JointPID
from planner.testbed.options import SimulationOptions

EXACT = SimulationOptions(encoder_resolution=0.0)       # 100 Hz ticks, 20 Hz rate filter


def _pid(kp=0.0, ki=0.0, kd=0.0, u_max=(100.0, 100.0), options=EXACT, q0=(0.0, 0.0), inertia=None) -> JointPID:
    n = len(u_max)
    return JointPID((np.full(n, kp), np.full(n, ki), np.full(n, kd)), u_max, options, np.array(q0, float),
                    inertia=inertia)


def test_the_encoder_reads_whole_counts():
    pid = _pid(options=SimulationOptions(encoder_resolution=0.1))
    np.testing.assert_allclose(pid.quantise(np.array([0.26, -0.04, 0.151, -0.35000001])), [0.3, 0.0, 0.2, -0.4],
                               atol=1e-15)
    assert np.array_equal(_pid().quantise(np.array([0.26, -0.04])), [0.26, -0.04])     # 0: exact readings


def test_the_rate_estimate_is_a_first_order_low_pass_of_the_encoder_differences():
    """A joint moving at v from rest: every backward difference is v, so after k ticks the filtered
    rate is v (1 - exp(-2π f_c k T)), the exactly discretised low-pass.  Seen through u = -Kd q̇."""
    v, period = 0.3, 0.01
    pid = _pid(kd=1.0)
    for k in range(1, 11):
        u = pid.torque(np.array([v, -v]) * k * period, np.zeros(2), np.zeros(2), np.zeros(2))
        expected = v * (1 - math.exp(-2 * math.pi * 20.0 * k * period))
        np.testing.assert_allclose(u, [-expected, expected], rtol=1e-12)


def test_the_derivative_term_is_the_reference_rate_less_the_estimate():
    """At rest the estimate stays 0: u = Kd q̇_ref; moving at v, after one tick u = Kd (q̇_ref − α v)."""
    pid = _pid(kd=2.0)
    np.testing.assert_allclose(pid.torque(np.zeros(2), np.zeros(2), np.array([0.2, -0.1]), np.zeros(2)),
                               [0.4, -0.2], rtol=1e-12)
    pid = _pid(kd=2.0)
    alpha = 1 - math.exp(-2 * math.pi * 20.0 * 0.01)
    u = pid.torque(np.array([0.003, 0.0]), np.zeros(2), np.array([0.5, 0.5]), np.zeros(2))     # v = (0.3, 0)
    np.testing.assert_allclose(u, [2 * (0.5 - alpha * 0.3), 2 * 0.5], rtol=1e-12)


def test_the_pid_sum_uses_the_integral_of_the_earlier_ticks():
    pid = _pid(kp=2.0, ki=3.0)
    q = np.zeros(2)
    # Tick 1: errors (0.1, -0.2), no integral yet: u = 2 e.
    np.testing.assert_allclose(pid.torque(q, np.array([0.1, -0.2]), np.zeros(2), np.zeros(2)), [0.2, -0.4])
    # Tick 2: errors (0.2, 0.1); the integral holds tick 1's error x 0.01 s.
    np.testing.assert_allclose(pid.torque(q, np.array([0.2, 0.1]), np.zeros(2), np.zeros(2)),
                               [2 * 0.2 + 3 * 0.001, 2 * 0.1 + 3 * -0.002], rtol=1e-12)
    np.testing.assert_allclose(pid.integral, [0.003, -0.001], rtol=1e-12)


def test_feedforward_adds_and_the_output_saturates():
    pid = _pid(kp=10.0, u_max=(1.0, 0.5))
    u = pid.torque(np.zeros(2), np.array([0.05, 0.01]), np.zeros(2), np.array([0.2, 0.3]))
    np.testing.assert_allclose(u, [0.7, 0.4])               # 10 e + feed-forward, both inside the limits
    assert pid.saturated_ticks == 0
    u = pid.torque(np.zeros(2), np.array([0.5, -0.5]), np.zeros(2), np.zeros(2))
    np.testing.assert_array_equal(u, [1.0, -0.5])
    assert pid.saturated_ticks == 1


def test_anti_windup_holds_a_saturated_joints_integral_only_while_its_error_pushes_further():
    pid = _pid(kp=100.0, ki=1.0, u_max=(1.0, 1.0))
    # Joint 1 saturates pushing with its error (held); joint 2 stays inside its limit (integrates).
    pid.torque(np.zeros(2), np.array([0.5, 0.001]), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(pid.integral, [0.0, 0.001 * 0.01], rtol=1e-12)
    # Joint 1 saturated by a feed-forward against its error: the error winds the output back, integrate.
    pid.torque(np.zeros(2), np.array([0.005, 0.001]), np.zeros(2), np.array([-5.0, 0.0]))
    np.testing.assert_allclose(pid.integral, [0.005 * 0.01, 0.002 * 0.01], rtol=1e-12)
    assert pid.saturated_ticks == 2


def test_with_inertia_decoupling_one_saturated_joint_holds_every_integral_pushing_its_own_command():
    """Decoupled, a saturated torque changes every joint's acceleration: while any torque saturates, each
    joint's integral is held where its error has the sign of its own command (not of its torque)."""
    pid = _pid(kp=100.0, ki=1.0, u_max=(1.0, 1.0), inertia=lambda q: np.eye(2))
    # Joint 1 saturates (command 50); joint 2 (command 0.1, inside its limit) is held as well.
    pid.torque(np.zeros(2), np.array([0.5, 0.001]), np.zeros(2), np.zeros(2))
    np.testing.assert_array_equal(pid.integral, [0.0, 0.0])
    # Joint 2's command turned against its error by the rate term (0.1 − 1.0 < 0): it integrates.
    pid = _pid(kp=100.0, ki=1.0, kd=1.0, u_max=(1.0, 1.0), inertia=lambda q: np.eye(2))
    pid.torque(np.zeros(2), np.array([0.5, 0.001]), np.array([0.0, -1.0]), np.zeros(2))
    np.testing.assert_allclose(pid.integral, [0.0, 0.001 * 0.01], rtol=1e-12)
    # Nothing saturated: every joint integrates whatever its sign.
    pid = _pid(kp=1.0, ki=1.0, u_max=(1.0, 1.0), inertia=lambda q: np.eye(2))
    pid.torque(np.zeros(2), np.array([0.5, -0.2]), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(pid.integral, [0.005, -0.002], rtol=1e-12)


def test_with_inertia_decoupling_the_torque_is_the_inertia_times_the_pid_output():
    seen = []
    inertia = np.array([[2.0, 0.5], [0.5, 1.0]])

    def h(q):
        seen.append(q.copy())
        return inertia

    pid = _pid(kp=4.0, options=SimulationOptions(encoder_resolution=0.25), q0=(0.1, 0.0), inertia=h)
    u = pid.torque(np.array([0.3, -0.1]), np.array([0.6, 0.4]), np.zeros(2), np.array([0.01, 0.0]))
    # Measured (0.25, 0.0): errors (0.35, 0.4), accelerations 4 e, torque H (4 e) + feed-forward.
    np.testing.assert_array_equal(seen[0], [0.25, 0.0])
    np.testing.assert_allclose(u, inertia @ (4 * np.array([0.35, 0.4])) + [0.01, 0.0], rtol=1e-12)


def test_gains_and_limits_are_per_joint():
    pid = JointPID(([1.0, 3.0], [0.0, 0.0], [0.0, 0.0]), [10.0, 0.2], EXACT, [0.0, 0.0])
    np.testing.assert_allclose(pid.torque(np.zeros(2), np.array([0.1, 0.1]), np.zeros(2), np.zeros(2)), [0.1, 0.2])
    assert pid.period == pytest.approx(0.01)
    assert pid.alpha == pytest.approx(1 - math.exp(-2 * math.pi * 20.0 / 100.0))
