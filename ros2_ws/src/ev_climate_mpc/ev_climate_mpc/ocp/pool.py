"""Built OCPs kept for reuse within one process: a layer of a later run with the same build
inputs takes a built one instead of building its own.

Building an OCP (the predictor's RK4 graph, the stage function, its derivatives, the generated
C of the QP data) costs about a second; a sweep worker runs hundreds of closed loops whose
controllers differ only in data (the scenario's set points, the observations), so each worker
builds each distinct OCP once. The key is everything the build reads (the layer, the vehicle,
the tuning, the solver options, bounds); the data a solve reads is passed at every solve.

An OCP holds the state of its run (the warm start of the real-time iteration), so it is lent to
one owner at a time: ``acquire`` hands out a free OCP of the key (reset: no warm start) or builds
one, and takes it back when its owner is garbage-collected. Two live layers never share one; a
layer never sees anything of an earlier run but the built functions (HPIPM is not warm-started
from its workspace: every QP starts from HPIPM's own initial point). An OCP that failed a solve
is not lent again (``reusable``): after a QP with NaN data HPIPM's structures fail on valid data.
"""
from __future__ import annotations

import hashlib
import json
import threading
import weakref
from collections import OrderedDict
from typing import Any, Callable

#: Most distinct keys kept [-]: a sweep varies the controllers' vehicle in a few parameters at a
#: few levels (a Morris grid has 4), each key holds one or two OCPs of ~1-5 MB.
MAX_KEYS = 32


def build_key(*parts: Any) -> str:
    """A stable digest of the build inputs (pydantic models, dataclasses, arrays, numbers)."""
    return hashlib.sha256(json.dumps([_plain(p) for p in parts], sort_keys=True).encode()).hexdigest()


def _plain(value: Any) -> Any:
    """JSON-able form of a build input; repr() of floats keeps every bit."""
    if hasattr(value, "model_dump"):
        return _plain(value.model_dump(mode="python"))
    if hasattr(value, "__dataclass_fields__"):
        return {k: _plain(getattr(value, k)) for k in value.__dataclass_fields__}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if isinstance(value, float):
        return repr(value)
    return value


class OcpPool:
    """Free built OCPs by key, lent to one owner at a time (module docstring)."""

    def __init__(self, max_keys: int = MAX_KEYS) -> None:
        self._free: OrderedDict[str, list[Any]] = OrderedDict()
        self._lock = threading.Lock()
        self.max_keys = max_keys
        self.builds = 0  #: OCPs built through the pool in this process [-]
        self.reuses = 0  #: OCPs lent again [-]

    def acquire(self, key: str, build: Callable[[], Any], owner: object) -> Any:
        """A reset OCP of ``key`` for ``owner``: a free one, or ``build()``; returned to the pool
        when ``owner`` is garbage-collected."""
        ocp = None
        with self._lock:
            free = self._free.get(key, [])
            while free and ocp is None:
                candidate = free.pop()
                # checked again here: a caller may have kept using it after its owner went
                ocp = candidate if getattr(candidate, "reusable", True) else None
            if ocp is not None:
                self._free.move_to_end(key)
                self.reuses += 1
        if ocp is None:
            ocp = build()
            with self._lock:
                self.builds += 1
        ocp.reset()
        weakref.finalize(owner, self._release, key, ocp)
        return ocp

    def _release(self, key: str, ocp: Any) -> None:
        if not getattr(ocp, "reusable", True):  # a failed solve: its structures are not trusted
            return
        with self._lock:
            self._free.setdefault(key, []).append(ocp)
            self._free.move_to_end(key)
            while len(self._free) > self.max_keys:
                self._free.popitem(last=False)

    def clear(self) -> None:
        """Forget every free OCP (lent ones come back when their owners go)."""
        with self._lock:
            self._free.clear()


#: The process's pool, used by both MPC layers.
OCP_POOL = OcpPool()
