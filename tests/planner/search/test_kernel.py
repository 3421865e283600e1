"""The compiled BiRRT main loop (modelgen/kernels/search.c) against its Python statement
(planner.search.reference): from the same random seeds they must grow the same trees, node for
node, edge for edge, and end on the same closest pair.  The Python loop takes its nearest
neighbours from the SciPy KD-forest, so this also checks the kernel's own k-d tree (bucketed,
grown by insertion and rebuilt as the tree grows) against SciPy's."""
from __future__ import annotations

import platform
import shutil
from pathlib import Path

import numpy as np
import pytest

from planner import resources
from planner.model import load_model
from planner.scenario import load_scenario, with_settings
from planner.search import grow_birrt, grow_rrt
from planner.search import kernel as search_kernel
from planner.search.kernel import expansion_slots, nearest_within
from planner.search.pep import find_peps
from planner.search.reference import grow_birrt_reference, grow_rrt_reference
from planner.search.variants import PAPER, VARIANTS, ConnectVariant
from planner.validity import CompiledChecker
from planner.validity.reference import CollisionChecker

ROOT = Path(__file__).resolve().parents[3]
CASES = [("scenario_a", "pvm", 1500), ("scenario_b", "pvm", 1500), ("scenario_b", "torque", 300)]


SCALAR = {"pvm_arithmetic": "scalar"}
LANES = {"pvm_arithmetic": "lanes"}


def _setup(name):
    """The scenario with the PVM extension in the generated extend_pvm (scalar; the default is in
    SIMD lanes, which the tests of LANES cover), its model, checker, CoM and PEPs."""
    sc = with_settings(load_scenario(ROOT / "params" / "scenarios" / f"{name}.toml"), SCALAR, "test")
    model = load_model(sc.robot.path)
    reference = CollisionChecker(sc.robot, sc.obstacles, sc.margin)
    com = model.system_com(sc.start.sat_angle, np.array(sc.start.joints))
    peps = find_peps(model, sc, reference, com, sc.settings).nodes
    return sc, model, CompiledChecker(model, reference), com, peps


@pytest.mark.parametrize("name,extension,iterations", CASES)
def test_kernel_grows_the_reference_trees(name, extension, iterations):
    sc, model, checker, com, peps = _setup(name)
    fast = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(11), extension=extension,
                      iterations=iterations)
    slow = grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(11), extension=extension,
                                iterations=iterations)
    _assert_same_search(fast, slow, iterations)
    assert fast.stats["stalled_connections"] > 0      # the progress rule is exercised too


@pytest.mark.parametrize("name,iterations", [("scenario_b", 2000), ("scenario_c", 300)])
def test_the_torque_permutation_grows_the_same_trees_whatever_expansions_it_keeps(monkeypatch, name, iterations):
    """A node's expansion is a function of the node alone, so reading it from the kept expansions
    (search.c, sr_kept_expansion) must grow the trees that propagating every time grows: with none
    kept, with one slot (a node's expansion evicted by almost every other node's) and with the
    default slots, which most expansions read.  Scenario C's 4-joint arm has 81 combinations, more
    than one lanes.c call takes (64): its slots are written in two parts."""
    sc, model, checker, com, peps = _setup(name)
    one_slot = 3 ** model.n * model.substeps * model.node_size * 8          # bytes of one slot
    results = {}
    for budget in (0, one_slot, resources.TORQUE_EXPANSION_BYTES):
        monkeypatch.setattr(resources, "TORQUE_EXPANSION_BYTES", budget)
        results[budget] = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(3), extension="torque",
                                     iterations=iterations)
    none, one, default = results.values()
    assert "expansions_reused" not in none.stats
    assert 0 < one.stats["expansions_reused"] < default.stats["expansions_reused"]
    assert default.stats["expansions_reused"] > 0.5 * default.stats["attempts"]
    for other in (one, default):
        assert other.pair == none.pair and other.distance == none.distance
        assert {k: v for k, v in other.stats.items() if k != "expansions_reused"} == none.stats
        for a, b in zip(other.trees, none.trees):
            k = len(a)
            assert k == len(b) > a.roots
            for field in ("nodes", "parent", "edges", "torques"):
                assert np.array_equal(getattr(a, field)[:k], getattr(b, field)[:k]), field


