"""MuJoCo as an independent plant (issue 9; the optional extra ``mujoco``).

The planar vehicle as an MJCF model: one body on a slide joint along ``y``, a slide joint
along ``z`` and a hinge about ``x`` (``qpos = (y, z, φ)``), its mass and roll inertia from
the plant array (the truth's: mismatch included), gravity ``-g ẑ``, no contacts, and two
thrust actuators on sites at ``y = ∓l`` in the body frame pushing along the body's ``z``
axis (the left and right rotor forces). MuJoCo integrates it with its own RK4 at
``timestep = dt / substeps``; nothing of ours computes its dynamics.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import TrueState
from quadcbf.kernels.plant import rotor_forces

Array = NDArray[np.float64]

MJCF = """
<mujoco model="planar_quadrotor">
  <option timestep="{timestep!r}" gravity="0 0 {gravity!r}" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="vehicle">
      <joint name="y" type="slide" axis="0 1 0" damping="0" armature="0"/>
      <joint name="z" type="slide" axis="0 0 1" damping="0" armature="0"/>
      <joint name="roll" type="hinge" axis="1 0 0" damping="0" armature="0"/>
      <inertial pos="0 0 0" mass="{mass!r}" diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>
      <geom type="box" size="{arm!r} 0.01 0.01" contype="0" conaffinity="0" mass="0"/>
      <site name="left" pos="0 {left!r} 0"/>
      <site name="right" pos="0 {arm!r} 0"/>
    </body>
  </worldbody>
  <actuator>
    <general name="rotor_left" site="left" gear="0 0 1 0 0 0"/>
    <general name="rotor_right" site="right" gear="0 0 1 0 0 0"/>
  </actuator>
</mujoco>
"""


def available() -> bool:
    """Whether the ``mujoco`` package imports."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def model_xml(plant: Array, timestep: float) -> str:
    """The MJCF of the module docstring for the plant array ``plant``."""
    arm = float(plant[PlantParam.ARM])
    return MJCF.format(timestep=float(timestep), gravity=-float(plant[PlantParam.GRAVITY]),
                       mass=float(plant[PlantParam.MASS]),
                       inertia=float(plant[PlantParam.INERTIA]), arm=arm, left=-arm)


class MujocoPlant:
    """The MuJoCo model, stepped with the applied inputs ``(u1, u2)`` held over a tick."""

    def __init__(self, plant: Array, timestep: float) -> None:
        import mujoco

        self.mujoco: Any = mujoco
        self.plant = plant
        self.model = mujoco.MjModel.from_xml_string(model_xml(plant, timestep))
        self.data = mujoco.MjData(self.model)

    def reset(self, x: Array) -> None:
        """Set MuJoCo's state to ``x`` (:class:`TrueState` or ``State`` order)."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = (x[TrueState.Y], x[TrueState.Z], x[TrueState.PHI])
        self.data.qvel[:] = (x[TrueState.VY], x[TrueState.VZ], x[TrueState.OMEGA])

    def step(self, x: Array, u1: float, u2: float, substeps: int) -> None:
        """``substeps`` MuJoCo steps with ``u`` held; writes the new state into ``x``."""
        left, right = rotor_forces(u1, u2, self.plant)
        self.data.ctrl[:] = (left, right)
        for _ in range(substeps):
            self.mujoco.mj_step(self.model, self.data)
        x[TrueState.Y], x[TrueState.Z], x[TrueState.PHI] = self.data.qpos
        x[TrueState.VY], x[TrueState.VZ], x[TrueState.OMEGA] = self.data.qvel
        if len(x) > TrueState.F_LEFT:
            x[TrueState.F_LEFT], x[TrueState.F_RIGHT] = left, right
