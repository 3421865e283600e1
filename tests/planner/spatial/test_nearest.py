"""planner.spatial.nearest (modelgen/kernels/nearest3d.c) against the brute force it replaces,
``SpatialSpace.distance`` over every node then the first least: the same node and the same distance
to the last bit, on spatial-hinge's Panda (21 numbers a node), for nodes sampled as the search
samples its seeds and for the hard cases: duplicated rows (the lowest index wins), a query at a
node, attitudes of opposite sign (the same rotation), attitudes a few units in the last
place apart with no other difference (where the kernel's bounds are tightest and libm's acos and
NumPy's arccos disagree most), a prefix of a tree's array, and a NaN (its node is a candidate: the first NaN, as
NumPy's argmin).
The kernel returns few candidates; bad arguments are refused."""
from __future__ import annotations

import numpy as np
import pytest

from planner.spatial.nearest import SpatialNearest, close_pairs
from planner.spatial.space import SpatialSpace


@pytest.fixture(scope="module")
def space(ctx):
    return SpatialSpace.for_scenario(ctx.scenario)


@pytest.fixture(scope="module")
def nearest(ctx, space):
    return SpatialNearest(ctx.model, space)


def brute(space, nodes, count, x):
    d = space.distance(nodes[:count], x)
    i = int(d.argmin())
    return i, float(d[i])


def same(a, b) -> bool:
    """The same node and the same distance, bit for bit (NaN equal to NaN)."""
    return a[0] == b[0] and np.float64(a[1]).tobytes() == np.float64(b[1]).tobytes()


def test_sampled_nodes_and_seeds_give_the_brute_forces_node_and_distance(space, nearest):
    rng = np.random.default_rng(5)
    for m in (1, 2, 7, 100, 1500):
        nodes = space.sample(rng, m)
        for x in space.sample(rng, 40):
            assert same(nearest.nearest(nodes, m, x), brute(space, nodes, m, x))


def test_a_tree_of_close_nodes_gives_the_brute_forces_node(space, nearest):
    """Nodes a search grows: small steps from one another, seeds close to them."""
    rng = np.random.default_rng(6)
    nodes = np.cumsum(1e-3 * rng.standard_normal((800, space.dim)), axis=0) + space.sample(rng, 1)
    nodes[:, :4] /= np.linalg.norm(nodes[:, :4], axis=1, keepdims=True)
    for i in rng.integers(0, len(nodes), 60):
        x = nodes[i] + 1e-6 * rng.standard_normal(space.dim)
        assert same(nearest.nearest(nodes, len(nodes), x), brute(space, nodes, len(nodes), x))


def test_ties_go_to_the_lowest_index_and_a_query_at_a_node_is_at_distance_zero(space, nearest):
    rng = np.random.default_rng(7)
    nodes = space.sample(rng, 50)
    nodes[[11, 30, 44]] = nodes[30]                   # three copies of one row
    nodes[20, :4] = -nodes[30, :4]                     # and one with the opposite quaternion, a tie too
    nodes[20, 4:] = nodes[30, 4:]
    x = nodes[30] + 1e-9
    assert nearest.nearest(nodes, 50, x)[0] == brute(space, nodes, 50, x)[0] == 11
    at = nearest.nearest(nodes, 50, nodes[44])
    assert same(at, brute(space, nodes, 50, nodes[44])) and at[0] == 11
    assert at[1] < 1e-7           # not 0: |e|^2 of a sampled attitude is 1 within a unit, acos of that is not 0


