"""Virtual-to-physical mapping (paper eqs. 7-9, read as in DESIGN §1).

The virtual acceleration ``a`` asks for the thrust-acceleration vector ``f = a + g e_z``.
The desired roll is ``φ_d = atan2(-f_y, f_z)`` (= eq. 9, with the quadrant fixed), and the
desired thrust is either its projection on the current thrust axis
``b(φ) = [-sin φ, cos φ]``, ``u1d = m max(fᵀb(φ), 0)`` (``projection``, the default), or its
norm ``u1d = m |f|`` (``norm``, eq. 7).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray


def thrust_axis(phi: float) -> NDArray[np.float64]:
    """``b(φ) = [-sin φ, cos φ]``: the direction of thrust in the (y, z) plane."""
    return np.array([-math.sin(phi), math.cos(phi)])


def virtual_to_physical(
    a: NDArray[np.float64],
    phi: float,
    mass: float,
    gravity: float,
    mode: Literal["projection", "norm"] = "projection",
) -> tuple[float, float]:
    """``(u1d, φ_d)`` that realise the virtual acceleration ``a`` (see module docstring)."""
    fy = float(a[0])
    fz = float(a[1]) + gravity
    phi_d = math.atan2(-fy, fz)
    if mode == "norm":
        u1d = mass * math.hypot(fy, fz)
    else:
        u1d = mass * max(-fy * math.sin(phi) + fz * math.cos(phi), 0.0)
    return u1d, phi_d
