"""What tight_layout guaranteed, for figures whose margins are given in inches: every axes' labels,
tick labels, title and legend lie inside the figure, none reaches into another axes, and the
figure's suptitle overlaps no axes."""
from __future__ import annotations

from matplotlib.text import Text


def assert_labels_inside(fig) -> None:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    page, axes = fig.bbox, fig.axes
    for ax in axes:
        box = ax.get_tightbbox(renderer)
        assert page.x0 - 0.5 <= box.x0 and box.x1 <= page.x1 + 0.5, (ax.get_title(), box, page)
        assert page.y0 - 0.5 <= box.y0 and box.y1 <= page.y1 + 0.5, (ax.get_title(), box, page)
        for other in axes:
            if other is not ax:
                assert not box.overlaps(other.get_window_extent(renderer)), (ax.get_title(), other.get_title())
    for title in (t for t in fig.findobj(Text) if t.figure is fig and t.get_text() == fig.get_suptitle() != ""):
        box = title.get_window_extent(renderer)
        assert box.y1 <= page.y1 and all(not box.overlaps(ax.get_tightbbox(renderer)) for ax in axes)
