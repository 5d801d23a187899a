"""The CLF row of both layers: the Riccati CLF of a double-integrator error.

For an error ``e`` (here one or two axes) with rate ``ė`` and ``P = [[p_pos, p_cross],
[p_cross, p_vel]]`` per axis (:mod:`quadcbf.certificates.riccati`):

    V   = p_pos |e|² + 2 p_cross eᵀė + p_vel |ė|²
    V̇   = 2 ėᵀ(p_pos e + p_cross ė) + Lᵀë,        L = 2 (p_cross e + p_vel ė),

so ``V̇ + γV <= δ`` is the row ``Lᵀë - δ <= c_V`` with ``c_V = -γV - 2 ėᵀ(p_pos e + p_cross
ė)``. The position layer passes ``e = p - p_ref`` (two axes, ``ë = a - a_ref``); the attitude
layer the roll error and rate with a zero second axis (``ë = φ̈``).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def clf_row(params, first, ey, ez, edy, edz):  # type: ignore[no-untyped-def]
    """``(V, L_y, L_z, c_V)`` of the module docstring for the error ``(ey, ez)`` and its
    rate ``(edy, edz)``, with ``p_pos, p_cross, p_vel, γ`` the four parameters from
    ``params[first]`` on (``Param.CLF_P_POS`` or ``Param.ROLL_P_POS``)."""
    p_pos = params[first]
    p_cross = params[first + 1]
    p_vel = params[first + 2]
    gamma = params[first + 3]
    V = (
        p_pos * (ey * ey + ez * ez)
        + 2.0 * p_cross * (ey * edy + ez * edz)
        + p_vel * (edy * edy + edz * edz)
    )
    grad_y = 2.0 * (p_cross * ey + p_vel * edy)
    grad_z = 2.0 * (p_cross * ez + p_vel * edz)
    c_V = -gamma * V - 2.0 * (
        edy * (p_pos * ey + p_cross * edy) + edz * (p_pos * ez + p_cross * edz)
    )
    return V, grad_y, grad_z, c_V
