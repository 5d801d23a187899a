"""Figures of a flight, drawn from its step log: static panels (paper Figs. 4-9) and a GIF."""

from quadcbf.figures.animation import animate, frame_indices
from quadcbf.figures.plots import (
    Scene,
    certificates_figure,
    controls_figure,
    draw_certificates,
    draw_controls,
    draw_positions,
    draw_trajectory,
    paper_figure,
    save_all,
    states_figure,
    trajectory_figure,
)

__all__ = [
    "Scene",
    "animate",
    "certificates_figure",
    "controls_figure",
    "draw_certificates",
    "draw_controls",
    "draw_positions",
    "draw_trajectory",
    "frame_indices",
    "paper_figure",
    "save_all",
    "states_figure",
    "trajectory_figure",
]