def test_twins_stay_out_of_the_k_d_tree(monkeypatch):
    """The torque permutation's trees are mostly twins (rows bit for bit an earlier node's): each
    node's first twin, its rank among the distinct rows and the count of distinct rows (the k-d
    tree's rows) are those NumPy finds, and the trees are the reference's (whose forest answers
    the lowest twin too: before it did, this seed's trees differed at a repeated connection step)."""
    kernels = []

    class Recorded(search_kernel.SearchKernel):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            kernels.append(self)

    monkeypatch.setattr("planner.search.birrt.SearchKernel", Recorded)
    sc, model, checker, com, peps = _setup("scenario_b")
    fast = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(8), extension="torque", iterations=600)
    slow = grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(8), extension="torque",
                                iterations=600)
    _assert_same_search(fast, slow, 600)
    for kt in kernels[0].trees:
        count = kt.tree.count
        rows = kt._index.scaled[:count]
        _, first_index, inverse = np.unique(rows.view(np.void(rows.itemsize * rows.shape[1])).ravel(),
                                            return_index=True, return_inverse=True)
        first = first_index[inverse.ravel()]
        assert np.array_equal(kt._index.first[:count], first)
        distinct = np.flatnonzero(first == np.arange(count))
        assert int(kt.c.distinct) == len(distinct) < count                 # twins there are
        rank = np.empty(count, dtype=np.int64)
        rank[distinct] = np.arange(len(distinct))
        assert np.array_equal(kt._index.rank[:count], rank[first])


def test_nearest_within_answers_the_lowest_of_twin_rows():
    """Rows repeated bit for bit stay out of the k-d tree after the first: the answer is still the
    lowest index of the nearest rows, including rows that differ only in the sign of a zero (not
    twins, but at the same distance from every query), and rows one ulp from a twin in any one
    coordinate are not twins."""
    model = load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml").robot.path)
    rng = np.random.default_rng(21)
    dim = model.node_size
    for trial in range(20):
        base = rng.normal(size=(int(rng.integers(1, 60)), dim))
        base[rng.random(base.shape) < 0.2] = 0.0
        nodes = base[rng.integers(0, len(base), int(rng.integers(1, 3000)))]
        signed = rng.random(nodes.shape) < 0.3
        nodes = np.where(signed & (nodes == 0.0), -0.0, nodes)
        near = nodes[rng.integers(0, len(nodes), dim)].copy()
        near[np.arange(dim), np.arange(dim)] = np.nextafter(near[np.arange(dim), np.arange(dim)], np.inf)
        nodes = np.vstack([nodes, near])
        queries = np.vstack([nodes[rng.integers(0, len(nodes), 100 - dim)], near, rng.normal(size=(100, dim))])
        scale = rng.uniform(0.3, 3.0, dim)
        d, j = nearest_within(model, nodes, queries, scale, np.inf)
        # Scaled, then subtracted, as the kernel does: rows one ulp apart may scale to twins.
        brute = np.linalg.norm(queries[:, None] * scale - nodes[None] * scale, axis=2)
        np.testing.assert_array_equal(j[:100], brute[:100].argmin(axis=1))     # argmin: the first of the nearest
        assert np.all(d[:100] == 0.0)
        # Random queries: a near-twin's distance differs from its twin's by rounding, which the
        # kernel and NumPy sum in different orders.
        np.testing.assert_allclose(brute[np.arange(len(queries)), j], brute.min(axis=1), rtol=1e-15, atol=0)


def test_the_kept_expansions_fit_their_bytes():
    per_node = 27 * 4 * 8 * 8                       # the 3-joint arm: 27 combinations of 4 states of 8
    assert expansion_slots(27, 4, 8, 10 ** 6, budget=0) == 0
    assert expansion_slots(27, 4, 8, 10 ** 6, budget=per_node - 1) == 0      # none if one does not fit
    assert expansion_slots(27, 4, 8, 10 ** 6, budget=per_node) == 1
    assert expansion_slots(27, 4, 8, 10 ** 6, budget=100 * per_node + per_node - 1) == 100
    assert expansion_slots(27, 4, 8, 50, budget=100 * per_node) == 50      # no more than the tree's nodes


TWIN_CASES = [("scenario_a", 4, PAPER), ("scenario_a", 9, PAPER),
              ("scenario_a", 6, ConnectVariant(connect_steps=4, bias=0.3)), ("scenario_b", 8, PAPER)]


