"""The plant of the physics engine a configuration names (``PlantConfig.engine``): pybullet's
:class:`~delta_sim.plant.DeltaPlant` or MuJoCo's :class:`~delta_sim.mujoco_plant.MujocoDeltaPlant`.

Here, not in :mod:`.plant`: the MuJoCo plant is built on :mod:`.plant`, which therefore cannot
import it.
"""
from __future__ import annotations

from delta_description import DeltaRobot

from .plant import ClosedChainPlant, DeltaPlant, PlantConfig


def make_plant(robot: DeltaRobot, config: PlantConfig | None = None) -> ClosedChainPlant:
    """The plant of ``config.engine`` (default pybullet)."""
    config = config or PlantConfig()
    if config.engine == 'mujoco':
        from .mujoco_plant import MujocoDeltaPlant      # here: pybullet-only users need no MuJoCo
        return MujocoDeltaPlant(robot, config)
    return DeltaPlant(robot, config)
