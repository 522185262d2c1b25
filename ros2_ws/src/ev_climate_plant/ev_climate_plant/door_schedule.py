"""The announced door schedule (V2X / dispatch preview) derived from a scenario (no ROS imports).

The plant node publishes it once (``/plant/door_schedule``, latched); the pure closed loop passes
the same object to the controller. The truth is ``scenario.door_events``; the announcement is
that truth bent by ``scenario.door_forecast`` (delay, unannounced openings, cancelled stops), so
a wrong forecast is a scenario field, validated like the rest.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional


@dataclass(frozen=True)
class PlannedStop:
    """One announced stop: expected opening time [s], door section 1..4, persons boarding [-]."""

    time_s: float
    section: int
    passengers_boarding: int = 0


@dataclass(frozen=True)
class DoorSchedule:
    """Upcoming stops, sorted by expected opening time."""

    stops: tuple[PlannedStop, ...]

    def next_after(self, t_s: float) -> Optional[PlannedStop]:
        """The first stop expected at or after ``t_s`` [s], or None."""
        return next((s for s in self.stops if s.time_s >= t_s - 1e-9), None)


def announced_schedule(scenario: Any) -> Optional[DoorSchedule]:
    """What the feed announces for ``scenario``, or None when it announces nothing."""
    fc = scenario.door_forecast
    if not fc.announced:
        return None
    stops = [PlannedStop(max(0.0, e.time_s - fc.delay_s), e.section, e.passengers_boarding)
             for k, e in enumerate(scenario.door_events) if k not in fc.unannounced]
    stops += [PlannedStop(s.time_s, s.section, s.passengers_boarding) for s in fc.cancelled]
    return DoorSchedule(tuple(sorted(stops, key=lambda s: s.time_s)))
