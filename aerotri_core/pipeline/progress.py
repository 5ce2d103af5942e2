"""Stage-weighted progress and cancellation of a run, for the caller's callbacks."""

from __future__ import annotations

import time
from collections.abc import Callable

from ..errors import Cancelled


class Progress:
    """Stage-weighted progress and cancellation for the caller's callbacks."""

    WEIGHTS = {"read": 0.05, "refine": 0.05, "frames": 0.05, "relative_orientation": 0.35,
               "absolute_orientation": 0.1, "polynomial_adjustment": 0.05, "bundle": 0.3, "outputs": 0.05}

    def __init__(self, callback: Callable[[float, str], None] | None, cancel: Callable[[], bool] | None) -> None:
        self.callback, self.cancel_cb = callback, cancel
        self.done = 0.0
        self.timings: dict[str, float] = {}
        self._stage: str | None = None
        self._t0 = 0.0

    def stage(self, name: str):
        self._close()
        self.check()
        self._stage, self._t0 = name, time.perf_counter()
        self.report(0.0, name.replace("_", " "))

    def _close(self):
        if self._stage is not None:
            self.timings[self._stage] = self.timings.get(self._stage, 0.0) + time.perf_counter() - self._t0
            self.done += self.WEIGHTS.get(self._stage, 0.0)
            self._stage = None

    def report(self, fraction: float, message: str):
        if self.callback is not None:
            w = self.WEIGHTS.get(self._stage, 0.0) if self._stage is not None else 0.0
            self.callback(min(1.0, self.done + w * max(0.0, min(1.0, fraction))), message)

    def check(self) -> bool:
        if self.cancel_cb is not None and self.cancel_cb():
            raise Cancelled("the run was cancelled")
        return False

    def finish(self):
        self._close()
        if self.callback is not None:
            self.callback(1.0, "done")