@pytest.mark.parametrize("name,seed,variant", TWIN_CASES)
def test_the_torque_permutation_grows_the_reference_trees_where_twins_tie(name, seed, variant):
    """Seeds where a twin's distance to the other tree, measured by SciPy's rounding, came out an
    ulp below its first's and took the closest pair in the reference (before it skipped twins, as
    the kernel does), and where the reference's KD-forest picked another twin than the lowest."""
    sc, model, checker, com, peps = _setup(name)
    fast = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(seed), extension="torque",
                      iterations=500, variant=variant)
    slow = grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(seed), extension="torque",
                                iterations=500, variant=variant)
    _assert_same_search(fast, slow, 500)


VARIANT_CASES = [("scenario_a", VARIANTS["birrt-connect"]), ("scenario_b", VARIANTS["birrt-bias"]),
                 ("scenario_b", ConnectVariant(connect_steps=4, bias=0.3))]


@pytest.mark.parametrize("name,variant", VARIANT_CASES)
def test_kernel_grows_the_reference_trees_of_the_connection_variants(name, variant):
    """Connect until stall and the biased sampling (planner/search/variants.py), node for node."""
    sc, model, checker, com, peps = _setup(name)
    fast = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(12), iterations=1500, variant=variant)
    slow = grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(12), iterations=1500,
                                variant=variant)
    _assert_same_search(fast, slow, 1500)
    assert fast.stats == slow.stats
    assert (fast.stats["connect_more"] > 0) == (variant.connect_steps > 1)
    assert (fast.stats["biased_samples"] > 0) == (variant.bias > 0)


def test_the_reference_does_not_state_the_shooting_problem():
    sc, model, checker, com, peps = _setup("scenario_a")
    with pytest.raises(ValueError, match="shooting"):
        grow_birrt_reference(model, sc, checker, com, peps, np.random.default_rng(1), iterations=10,
                             variant=VARIANTS["birrt-shoot"])


def _assert_same_search(fast, slow, iterations):
    assert fast.pair == slow.pair and fast.distance == pytest.approx(slow.distance, rel=1e-12, abs=0)
    for key in ("attempts", "rejected", "repeated_connections", "stalled_connections", "nodes"):
        assert fast.stats[key] == slow.stats[key], key
    assert fast.stats["attempts"] > 0.5 * iterations
    for a, b in zip(fast.trees, slow.trees):
        k = len(a)
        assert k == len(b) and k > a.roots
        assert np.array_equal(a.nodes[:k], b.nodes[:k])
        assert np.array_equal(a.edges[:k], b.edges[:k])
        assert np.array_equal(a.torques[:k], b.torques[:k])
        # Nearest-node ties between twins (the torque permutation's trees are mostly twins) go to
        # the lowest index in both, so the parents are the same too.
        assert np.array_equal(a.parent[:k], b.parent[:k])


def test_no_node_is_added_twice_by_repeated_connection_steps():
    sc, model, checker, com, peps = _setup("scenario_a")
    result = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(5), iterations=3000)
    assert result.stats["repeated_connections"] > 0
    for tree in result.trees:
        nodes = tree.nodes[:len(tree)]
        assert len(np.unique(nodes, axis=0)) == len(nodes)


@pytest.mark.parametrize("name", ["scenario_a", "scenario_b"])
def test_rrt_kernel_grows_the_reference_tree(name):
    sc, model, checker, com, _ = _setup(name)
    fast = grow_rrt(model, sc, checker, com, np.random.default_rng(4), iterations=1500)
    slow = grow_rrt_reference(model, sc, checker, com, np.random.default_rng(4), iterations=1500)
    assert fast.pair == slow.pair and fast.distance == pytest.approx(slow.distance, rel=1e-12, abs=0)
    for key in ("attempts", "rejected", "nodes"):
        assert fast.stats[key] == slow.stats[key], key
    a, b = fast.trees[0], slow.trees[0]
    k = len(a)
    assert k == len(b) > 1
    for name_ in ("nodes", "parent", "edges", "torques"):
        assert np.array_equal(getattr(a, name_)[:k], getattr(b, name_)[:k]), name_


