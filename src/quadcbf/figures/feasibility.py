"""The panel grid of feasibility maps (:mod:`quadcbf.feasibility`): one row per
``(α, β)``, one column per obstacle speed scale, feasible cells shaded green, infeasible red,
obstacles grey with 1 s of their (scaled) motion as arrows."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.patches import Ellipse

from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Shape

if TYPE_CHECKING:  # the maps are computed upstream (a flight is built for them)
    from quadcbf.feasibility import FeasibilityMap


def _draw(ax: Axes, fmap: FeasibilityMap) -> None:
    """One panel: feasible cells shaded, obstacles with their (scaled) velocity arrows."""
    y0, y1, z0, z1 = fmap.arena
    shade = np.ma.masked_invalid(fmap.feasible)
    cmap = ListedColormap(["#f4c7c3", "#b7e1cd"]).with_extremes(bad="white")
    ax.imshow(shade, origin="lower", extent=(y0, y1, z0, z1), cmap=cmap, vmin=0, vmax=1,
              interpolation="nearest", aspect="equal")
    for row in fmap.table:
        centre = (row[Obstacle.CENTRE_Y], row[Obstacle.CENTRE_Z])
        if row[Obstacle.SHAPE] == Shape.ELLIPSE.value:
            patch: Circle | Ellipse = Ellipse(
                centre, 2 * row[Obstacle.SIZE_A], 2 * row[Obstacle.SIZE_B],
                angle=math.degrees(row[Obstacle.ANGLE]), color="0.35",
            )
        else:
            patch = Circle(centre, row[Obstacle.SIZE_A], color="0.35")
        ax.add_patch(patch)
        vy, vz = row[Obstacle.VELOCITY_Y], row[Obstacle.VELOCITY_Z]
        if vy or vz:
            ax.arrow(centre[0], centre[1], vy, vz, width=0.02, head_width=0.18,
                     length_includes_head=True, color="black", clip_on=True)
    ax.set_xlim(y0, y1)
    ax.set_ylim(z0, z1)
    ax.tick_params(labelsize=6)


def feasibility_figure(
    maps: Sequence[Sequence[FeasibilityMap]],
    gains: Sequence[tuple[float, float]],
    speed_scales: Sequence[float],
    title: str,
) -> Figure:
    """The panel grid of ``maps[r][c]`` (gains ``gains[r]``, speed scale ``speed_scales[c]``),
    each panel titled with its gains, scale and feasible share."""
    fig = Figure(figsize=(2.6 * len(speed_scales) + 0.6, 2.6 * len(gains) + 0.8))
    axes = fig.subplots(len(gains), len(speed_scales), squeeze=False)
    for r, (alpha, beta) in enumerate(gains):
        for c, scale in enumerate(speed_scales):
            fmap = maps[r][c]
            ax = axes[r][c]
            _draw(ax, fmap)
            ax.set_title(f"α={alpha:g}, β={beta:g}, speed ×{scale:g}: "
                         f"{100 * fmap.fraction:.0f}% feasible", fontsize=7)
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    return fig
