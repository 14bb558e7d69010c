"""The offline runner's control period compiled: measurement, the fused controller tick, the record.

Why: in the offline loop everything but the physics engine is per-period Python (the sensor, five
input checks, the tick's wrapper, the record's row writes): about as much time as a pybullet step.
Each law's ``compiled_period`` (delta_control.kernel.fused_period with the law's own law function)
runs those in one compiled call per period; the plant's own :meth:`~delta_sim.plant.ClosedChainPlant.advance` (torque path,
substeps, divergence check) and the engine stay what they are. This module names the record's
rows and the period's statuses for the runner (written once, in delta_control.kernel).

The measurement is the true angle plus the sensor's own noise draw
(:meth:`delta_sim.scenarios.Sensor.noise_draws`). test_offline.py checks the fused loop against
the per-object loop (``run_offline(fused=False)``) for every law and scenario: bitwise equal.
"""
from __future__ import annotations

from delta_control.kernel import (BAD_INPUT, NON_FINITE_TORQUE, P, PD, Q, Q_MEASURED, QD, ROWS,  # noqa: F401
                                  S_ROW, SATURATED_ROW, TAU_ROW)
from delta_control.tick_core import MEM_DFRAC, MEM_FRAC, OUT_ROWS  # noqa: F401
