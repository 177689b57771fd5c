"""``quadswarm.viz.style.save_figure``: the layout computed once gives the image matplotlib's own ``savefig`` gives."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from quadswarm.viz.style import fix_layout, new_figure, save_figure


def _figure() -> Figure:
    # a constrained-layout figure whose margins depend on text extents: long tick labels, titles, a legend
    # outside the axes, a colour bar and a figure title
    fig = new_figure(7.0, 4.0)
    axes = fig.subplots(1, 2)
    t = np.linspace(0.0, 15.0, 400)
    axes[0].plot(t, 1e4 * np.sin(t), label="a long legend entry for the sine")
    axes[0].set_ylabel("a y label (m)")
    axes[0].set_title("left panel")
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    im = axes[1].imshow(np.outer(np.arange(20), np.arange(30)))
    fig.colorbar(im, ax=axes[1], label="colour bar label")
    axes[1].set_xlabel("x label")
    fig.suptitle("figure title")
    return fig


def test_save_figure_gives_matplotlibs_image(tmp_path):
    save_figure(_figure(), tmp_path / "ours.png", dpi=150)
    _figure().savefig(tmp_path / "mpl.png", dpi=150, format="png")
    ours = np.asarray(Image.open(tmp_path / "ours.png"))
    theirs = np.asarray(Image.open(tmp_path / "mpl.png"))
    assert ours.shape == theirs.shape
    assert np.array_equal(ours, theirs)


def test_fix_layout_moves_the_axes_once_and_removes_the_engine():
    fig = _figure()
    before = [ax.get_position().bounds for ax in fig.axes]
    fix_layout(fig, 100)
    after = [ax.get_position().bounds for ax in fig.axes]
    assert before != after                       # the constrained layout moved the axes
    assert fig.get_layout_engine() is None
    fig.canvas.draw()                             # later draws keep the positions
    assert [ax.get_position().bounds for ax in fig.axes] == after
