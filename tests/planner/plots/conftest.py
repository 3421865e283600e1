"""Fixtures of the figure tests: ``figures``, every figure saved during a test."""
from __future__ import annotations

import pytest
from matplotlib.figure import Figure


@pytest.fixture
def figures(monkeypatch):
    """Every figure saved during a test, kept for inspection."""
    made, save = [], Figure.savefig

    def spy(self, *args, **kwargs):
        made.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", spy)
    return made
