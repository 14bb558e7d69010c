"""The robustness scenarios of the paper (Section VI) as plant and sensor settings.

===============  =========================================================================
``nominal``      nothing injected
``disturbance``  Eq. 36: d(t) = 1.5e5 exp(-2t) sin(500t) N m on all joints, 5 <= t <= 6 s
``payload``      0.5 kg on the platform (the controllers' model does not know it)
``noise``        uniform +-0.5 deg on the joint positions the controller sees
===============  =========================================================================

Sensor model: the controller sees ``measure(q, qd)``. Position noise is
uniform, seeded (numpy PCG64), independent per joint and sample. Velocity
comes from the drive's own velocity estimate, modelled noise-free by default
(as in the paper, which corrupts the positions only); with
``velocity_from_position=True`` it is the backward difference of the noisy
position through a first-order low-pass of ``velocity_cutoff`` rad/s, as a
drive that only has an encoder would do.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from delta_description.names import SCENARIOS

from .plant import PlantConfig, paper_disturbance

PAYLOAD_MASS = 0.5                 # kg, the paper's "critical payload"
NOISE_AMPLITUDE = math.radians(0.5)  # rad, the paper's +-0.5 deg


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    noise_amplitude: float = 0.0       # rad, half-width of the uniform position noise
    seed: int = 0
    velocity_from_position: bool = False
    velocity_cutoff: float = 200.0     # rad/s

    def __post_init__(self):
        if not (self.noise_amplitude >= 0 and math.isfinite(self.noise_amplitude)):
            raise ValueError(f'noise_amplitude must be >= 0 rad, got {self.noise_amplitude}')
        if not self.velocity_cutoff > 0:
            raise ValueError('velocity_cutoff must be > 0 rad/s')


class Sensor:
    """What the controller sees of the true (q, qd). Seeded, with explicit state and reset()."""

    def __init__(self, config: SensorConfig, period: float):
        self.config = config
        self.period = period
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.config.seed)
        self._prev_q = None
        self._vel = np.zeros(3)

    def noise_draws(self, n: int) -> np.ndarray:
        """The position noise of the next n measurements (n, 3) rad, drawn now from this sensor's
        stream: the same numbers n calls of :meth:`measure` would add (the fused offline loop)."""
        cfg = self.config
        if cfg.noise_amplitude > 0:
            return self._rng.uniform(-cfg.noise_amplitude, cfg.noise_amplitude, size=(n, 3))
        return np.zeros((n, 3))

    def measure(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        q = np.asarray(q, dtype=float)
        if cfg.noise_amplitude > 0:
            q = q + self._rng.uniform(-cfg.noise_amplitude, cfg.noise_amplitude, size=3)
        if not cfg.velocity_from_position:
            return q, np.asarray(qd, dtype=float).copy()
        if self._prev_q is None:
            self._vel = np.asarray(qd, dtype=float).copy()
        else:
            raw = (q - self._prev_q) / self.period
            k = 1.0 - math.exp(-cfg.velocity_cutoff * self.period)
            self._vel = self._vel + k * (raw - self._vel)
        self._prev_q = q
        return q, self._vel.copy()


def scenario(name: str, period: float = 1e-3, seed: int = 0) -> tuple[PlantConfig, SensorConfig]:
    """Plant and sensor settings of a named scenario; unknown names list the valid ones."""
    if name not in SCENARIOS:
        raise ValueError(f'unknown scenario {name!r}; valid: {", ".join(SCENARIOS)}')
    plant = PlantConfig(period=period,
                        disturbance=paper_disturbance if name == 'disturbance' else None,
                        payload=PAYLOAD_MASS if name == 'payload' else 0.0)
    sensor = SensorConfig(noise_amplitude=NOISE_AMPLITUDE if name == 'noise' else 0.0, seed=seed)
    return plant, sensor
