"""When the rise starts and ends: seat-off, end of rise, and time as % of the rise.

A prediction covers **seat-off to standing**, as the study's simulation does (thesis
section 3.3.1; ``docs/validation.md``): its first sample is seat-off, when the thighs
leave the chair with the trunk already swinging forward (the boundary's trunk rate).
With a fixed duration the minimum-effort motion reaches standing well before the last
sample and stands still for the rest, so the **end of the rise** is taken as the first
instant after which every human joint angle (ankle, knee, hip) stays within
:data:`STANDING_TOLERANCE_DEG` of its final, standing value (the same kind of rule as
Yoshioka et al. 2009's "within three standard deviations of the standing posture").

Time as % of the rise: 0 % at seat-off, 100 % at the end of the rise; the standing tail
after it is > 100 %.  A sit-down (``sitstand cycle``: the knee flexes from the first to
the last sample) is read the other way: it starts when the angles first leave the
standing pose by more than the tolerance (0 %) and ends at seat contact, the last
sample (100 %); its standing head is < 0 %.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sitstand.report.run import HUMAN_JOINTS, RunResult, q_key

STANDING_TOLERANCE_DEG = 2.0
"""How close (deg, every human joint) to the standing pose counts as standing."""


@dataclass(frozen=True)
class Phases:
    """The movement's start and end on the run's clock.

    Attributes:
        start_s: seat-off (a rise) or leaving standing (a sit-down), s.
        end_s: end of the rise (standing reached) or seat contact (a sit-down), s.
        first_s, last_s: the trajectory's first and last sample, s.
        rising: True for a rise (seat to standing), False for a sit-down.
    """

    start_s: float
    end_s: float
    first_s: float
    last_s: float
    rising: bool = True

    @property
    def movement_s(self) -> float:
        """The movement's own duration, end minus start, s (> 0)."""
        return self.end_s - self.start_s

    @property
    def start_label(self) -> str:
        return "seat-off" if self.rising else "leaves standing"

    @property
    def end_label(self) -> str:
        return "end of rise" if self.rising else "seat contact"

    @property
    def movement(self) -> str:
        """What 100 % is of: ``"rise"`` or ``"sit-down"``."""
        return "rise" if self.rising else "sit-down"

    def percent(self, t: np.ndarray | float) -> np.ndarray:
        """Time as % of the movement: 0 at the start, 100 at the end."""
        return 100.0 * (np.asarray(t, dtype=float) - self.start_s) / self.movement_s

    def seconds(self, percent: np.ndarray | float) -> np.ndarray:
        """The inverse of :meth:`percent`, s."""
        return self.start_s + np.asarray(percent, dtype=float) / 100.0 * self.movement_s

    def phase(self, t: float) -> str:
        """The phase at time ``t``: the start event, moving, the end event, or standing."""
        tol = 1e-9 * max(1.0, abs(self.last_s))
        if self.rising:
            if t <= self.start_s + tol:
                return "seat-off"
            return "rising" if t < self.end_s - tol else (
                "end of rise" if t <= self.end_s + tol else "standing")
        if t < self.start_s - tol:
            return "standing"
        return "sitting down" if t < self.end_s - tol else "seat contact"


def _first_steady(deviation: np.ndarray) -> int:
    """The first index from which ``deviation`` stays within the tolerance to the end."""
    outside = np.nonzero(deviation > STANDING_TOLERANCE_DEG)[0]
    return int(outside[-1] + 1) if outside.size else 0


def phases(run: RunResult) -> Phases:
    """Seat-off and the end of the rise (or the sit-down's start and seat contact) of a run
    (rules in the module docstring)."""
    t = np.asarray(run.trajectory["time_s"], dtype=float)
    q = np.degrees(np.column_stack([np.asarray(run.trajectory[q_key(j)], dtype=float)
                                    for j in HUMAN_JOINTS]))
    knee = HUMAN_JOINTS.index("knee")
    rising = bool(q[-1, knee] <= q[0, knee])
    if rising:
        k = min(_first_steady(np.abs(q - q[-1]).max(axis=1)), t.size - 1)
        start, end = float(t[0]), float(t[k])
        if end <= start:  # already standing at the first sample: the whole run
            end = float(t[-1])
    else:  # the same rule backwards in time, from the standing first sample
        k = t.size - 1 - _first_steady(np.abs(q - q[0]).max(axis=1)[::-1])
        start, end = float(t[max(k, 0)]), float(t[-1])
        if end <= start:
            start = float(t[0])
    return Phases(start, end, float(t[0]), float(t[-1]), rising)


__all__ = ["STANDING_TOLERANCE_DEG", "Phases", "phases"]
