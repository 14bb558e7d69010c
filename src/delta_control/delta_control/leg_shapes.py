r"""The shape of a smooth pick-and-place leg (no ROS; geometry only, timed in delta_control.timing).

The blended leg (:func:`delta_control.timing.blended_path`) is the polyline up, across, down with
its two corners rounded; its tight corners make the platform slow down twice. A smooth leg is one
curve in the vertical plane of the pick point :math:`a` and the place point :math:`b`: the quintic
Bézier, symmetric about the midpoint when both ends are at the same height, with control points

.. math::  P_0 = a,\; P_1 = a + k h_1 e_z,\; P_2 = a + w\,d + k e_z,\;
           P_3 = b - w\,d + k e_z,\; P_4 = b + k h_1 e_z,\; P_5 = b

(:math:`d = b - a`, :math:`e_z` up; with ends at two heights each half's heights count from its own
end). It leaves the pick point and reaches the place point vertically
(:math:`P_1 - P_0 \parallel e_z`), and :math:`k` is set so that its highest point is exactly the
lift above the higher end: the same ends and the same height as the blended leg. Two numbers choose
the shape: ``ratio`` :math:`= h_1` (how steeply it leaves: large, a tall start; small, a flat arc)
and ``inner`` :math:`= w` (where the inner control points stand along the way, 0 to 0.5).

What a smooth leg gives up: it reaches the full lift only away from its ends (mid-way for the
flatter shapes; a steep one, ``ratio`` above about 2, has two humps near a quarter and three
quarters of the way), where the blended leg is at the lift from one blend length after the pick
point. :meth:`LegShape.height_at` gives its height
along the way, for a cell to check its clearance over what stands near the pick and place points.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

# a cycle's leg (pick_place.path): the blended polyline (the cycle's literal geometry), the fastest
# smooth leg, or the faster of the two (delta_control.timing.plan_cycle)
PATHS = ('blended', 'smooth', 'fastest')
# the curve is sampled this densely before it is resampled by arc length
_DENSE = 4001
_PEAK_GRID = 2001


@dataclasses.dataclass(frozen=True)
class LegShape:
    """A smooth leg from ``pick`` to ``place`` peaking ``lift`` m above the higher end (m,
    ``delta_base``); ``ratio`` > 0 and ``inner`` in [0, 0.5] choose its shape (module docstring)."""
    pick: tuple[float, float, float]
    place: tuple[float, float, float]
    lift: float
    ratio: float
    inner: float

    def __post_init__(self):
        if not (self.lift > 0 and self.ratio > 0 and 0.0 <= self.inner <= 0.5):
            raise ValueError(f'a smooth leg needs lift > 0, ratio > 0 and 0 <= inner <= 0.5, got lift '
                             f'{self.lift!r}, ratio {self.ratio!r}, inner {self.inner!r}')

    def control_points(self) -> np.ndarray:
        """The six control points (6, 3), m."""
        a, b = np.asarray(self.pick, dtype=float), np.asarray(self.place, dtype=float)
        d = b - a
        # heights above each half's own end, before the common scale k
        rise = np.array([0.0, self.ratio, 1.0, 1.0, self.ratio, 0.0])
        base = np.array([a[2], a[2], a[2], b[2], b[2], b[2]])
        horizontal = np.array([a, a, a + self.inner * d, b - self.inner * d, b, b])
        horizontal[:, 2] = base
        k = _peak_scale(horizontal, rise, max(a[2], b[2]) + self.lift)
        out = horizontal.copy()
        out[:, 2] += k * rise
        return out

    def sample(self, step: float) -> tuple[np.ndarray, np.ndarray]:
        """(s (M,), p (M, 3)): the curve about every ``step`` m, s the cumulative chord length (as
        :func:`delta_control.timing.blended_path` samples its path)."""
        dense = bezier(self.control_points(), np.linspace(0.0, 1.0, _DENSE))
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        s = np.linspace(0.0, chord[-1], max(int(np.ceil(chord[-1] / step)), 2) + 1)
        p = np.stack([np.interp(s, chord, dense[:, k]) for k in range(3)], axis=1)
        return s, p

    def height_at(self, fraction) -> np.ndarray:
        """The curve's height (m) above the pick point where it has covered ``fraction`` (0-1) of the
        horizontal way."""
        p = bezier(self.control_points(), np.linspace(0.0, 1.0, _DENSE))
        a, b = np.asarray(self.pick, dtype=float), np.asarray(self.place, dtype=float)
        d = (b - a)[:2]
        along = (p[:, :2] - a[:2]) @ d / max(float(d @ d), 1e-300)
        return np.interp(fraction, along, p[:, 2] - a[2])


def bezier(control: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The Bézier curve of ``control`` (n+1, 3) at parameters ``w`` (M,) in [0, 1]: (M, 3)."""
    w = np.asarray(w, dtype=float)[:, None]
    n = len(control) - 1
    return sum(math.comb(n, k) * w ** k * (1 - w) ** (n - k) * control[k] for k in range(n + 1))


def _peak_scale(horizontal: np.ndarray, rise: np.ndarray, top: float) -> float:
    """The k that puts the highest point of the curve with control points ``horizontal + k rise``
    at ``top``: its height is increasing in k (every Bernstein weight is positive), so bisection."""
    w = np.linspace(0.0, 1.0, _PEAK_GRID)
    low_end, high_end = bezier(horizontal, w)[:, 2], bezier(np.c_[np.zeros((6, 2)), rise], w)[:, 2]

    def peak(k):
        return float(np.max(low_end + k * high_end))    # the curve is linear in k
    lo, hi = 0.0, 1.0
    while peak(hi) < top:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if peak(mid) < top else (lo, mid)
    return 0.5 * (lo + hi)