@pytest.mark.parametrize("name,variant", [("scenario_a", PAPER), ("scenario_b", VARIANTS["birrt-connect"])])
def test_with_pvm_in_lanes_the_kernel_grows_the_reference_trees(name, variant):
    """pvm_arithmetic = "lanes": the kernel extends both trees' random seeds in one lane call, the
    reference one node at a time through PVMLaneExtender; a lane's result does not depend on the
    others in its call, so the trees are the same, node for node.  They are not the scalar trees."""
    sc, model, checker, com, peps = _setup(name)
    lanes = with_settings(sc, LANES, "test")
    fast = grow_birrt(model, lanes, checker, com, peps, np.random.default_rng(13), iterations=1500, variant=variant)
    slow = grow_birrt_reference(model, lanes, checker, com, peps, np.random.default_rng(13), iterations=1500,
                                variant=variant)
    _assert_same_search(fast, slow, 1500)
    scalar = grow_birrt(model, sc, checker, com, peps, np.random.default_rng(13), iterations=1500, variant=variant)
    k = min(len(fast.trees[0]), len(scalar.trees[0]))
    assert not np.array_equal(fast.trees[0].edges[:k], scalar.trees[0].edges[:k])
    # The same extensions to rounding: the first edges (before any decision went the other way).
    assert np.allclose(fast.trees[0].edges[1:20], scalar.trees[0].edges[1:20], rtol=1e-12, atol=1e-14)


def test_rrt_kernel_with_pvm_in_lanes_grows_the_reference_tree():
    sc, model, checker, com, _ = _setup("scenario_a")
    lanes = with_settings(sc, LANES, "test")
    fast = grow_rrt(model, lanes, checker, com, np.random.default_rng(6), iterations=1500)
    slow = grow_rrt_reference(model, lanes, checker, com, np.random.default_rng(6), iterations=1500)
    assert fast.pair == slow.pair and fast.distance == slow.distance
    for key in ("attempts", "rejected", "nodes"):
        assert fast.stats[key] == slow.stats[key], key
    k = len(fast.trees[0])
    for name_ in ("nodes", "parent", "edges", "torques"):
        assert np.array_equal(getattr(fast.trees[0], name_)[:k], getattr(slow.trees[0], name_)[:k]), name_


def _same_trees(a, b):
    assert a.pair == b.pair and a.distance == b.distance and a.stats == b.stats
    for x, y in zip(a.trees, b.trees):
        k = len(x)
        assert k == len(y) > x.roots
        for field in ("nodes", "parent", "edges", "torques"):
            assert np.array_equal(getattr(x, field)[:k], getattr(y, field)[:k]), field


def test_the_block_size_does_not_change_the_search():
    sc, model, checker, com, peps = _setup("scenario_a")
    runs = [grow_birrt(model, with_settings(sc, {"batch": batch}, "test"), checker, com, peps,
                       np.random.default_rng(3), iterations=1200) for batch in (97, 2048)]
    _same_trees(*runs)


def kd_order_nearest(nodes, queries, scale, bound):
    """The brute force of the k-d tree's bounded query, its distances summed in its order (the even
    coordinates in sequence, the odd ones in sequence, then the two; modelgen/kernels/kd_distance.h):
    (distances, inf where none is below the bound; indices, len(nodes) where none is)."""
    e = (nodes * scale)[None, :, :] - (queries * scale)[:, None, :]
    even, odd = np.zeros(e.shape[:2]), np.zeros(e.shape[:2])
    for k in range(0, e.shape[2], 2):
        even, odd = even + e[:, :, k] ** 2, odd + e[:, :, k + 1] ** 2
    d2 = even + odd
    j = d2.argmin(axis=1)                          # the first least: ties to the lowest index
    least = d2[np.arange(len(queries)), j]
    inside = least < bound * bound
    return np.where(inside, np.sqrt(least), np.inf), np.where(inside, j, len(nodes))


