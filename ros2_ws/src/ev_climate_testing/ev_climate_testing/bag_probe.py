"""How far a recorder that is still writing has got: the plant steps in the chunks it flushed."""
from __future__ import annotations

import shutil
from pathlib import Path

from rosbags.highlevel import AnyReader

from ev_climate_bag.records import BagError
from ev_climate_bag.recovery import recover_bag
from ev_climate_ros.topics import TOPICS


def flushed_cabin_steps(bag: Path | None, scratch: Path) -> int:
    """``/plant/cabin`` messages in the complete chunks of ``bag`` (0 while it has none, or no
    ``bag`` yet); ``scratch`` is a throwaway folder for the recovered copy."""
    if bag is None:
        return 0
    shutil.rmtree(scratch, ignore_errors=True)
    try:
        recover_bag(bag, scratch)
    except BagError:  # not started yet
        return 0
    with AnyReader([scratch]) as reader:
        cabin = [c for c in reader.connections if c.topic == TOPICS["cabin"]]
        return sum(1 for _ in reader.messages(connections=cabin)) if cabin else 0
