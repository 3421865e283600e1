"""The check that a refinement block's compiled functions are the model's library or nothing, for
the planar blocks' tests (tests/planner/refine/test_problem.py) and the spatial attitude block's
(tests/planner/spatial/test_refine.py)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

__all__ = ["assert_the_compiled_block_is_the_models_library_or_nothing"]


def assert_the_compiled_block_is_the_models_library_or_nothing(model, kinds):
    """The block's compiled functions ``kinds``, opened by CasADi from the model's library,
    compute what the loaded model's functions compute; a library that does not (rebuilt meanwhile
    for another robot file, here stood in for by a changed function table) or cannot be opened
    gives none, and the block falls back to CasADi's own evaluation."""
    from planner.refine.problem import compiled_block

    fns = compiled_block(model, kinds)
    assert fns is not None and len(fns) == len(kinds)
    rng = np.random.default_rng(1)
    for kind, f in zip(kinds, fns):
        args = [rng.normal(size=f.size1_in(i)) for i in range(f.n_in())]
        assert np.array_equal(np.asarray(f(*args)).ravel(), np.asarray(model.fn[kind](*args)).ravel())
    last = kinds[-1]

    class Doubled:                      # the loaded function's sizes, other values
        inputs, outputs = model.fn[last].inputs, model.fn[last].outputs

        def __call__(self, *args):
            return 2.0 * np.asarray(model.fn[last](*args))

    class Wider(Doubled):               # one more number in z: another robot of the same name
        inputs = [(name, size + 1) for name, size in model.fn[last].inputs]

    for stand_in in (Doubled(), Wider()):
        assert compiled_block(dataclasses.replace(model, fn={**model.fn, last: stand_in}), kinds) is None
    assert compiled_block(dataclasses.replace(model, library=Path("/nonexistent/lib.so")), kinds) is None
