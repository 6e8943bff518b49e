"""What a run tells the outside world: the ``Reporter`` protocol the CLI implements (Rich bars or
plain lines) and a silent one for library callers and tests."""

from __future__ import annotations

from typing import Protocol

from ..results import ObjectResult


class Reporter(Protocol):
    """What the run tells the outside world; the CLI implements it with Rich or plain lines."""

    def info(self, message: str) -> None: ...
    def warn(self, message: str) -> None: ...
    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None: ...
    # ``prim`` names the object when several are in flight (worker processes); None: the last started.
    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None: ...
    def object_finished(self, result: ObjectResult) -> None: ...


class SilentReporter:
    def info(self, message: str) -> None:
        pass

    def warn(self, message: str) -> None:
        pass

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        pass

    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None:
        pass

    def object_finished(self, result: ObjectResult) -> None:
        pass
