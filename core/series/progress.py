"""Long computations as generators: they yield ``(stage, done, total)`` and return their result.

A caller that wants the result at once drives one with :func:`run`; a modal operator steps it
between events; dropping it early changes nothing.
"""

from __future__ import annotations

from typing import Any, Callable, Generator

Steps = Generator[tuple[str, int, int], None, Any]


def run(steps: Steps, progress: Callable[[str, int, int], None] | None = None) -> Any:
    """Drive ``steps`` to its end and return its value; ``progress(stage, done, total)`` is told
    every step (it may raise, e.g. ``KeyboardInterrupt`` to cancel)."""
    while True:
        try:
            stage, done, total = next(steps)
        except StopIteration as stop:
            return stop.value
        if progress is not None:
            progress(stage, done, total)
