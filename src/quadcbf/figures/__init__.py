"""Figures of a flight, drawn from its step log: static panels (paper Figs. 4-9), the
safety diagnostics, an overlay of two or more runs, and an animation (GIF or MP4)."""

from quadcbf.figures.animation import animate
from quadcbf.figures.animation import ffmpeg_executable
from quadcbf.figures.animation import frame_indices
from quadcbf.figures.animation import playback
from quadcbf.figures.plots import OBSTACLE_COLORS
from quadcbf.figures.plots import Collision
from quadcbf.figures.plots import Scene
from quadcbf.figures.plots import certificates_figure
from quadcbf.figures.plots import clearances
from quadcbf.figures.plots import collision_of
from quadcbf.figures.plots import compare_figure
from quadcbf.figures.plots import controls_figure
from quadcbf.figures.plots import draw_certificates
from quadcbf.figures.plots import draw_controls
from quadcbf.figures.plots import draw_positions
from quadcbf.figures.plots import draw_safety
from quadcbf.figures.plots import draw_trajectory
from quadcbf.figures.plots import hocbf_condition
from quadcbf.figures.plots import overlay_figure
from quadcbf.figures.plots import paper_figure
from quadcbf.figures.plots import safety_figure
from quadcbf.figures.plots import safety_outline
from quadcbf.figures.plots import save_all
from quadcbf.figures.plots import save_comparison
from quadcbf.figures.plots import save_overlay
from quadcbf.figures.plots import states_figure
from quadcbf.figures.plots import trajectory_figure

__all__ = [
    "OBSTACLE_COLORS",
    "Collision",
    "Scene",
    "animate",
    "certificates_figure",
    "clearances",
    "collision_of",
    "compare_figure",
    "controls_figure",
    "draw_certificates",
    "draw_controls",
    "draw_positions",
    "draw_safety",
    "draw_trajectory",
    "ffmpeg_executable",
    "frame_indices",
    "hocbf_condition",
    "overlay_figure",
    "paper_figure",
    "playback",
    "safety_figure",
    "safety_outline",
    "save_all",
    "save_comparison",
    "save_overlay",
    "states_figure",
    "trajectory_figure",
]