def _build_without(model, robot_path, folder, undefined, monkeypatch):
    """The model compiled again in ``folder`` with the macros ``undefined`` (-U...) added to the flags."""
    import modelgen.build as build
    import modelgen.compile as compile_

    copy = folder / model.robot.name
    copy.mkdir(parents=True)
    for f in build.model_dir(model.robot).iterdir():
        if f.is_file():
            shutil.copy2(f, copy / f.name)
    with monkeypatch.context() as patch:
        patch.setattr(compile_, "CFLAGS", (*compile_.CFLAGS, *undefined))
        return load_model(robot_path, folder, log=lambda msg: None)


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"), reason="SSE2 and AVX are x86-64's")
@pytest.mark.slow
def test_the_distances_in_avx_sse2_and_plain_c_are_the_same_sums(tmp_path, monkeypatch):
    """The k-d tree's distances with a leaf's rows four at a time (AVX), two (SSE2) and one (plain
    C) are the same sums, bit for bit: the same trees (Scenario B's 3-joint arm), and the brute
    force's nearest nodes and distances in kd_distance.h's order (also for Scenario C's 4-joint arm,
    whose configuration ends inside a pair of coordinates)."""
    row_lanes = lambda m: getattr(m.lib, f"{m.robot.c_name}_search_row_lanes")()
    sc, model, checker, com, peps = _setup("scenario_b")
    if row_lanes(model) != 4:
        pytest.skip("the model's library was not compiled for AVX (a portable build or a CPU without it)")
    four = load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_c.toml").robot.path)
    variants = (("-U__AVX__",), ("-U__AVX__", "-U__SSE2__"))
    builds = {m.robot.name: [m] + [_build_without(m, m.robot.path, tmp_path / f"{m.robot.name}-{k}", undefined,
                                                   monkeypatch) for k, undefined in enumerate(variants)]
              for m in (model, four)}
    assert all([row_lanes(m) for m in b] == [4, 2, 1] for b in builds.values())
    rng = np.random.default_rng(21)
    for b in builds.values():
        dim = b[0].node_size
        for trial in range(6):
            nodes = rng.normal(size=(int(rng.integers(1, 1500)), dim))
            queries = rng.normal(size=(200, dim))
            queries[::2] = nodes[rng.integers(0, len(nodes), 100)] + 1e-3 * rng.normal(size=(100, dim))
            scale, bound = rng.uniform(0.3, 3.0, dim), (np.inf, 1.0, 0.05)[trial % 3]
            want_d, want_j = kd_order_nearest(nodes, queries, scale, bound)
            for m in b:
                d, j = nearest_within(m, nodes, queries, scale, bound)
                assert np.array_equal(j, want_j) and d.tobytes() == want_d.tobytes()
    runs = [grow_birrt(m, sc, CompiledChecker(m, checker.reference), com, peps, np.random.default_rng(8),
                       iterations=1500) for m in builds[model.robot.name]]
    _same_trees(runs[0], runs[1])
    _same_trees(runs[0], runs[2])


def test_nearest_within_finds_the_nearest_node_inside_the_bound():
    """The k-d tree's bounded nearest-node query (the tree connection's close pairs) against
    SciPy's cKDTree, and against brute force in its own order to the last bit."""
    from scipy.spatial import cKDTree
    model = load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml").robot.path)
    rng = np.random.default_rng(5)
    dim = model.node_size
    for trial in range(40):
        nodes = rng.normal(size=(int(rng.integers(1, 2500)), dim))
        queries = rng.normal(size=(int(rng.integers(0, 300)), dim))
        queries[::2] = nodes[rng.integers(0, len(nodes), len(queries[::2]))] + 1e-3 * rng.normal(size=(1, dim))
        scale, bound = rng.uniform(0.3, 3.0, dim), 10 ** rng.uniform(-2.5, 0.5)
        d, j = nearest_within(model, nodes, queries, scale, bound)
        oracle_d, oracle_j = cKDTree(nodes * scale).query(queries * scale, distance_upper_bound=bound)
        np.testing.assert_array_equal(j, oracle_j)
        np.testing.assert_allclose(d, oracle_d, rtol=1e-15)
        want_d, want_j = kd_order_nearest(nodes, queries, scale, bound)
        assert np.array_equal(j, want_j) and d.tobytes() == want_d.tobytes()       # the kernel's own sums
        brute = np.linalg.norm((queries[:, None] - nodes[None]) * scale, axis=2)
        inside = brute.min(axis=1) < bound
        np.testing.assert_array_equal(np.isfinite(d), inside)
        np.testing.assert_array_equal(j[inside], brute[inside].argmin(axis=1))


