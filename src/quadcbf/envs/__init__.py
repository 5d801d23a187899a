"""Gymnasium environments (the optional extra ``gym``: ``pip install quadcbf[gym]``).

Importing this package registers ``quadcbf/PlanarQuadObstacles-v0``::

    import gymnasium
    import quadcbf.envs  # noqa: F401  (registers the environment)
    env = gymnasium.make("quadcbf/PlanarQuadObstacles-v0", scenario="dense6", filter=True)

Keyword arguments of :func:`gymnasium.make` go to :class:`QuadcbfEnv`.
"""

from __future__ import annotations

import gymnasium

from quadcbf.envs.planar import QuadcbfEnv
from quadcbf.envs.planar import SafetyFilterWrapper

ENV_ID = "quadcbf/PlanarQuadObstacles-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="quadcbf.envs.planar:QuadcbfEnv")

__all__ = ["ENV_ID", "QuadcbfEnv", "SafetyFilterWrapper"]
