"""planner.validity.motion.EdgeValidator with a stand-in checker (a forbidden band of the first joint angle):
the densified configurations of an edge (subdivision count, its cap, the start left out, rates dropped), edges
that cross the band between their states, and whole paths, whose first point is checked too."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from planner.validity.motion import EdgeValidator

MODEL = SimpleNamespace(n=2)        # all the validator reads of a model is n (the checker gets it passed on)
COM = (0.25, -0.5)


class BandChecker:
    """Invalid where the first joint angle lies strictly inside (lo, hi); records every call."""

    def __init__(self, lo: float = 0.7, hi: float = 0.8):
        self.lo, self.hi, self.calls = lo, hi, []

    def valid_config_rows(self, model, configs, com):
        self.calls.append((model, np.array(configs), np.array(com)))
        return ~((configs[:, 1] > self.lo) & (configs[:, 1] < self.hi))


def node(theta1: float, sat: float = 0.0) -> np.ndarray:
    """A node [Θ, θ1, θ2, rates...] with rates that must not be checked."""
    return np.array([sat, theta1, 0.0, 9.0, 9.0, 9.0])


def test_configurations_subdivide_by_the_largest_step_and_leave_out_the_start():
    v = EdgeValidator(MODEL, BandChecker(), COM, resolution=0.25)
    start = node(0.0)[None, :]
    states = np.stack([node(0.5), node(1.0)])[None, :, :]
    cfg = v.configurations(start, states)
    # Steps of 0.5 at resolution 0.25: m = 2 points per step, the state itself last; only (Θ, θ) kept.
    assert cfg.shape == (1, 4, 3)
    np.testing.assert_allclose(cfg[0, :, 1], [0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(cfg[0, :, [0, 2]], 0.0)


def test_configurations_cap_the_subdivisions_and_share_them_across_the_batch():
    v = EdgeValidator(MODEL, BandChecker(), COM, resolution=0.25, max_subdivisions=8)
    start = np.stack([node(0.0), node(0.0)])
    # The second edge's step (100 rad) would need 400 subdivisions: capped at 8, for both edges of the batch.
    states = np.stack([node(0.5), node(100.0)])[:, None, :]
    cfg = v.configurations(start, states)
    assert cfg.shape == (2, 8, 3)
    np.testing.assert_allclose(cfg[0, :, 1], 0.5 * np.arange(1, 9) / 8)
    np.testing.assert_allclose(cfg[1, :, 1], 100.0 * np.arange(1, 9) / 8)
    # A zero-length edge still checks its state once.
    assert v.configurations(start[:1], start[:1, None, :]).shape == (1, 1, 3)


def test_an_edge_crossing_the_band_between_its_states_is_invalid_at_a_fine_resolution_only():
    start = node(0.0)[None, :]
    states = np.stack([node(0.5), node(1.0)])[None, :, :]        # passes θ1 = 0.75, inside (0.7, 0.8)
    fine = EdgeValidator(MODEL, BandChecker(), COM, resolution=0.25)
    coarse = EdgeValidator(MODEL, BandChecker(), COM, resolution=0.5)   # checks 0.5 and 1.0 only
    assert fine(start, states).tolist() == [False]
    assert coarse(start, states).tolist() == [True]


def test_the_edge_start_is_not_checked_and_the_checker_gets_the_model_and_com():
    checker = BandChecker()
    v = EdgeValidator(MODEL, checker, COM, resolution=0.25)
    start = np.stack([node(0.75), node(0.0)])                      # the first start lies in the band
    states = np.stack([np.stack([node(1.0), node(1.0)]), np.stack([node(0.5), node(0.75)])])
    assert v(start, states).tolist() == [True, False]
    model, rows, com = checker.calls[-1]
    assert model is MODEL and np.array_equal(com, COM) and rows.shape[1] == 3
    # m = 2 (the second edge's 0.5 step): the first edge's rows begin half way from its start, not at it.
    np.testing.assert_array_equal(rows[:4, 1], [0.875, 1.0, 1.0, 1.0])


def test_an_empty_batch_checks_nothing():
    checker = BandChecker()
    out = EdgeValidator(MODEL, checker, COM, 0.25)(np.zeros((0, 6)), np.zeros((0, 4, 6)))
    assert out.dtype == bool and out.shape == (0,) and not checker.calls


def test_valid_path_checks_its_first_point_and_every_segment():
    v = EdgeValidator(MODEL, BandChecker(), COM, resolution=0.25)
    configs = lambda *theta1: np.array([[0.0, t, 0.0] for t in theta1])  # noqa: E731
    assert v.valid_path(configs(0.0, 0.5, 0.6))
    assert not v.valid_path(configs(0.75, 1.0, 1.5))             # only the first point is in the band
    assert not v.valid_path(configs(0.0, 0.5, 1.0))              # the segment 0.5 -> 1.0 crosses it
    assert v.valid_path(configs(0.0)) and not v.valid_path(configs(0.72))     # single points
