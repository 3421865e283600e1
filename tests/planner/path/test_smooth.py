"""planner.path.smooth: cosine resampling, shortcutting and corner rounding on synthetic joint paths."""
from __future__ import annotations

import numpy as np

from planner.path.smooth import corner_sweeps, cosine_resample, round_corners, shortcut


def _corner_path(points=41):
    """Two straight legs meeting at a right-angle corner, in a 2-joint space."""
    s = np.linspace(0, 2, points)
    return np.column_stack([np.minimum(s, 1.0), np.maximum(s - 1.0, 0.0)])


def test_cosine_resample_keeps_the_ends_and_spaces_by_the_cosine_law():
    q = _corner_path()
    r = cosine_resample(q, 21)
    assert np.allclose(r[0], q[0]) and np.allclose(r[-1], q[-1])
    seg = np.linalg.norm(np.diff(r, axis=0), axis=1)
    assert seg[0] < seg[len(seg) // 2] and seg[-1] < seg[len(seg) // 2]     # dense at both ends


def test_shortcut_straightens_within_the_window_only_where_acceptable():
    q = _corner_path()
    straight, moves = shortcut(q, 10, 5, lambda cand, i, j: True)
    assert moves > 0 and np.allclose(straight[0], q[0]) and np.allclose(straight[-1], q[-1])
    untouched, none = shortcut(q, 10, 5, lambda cand, i, j: False)
    assert none == 0 and np.array_equal(untouched, q)


def test_round_corners_smooths_a_corner_and_keeps_ends_and_spacing():
    q = _corner_path()
    d2 = lambda p: np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=1).max()
    rounded, sweeps = round_corners(q, 20, lambda p: np.ones(len(p) - 1, dtype=bool), lambda p: p)
    assert sweeps == 20
    assert d2(rounded) < 0.5 * d2(q)
    assert np.array_equal(rounded[0], q[0]) and np.array_equal(rounded[-1], q[-1])
    seg = np.linalg.norm(np.diff(rounded, axis=0), axis=1)
    # Steps across the path only: away from the corner the spacing is that of the input.
    assert np.allclose(seg[:8], 0.05) and np.allclose(seg[-8:], 0.05)
    assert np.all(seg > 0.2 * 0.05)


def test_round_corners_puts_back_points_next_to_failing_segments():
    q = _corner_path()
    # A "collision" wherever the path leaves the two legs by more than 1 mm near the corner:
    # the corner must stay put, the rest may move.
    def segments_ok(p):
        off = np.minimum(np.abs(p[:, 0] - 1.0), np.abs(p[:, 1]))
        near = np.linalg.norm(p - [1.0, 0.0], axis=1) < 0.3
        bad_point = near & (off > 1e-3)
        return ~(bad_point[:-1] | bad_point[1:])

    rounded, _ = round_corners(q, 20, segments_ok, lambda p: p)
    assert segments_ok(rounded).all()
    k = np.argmin(np.linalg.norm(q - [1.0, 0.0], axis=1))
    assert np.allclose(rounded[k], q[k], atol=1e-3)


def test_corner_sweeps_end_when_a_sweep_keeps_neither_half():
    # A segment that fails whatever moves (the path's own): every half-sweep is dropped, the
    # path comes back unchanged, and the sweeps after the first are not tried (they would repeat
    # it exactly); the compiled statement ends there too.
    q = _corner_path()
    calls = []

    def segments_ok(p):
        calls.append(p.copy())
        ok = np.ones(len(p) - 1, dtype=bool)
        ok[5] = False
        return ok

    out = corner_sweeps(q, 20, segments_ok)
    assert np.array_equal(out, q)
    assert len(calls) == 2 * 9         # one sweep: two halves, each 8 attempts and the final check
