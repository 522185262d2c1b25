"""DoorSchedule message <-> ``ev_climate_plant.door_schedule.DoorSchedule`` (the preview's feed)."""
from __future__ import annotations

from ev_climate_msgs.msg import DoorSchedule as DoorScheduleMsg
from ev_climate_msgs.msg import PlannedStop as PlannedStopMsg
from ev_climate_plant.door_schedule import DoorSchedule, PlannedStop

from .conversions import to_time


def door_schedule_message(schedule: DoorSchedule, t_s: float = 0.0) -> DoorScheduleMsg:
    """The message announcing ``schedule`` at simulated time ``t_s`` [s]."""
    msg = DoorScheduleMsg(stops=[PlannedStopMsg(time_s=float(s.time_s), section=s.section,
                                                passengers_boarding=s.passengers_boarding)
                                 for s in schedule.stops])
    msg.header.stamp = to_time(t_s)
    return msg


def schedule_from_message(msg: DoorScheduleMsg) -> DoorSchedule:
    """The core's schedule from a received message (stops sorted by expected time)."""
    stops = (PlannedStop(float(s.time_s), int(s.section), int(s.passengers_boarding)) for s in msg.stops)
    return DoorSchedule(tuple(sorted(stops, key=lambda s: s.time_s)))