def test_attitudes_a_few_units_in_the_last_place_apart(space, nearest):
    """Only the attitude differs, by angles of 1e-8 down to 1e-16 rad: the lower bound 8 (1 - c)
    is within a relative 1e-16 of the metric there, and the two arccos disagree by a unit."""
    rng = np.random.default_rng(8)
    for _ in range(40):
        base = space.sample(rng, 1)[0]
        nodes = np.repeat(base[None, :], 64, axis=0)
        angles = 10.0 ** rng.uniform(-16, -8, 64)
        axis = rng.standard_normal((64, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        w, v = base[0], base[1:4]
        half = angles / 2
        nodes[:, 0] = np.cos(half) * w - np.sin(half) * (axis @ v)
        nodes[:, 1:4] = np.cos(half)[:, None] * v + np.sin(half)[:, None] * (w * axis + np.cross(axis, v))
        assert same(nearest.nearest(nodes, 64, base), brute(space, nodes, 64, base))


def test_only_the_first_count_rows_are_searched_and_candidates_are_few(space, nearest):
    rng = np.random.default_rng(9)
    nodes = space.sample(rng, 300)
    x = nodes[250] + 1e-7                             # nearest to a row past the count
    assert same(nearest.nearest(nodes, 200, x), brute(space, nodes, 200, x))
    assert nearest.nearest(nodes, 200, x)[0] < 200
    base = nodes.__array_interface__["data"][0]
    counts = [nearest._fn(base, 300, nearest._x_addr, *nearest._addrs) for nearest._x[:] in space.sample(rng, 20)]
    assert 1 <= max(counts) <= 10


def test_a_nan_gives_the_brute_forces_first_nan(space, nearest):
    rng = np.random.default_rng(10)
    nodes = space.sample(rng, 40)
    x = space.sample(rng, 1)[0]
    nodes[17, 12] = np.nan
    assert same(nearest.nearest(nodes, 40, x), brute(space, nodes, 40, x)) and nearest.nearest(nodes, 40, x)[0] == 17
    clean = space.sample(rng, 40)
    x[5] = np.nan
    assert same(nearest.nearest(clean, 40, x), brute(space, clean, 40, x))


def test_an_array_reshaped_in_place_after_a_query_is_checked_again(space, nearest):
    nodes = space.sample(np.random.default_rng(12), 7)
    nearest.nearest(nodes, 7, nodes[0])
    nodes.shape = (21, 7)                    # the same buffer: 147 numbers, no longer rows of 21
    with pytest.raises(ValueError, match="rows of 21"):
        nearest.nearest(nodes, 21, nodes[0])


def test_bad_arguments_are_refused(ctx, space, nearest):
    nodes = space.sample(np.random.default_rng(11), 10)
    for count in (0, 11):
        with pytest.raises(ValueError, match="count"):
            nearest.nearest(nodes, count, nodes[0])
    for bad in (nodes[:, :-1].copy(), np.asfortranarray(nodes), nodes.astype(np.float32)):
        with pytest.raises(ValueError, match="C-contiguous float array of rows of 21"):
            nearest.nearest(bad, 5, nodes[0])
    other = SpatialSpace(n=3, q_low=space.q_low[:3], q_high=space.q_high[:3], rate_bound=space.rate_bound[:6],
                         center=space.center, max_tilt=space.max_tilt)
    with pytest.raises(ValueError, match="a model of 7 joints and a space of 3"):
        SpatialNearest(ctx.model, other)


def brute_pairs(rows, queries, bound):
    """The nearest row below the bound of each query, the squared differences summed as the kernel
    sums them (four running sums over blocks of four coordinates, added in order, then the rest
    one by one); ties to the lower index."""
    diff2 = (rows[None, :, :] - queries[:, None, :]) ** 2
    blocks = diff2.shape[2] // 4 * 4
    lanes = np.zeros((len(queries), len(rows), 4))
    for k in range(0, blocks, 4):
        lanes = lanes + diff2[:, :, k:k + 4]
    s = lanes[:, :, 0] + lanes[:, :, 1] + lanes[:, :, 2] + lanes[:, :, 3]
    for k in range(blocks, diff2.shape[2]):
        s = s + diff2[:, :, k]
    index = s.argmin(axis=1) if len(rows) else np.zeros(len(queries), dtype=int)
    least = s[np.arange(len(queries)), index] if len(rows) else np.full(len(queries), np.inf)
    inside = least < bound * bound                  # cKDTree's test
    return np.where(inside, np.sqrt(least), np.inf), np.where(inside, index, -1)


def test_close_pairs_are_the_brute_forces_and_scipys(ctx, space):
    """The tree connection's close pairs: the brute force's nodes and distances to the last bit, and
    SciPy's cKDTree's (which the connection used before): the same rows, at the same distances."""
    from scipy.spatial import cKDTree
    rng = np.random.default_rng(11)
    for trial in range(30):
        rows = space.sample(rng, int(rng.integers(1, 600)))
        queries = space.sample(rng, int(rng.integers(1, 200)))
        near = rng.integers(0, len(rows), len(queries) // 2)
        queries[::2][:len(near)] = rows[near] + 10 ** rng.uniform(-6, -1) * rng.standard_normal((len(near), space.dim))
        if trial % 3 == 0:
            rows = np.concatenate([rows, rows[:5]])       # duplicated rows: the lower index wins
        bound = 10 ** rng.uniform(-2, 0.5)
        if trial % 3 == 1:                                # a bound at a pair's distance, or an ulp off it
            nearest_d = brute_pairs(rows, queries, np.inf)[0]
            bound = nearest_d[int(rng.integers(0, len(queries)))]
            bound = (bound, np.nextafter(bound, 0.0), np.nextafter(bound, np.inf))[trial % 9 // 3]
        dist, index = close_pairs(ctx.model, rows, queries, bound)
        want_d, want_i = brute_pairs(rows, queries, bound)
        assert np.array_equal(index, want_i) and dist.tobytes() == want_d.tobytes()
        oracle_d, oracle_i = cKDTree(rows).query(queries, distance_upper_bound=bound)
        found = np.isfinite(dist)
        assert np.array_equal(found, np.isfinite(oracle_d))
        np.testing.assert_allclose(dist[found], oracle_d[found], rtol=1e-15)
        assert np.array_equal(rows[index[found]], rows[oracle_i[found]])   # the same row, or its duplicate


def test_close_pairs_ties_go_to_the_lower_index_whichever_is_met_first(ctx, space):
    """Two rows as far from the query, on either side of it along the coordinate of widest spread,
    the higher index on the lower side (met first by a scan along it): the lower index wins."""
    rows = space.sample(np.random.default_rng(13), 50)
    axis = int(np.argmax(rows.max(axis=0) - rows.min(axis=0)))
    query = rows[10].copy()
    query[axis] = 0.5
    rows[10], rows[40] = query, query
    rows[10, axis], rows[40, axis] = 0.75, 0.25       # exact: both 0.25 away
    dist, index = close_pairs(ctx.model, rows, query[None], 1.0)
    assert index[0] == 10 and dist[0] == 0.25


def test_close_pairs_search_a_box_exactly_as_far_as_the_best_so_far(ctx, space):
    """Sixteen rows the k-d tree splits into two leaves of eight along coordinate 0; the query is
    0.25 from both boxes and from one row in each, the higher index in the leaf searched first: the
    other leaf, exactly as far as the best so far, is searched too, and its lower index wins."""
    rng = np.random.default_rng(14)
    rows = rng.uniform(-1.0, 1.0, (16, space.dim))
    rows[:, 0] = np.r_[rng.uniform(0.75, 2.0, 8), rng.uniform(-1.0, 0.25, 8)]
    query = np.zeros(space.dim)
    query[0] = 0.5
    rows[3], rows[12] = query, query
    rows[3, 0], rows[12, 0] = 0.75, 0.25
    dist, index = close_pairs(ctx.model, rows, query[None], 1.0)
    assert index[0] == 3 and dist[0] == 0.25


def test_close_pairs_of_many_equal_rows_give_the_lowest_of_them(ctx, space):
    """Equal rows (one leaf, measured once) among others: the lowest index of the equal ones where
    they are nearest; with a NaN in one of them, that one is no one's nearest."""
    rng = np.random.default_rng(16)
    same = space.sample(rng, 1)[0]
    # Twenty equal rows below twenty others in every coordinate: the first split gives them a
    # subtree of their own, in the order the split's selection left them.
    rows = np.concatenate([same + rng.uniform(1.0, 2.0, (20, space.dim)), np.repeat(same[None], 20, axis=0)])
    rows = rows[rng.permutation(len(rows))]
    equal = np.flatnonzero((rows == same).all(axis=1))
    queries = np.vstack([same + 1e-4, rows[np.setdiff1d(np.arange(len(rows)), equal)[:5]]])
    dist, index = close_pairs(ctx.model, rows, queries, 100.0)
    want_d, want_i = brute_pairs(rows, queries, 100.0)
    assert np.array_equal(index, want_i) and dist.tobytes() == want_d.tobytes() and index[0] == equal[0]
    rows[equal[0], 2] = np.nan
    dist, index = close_pairs(ctx.model, rows, same[None] + 1e-4, 10.0)
    assert index[0] == equal[1]


def test_close_pairs_never_keep_a_nan_row_met_among_others(ctx, space):
    """Six rows, one leaf, measured in order: a NaN row met after the best so far leaves it."""
    rows = space.sample(np.random.default_rng(15), 6)
    rows[4, 1] = np.nan                  # in the first block of four: no early exit before it
    dist, index = close_pairs(ctx.model, rows, rows[1:2] + 1e-3, 1e3)
    assert index[0] == 1


def test_close_pairs_of_nothing_and_bad_shapes(ctx, space):
    rng = np.random.default_rng(12)
    rows = space.sample(rng, 10)
    dist, index = close_pairs(ctx.model, rows[:0], rows, 1.0)
    assert np.all(np.isinf(dist)) and np.all(index == -1)
    dist, index = close_pairs(ctx.model, rows, rows[:0], 1.0)
    assert dist.shape == index.shape == (0,)
    with pytest.raises(ValueError, match="columns"):
        close_pairs(ctx.model, rows[:, :-1], rows, 1.0)
    for column in (5, int(np.argmax(rows.max(axis=0) - rows.min(axis=0)))):
        nan = rows.copy()            # a NaN off the first split's coordinate and on it
        nan[3, column] = np.nan
        dist, index = close_pairs(ctx.model, nan, rows, 1e3)      # every row within the bound
        assert index[3] != 3 and np.array_equal(np.delete(index, 3), np.delete(np.arange(10), 3))
    dist, index = close_pairs(ctx.model, rows, np.where(np.arange(len(rows))[:, None] == 2, np.nan, rows), 1e-9)
    assert index[2] == -1 and np.isinf(dist[2]) and index[1] == 1             # a NaN query finds none