def test_nearest_within_is_exact_below_float_resolution_and_beyond_float_range():
    """The k-d tree's boxes are floats rounded outward: rows closer together than a float can tell
    apart, and rows beyond the float range, are still found exactly (a box rounded to the nearest
    float would leave some of its own rows outside and prune them)."""
    model = load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml").robot.path)
    rng = np.random.default_rng(11)
    dim = model.node_size
    for centre, spread in ((1.0, 1e-10), (-3.0e38, 1e24), (5.0e39, 1e27), (0.0, 1e-42)):
        nodes = centre + spread * rng.normal(size=(3000, dim))
        queries = np.vstack([nodes[rng.integers(0, len(nodes), 200)],
                             centre + spread * rng.normal(size=(200, dim))])
        scale = np.ones(dim)
        d, j = nearest_within(model, nodes, queries, scale, np.inf)
        brute = np.linalg.norm((queries[:, None] - nodes[None]) * scale, axis=2)
        np.testing.assert_array_equal(brute[np.arange(len(queries)), j], brute.min(axis=1))
        assert np.all(d[:200] == 0.0)


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"), reason="MXCSR is x86-64's")
def test_nearest_within_is_exact_in_denormals_are_zero_mode(tmp_path):
    """A process whose CPU reads subnormals as zero (the mode any library linked with -ffast-math
    sets): rows within 1e-38 of zero, whose nearest float bounds would be subnormal, stay inside
    their boxes."""
    import ctypes
    import subprocess

    helper = tmp_path / "mxcsr.c"
    helper.write_text("#include <xmmintrin.h>\n"
                      "unsigned int daz_on(void) { unsigned int m = _mm_getcsr(); _mm_setcsr(m | 0x8040); return m; }\n"
                      "void daz_off(unsigned int m) { _mm_setcsr(m); }\n")
    subprocess.run(["cc", "-O1", "-fPIC", "-shared", "-o", str(tmp_path / "mxcsr.so"), str(helper)], check=True)
    mxcsr = ctypes.CDLL(str(tmp_path / "mxcsr.so"))
    mxcsr.daz_on.restype, mxcsr.daz_off.argtypes = ctypes.c_uint, [ctypes.c_uint]
    model = load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml").robot.path)
    rng = np.random.default_rng(12)
    nodes = 1e-40 * rng.normal(size=(2000, model.node_size))
    queries = nodes[rng.integers(0, len(nodes), 300)]
    scale = np.ones(model.node_size)
    saved = mxcsr.daz_on()
    try:
        d, j = nearest_within(model, nodes, queries, scale, np.inf)
    finally:
        mxcsr.daz_off(saved)
    assert np.all(d == 0.0)
    assert np.array_equal(nodes[j], queries)


def test_nearest_within_gives_ties_to_the_lowest_index_and_handles_empty_input():
    model = load_model(load_scenario(ROOT / "params" / "scenarios" / "scenario_a.toml").robot.path)
    dim, ones = model.node_size, np.ones(model.node_size)
    nodes = np.zeros((50, dim))
    nodes[[7, 20, 33]] = 1.0                 # three equally near the query
    d, j = nearest_within(model, nodes, np.full((1, dim), 1.5), ones, 10.0)
    assert j[0] == 7 and d[0] == pytest.approx(0.5 * np.sqrt(dim))
    mirrored = np.zeros((100, dim))        # two subtrees exactly as near: the lower index must still win
    mirrored[:50, 0] = 1.0 + 0.1 * np.arange(50)
    mirrored[50:, 0] = -1.0 - 0.1 * np.arange(50)
    assert nearest_within(model, mirrored, np.zeros((1, dim)), ones, 10.0)[1][0] == 0
    assert nearest_within(model, mirrored[::-1].copy(), np.zeros((1, dim)), ones, 10.0)[1][0] == 49
    d, j = nearest_within(model, nodes, np.full((1, dim), 9.0), ones, 1.0)      # none within the bound
    assert j[0] == len(nodes) and d[0] == np.inf
    d, j = nearest_within(model, np.zeros((0, dim)), np.zeros((2, dim)), ones, 1.0)
    assert list(j) == [0, 0] and np.all(np.isinf(d))
    assert nearest_within(model, nodes, np.zeros((0, dim)), ones, 1.0)[0].shape == (0,)
    with pytest.raises(ValueError, match=f"{dim} columns"):
        nearest_within(model, nodes[:, :2], nodes, ones, 1.0)
    bad = nodes.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        nearest_within(model, bad, nodes, ones, 1.0)
    for bound in (-1.0, np.nan):
        with pytest.raises(ValueError, match="bound >= 0"):
            nearest_within(model, nodes, nodes, ones, bound)
    assert np.all(nearest_within(model, nodes, nodes, ones, np.inf)[1] < len(nodes))     # inf: no bound
