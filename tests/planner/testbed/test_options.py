"""planner.testbed.options: the documented defaults, every option's check naming the option and what
it expects (and the limits it accepts), the options as a dict, and the disturbance draws: reproducible
per (seed, run), the same relative errors whatever the direction mode, nominal when every error is
zero."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from modelgen.spec import load_robot
from planner.testbed.options import (
    ENCODER_16BIT,
    PAPER_DRIFT,
    PAPER_DRIFT_DIRECTION_DEG,
    Disturbance,
    SimulationOptions,
    draw_disturbance,
    run_generator,
)

ROBOT = Path(__file__).resolve().parents[3] / "params" / "robots" / "cbk_pan_planar_3dof.toml"
INF, NAN = float("inf"), float("nan")


@pytest.fixture(scope="module")
def robot():
    return load_robot(ROBOT)


def test_defaults_are_the_papers_test_bed():
    o = SimulationOptions()
    assert ENCODER_16BIT == pytest.approx(9.5874e-5, rel=1e-4)          # 2π / 65536
    assert (o.drift, o.drift_direction_deg) == (PAPER_DRIFT, PAPER_DRIFT_DIRECTION_DEG) == (1e-4, 135.0)
    assert (o.mass_error_percent, o.inertia_error_percent, o.encoder_resolution) == (5.0, 10.0, ENCODER_16BIT)
    assert (o.control_rate, o.bandwidth, o.rate_filter_hz, o.substeps) == (100.0, 10.0, 20.0, 2)
    assert (o.feedforward, o.settle) == (False, 0.0)


BAD = [
    ("drift", -1e-4, "a non-negative number (m/s²)"), ("drift", NAN, "a non-negative number (m/s²)"),
    ("drift", True, "a non-negative number (m/s²)"),
    ("drift_direction_deg", INF, "a number (deg) or None (random per run)"),
    ("mass_error_percent", 100.0, "a percentage in [0, 100)"), ("inertia_error_percent", -0.5, "a percentage"),
    ("encoder_resolution", -1e-9, "a non-negative number (rad)"), ("control_rate", 0.0, "a positive number"),
    ("bandwidth", -10.0, "a positive number"), ("rate_filter_hz", INF, "a positive number"),
    ("settle", -1.0, "a non-negative number (s)"), ("substeps", 0, "an integer in [1, 1000]"),
    ("substeps", 1001, "an integer in [1, 1000]"), ("substeps", 2.0, "an integer"), ("substeps", True, "an integer"),
    ("feedforward", 1, "true or false"),
]


@pytest.mark.parametrize("name, value, expected", BAD, ids=[f"{n}={v!r}" for n, v, _ in BAD])
def test_a_bad_option_is_refused_naming_it_and_what_it_expects(name, value, expected):
    with pytest.raises(ValueError) as info:
        SimulationOptions(**{name: value})
    message = str(info.value)
    assert message.startswith(f"SimulationOptions.{name}: expected ") and expected in message
    assert message.endswith(f"got {value!r}")


def test_the_limits_of_each_range_are_accepted():
    for changes in ({"drift": 0}, {"drift_direction_deg": None}, {"drift_direction_deg": -720.0},
                    {"mass_error_percent": 0.0, "inertia_error_percent": 99.99}, {"encoder_resolution": 0.0},
                    {"substeps": 1}, {"substeps": 1000}, {"settle": 0}, {"feedforward": True}):
        SimulationOptions(**changes)


def test_options_as_a_dict_rebuild_the_same_options():
    o = SimulationOptions(drift=3e-4, drift_direction_deg=None, feedforward=True, settle=2.5, substeps=4)
    d = o.as_dict()
    assert set(d) == {f for f in SimulationOptions.__dataclass_fields__}
    assert d["drift_direction_deg"] is None and d["substeps"] == 4
    assert SimulationOptions(**d) == o


def test_nominal_parameters_only_when_every_factor_is_one():
    assert Disturbance((1e-4, 0.0), (1.0, 1.0), (1.0, 1.0)).nominal_parameters      # drift does not count
    assert not Disturbance((0.0, 0.0), (1.0, 1.0), (1.0, 1.000001)).nominal_parameters
    assert not Disturbance((0.0, 0.0), (0.99, 1.0), (1.0, 1.0)).nominal_parameters


def test_run_generators_are_reproducible_and_independent():
    a, b = run_generator(5, 2).random(8), run_generator(5, 2).random(8)
    np.testing.assert_array_equal(a, b)
    for other in (run_generator(5, 3), run_generator(6, 2), run_generator(2, 5)):
        assert not np.allclose(other.random(8), a)


def test_draws_give_each_body_a_factor_within_the_percentages(robot):
    o = SimulationOptions(mass_error_percent=5.0, inertia_error_percent=10.0)
    factors = [draw_disturbance(robot, o, run_generator(1, i)) for i in range(1, 41)]
    masses = np.array([d.mass_factors for d in factors])
    inertias = np.array([d.inertia_factors for d in factors])
    assert masses.shape == inertias.shape == (40, robot.n + 1)          # the satellite and every link
    assert np.abs(masses - 1).max() <= 0.05 and np.abs(inertias - 1).max() <= 0.10
    assert np.abs(masses - 1).max() > 0.04 and np.abs(inertias - 1).max() > 0.08     # and fill them


def test_the_direction_mode_does_not_change_the_parameter_errors(robot):
    fixed = draw_disturbance(robot, SimulationOptions(), run_generator(7, 3))
    random = draw_disturbance(robot, SimulationOptions(drift_direction_deg=None), run_generator(7, 3))
    assert fixed.mass_factors == random.mass_factors and fixed.inertia_factors == random.inertia_factors
    np.testing.assert_allclose(fixed.drift, 1e-4 * np.array([-1.0, 1.0]) / math.sqrt(2), rtol=1e-12)
    assert math.hypot(*random.drift) == pytest.approx(1e-4, rel=1e-12)
    # A random direction per run: over 40 runs the drift points into every quadrant.
    drifts = np.array([draw_disturbance(robot, SimulationOptions(drift_direction_deg=None),
                                        run_generator(7, i)).drift for i in range(40)])
    assert len({(x > 0, y > 0) for x, y in drifts}) == 4


def test_no_errors_and_no_drift_give_the_nominal_plant(robot):
    o = SimulationOptions(drift=0.0, mass_error_percent=0.0, inertia_error_percent=0.0)
    d = draw_disturbance(robot, o, run_generator(3, 1))
    assert d.drift == (0.0, 0.0) and d.nominal_parameters
    assert d.mass_factors == (1.0,) * (robot.n + 1)
