# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared operator plumbing: polls that say why, and the core's typed errors become reports."""

from __future__ import annotations

import functools
import time

from ..bridge import figure
from ..core.errors import PhotoPoseError


def figure_ready(cls, context) -> bool:
    """Whether the scene has a photo (a figure); says so in the poll message when not."""
    if figure.active_or_none(context.scene) is None:
        cls.poll_message_set("Add a photo first")
        return False
    return True


def figure_with(cls, context, wanted, message: str) -> bool:
    """Whether there is a figure and ``wanted(figure)`` holds; the poll message says why not."""
    if not figure_ready(cls, context):
        return False
    if not wanted(figure.active(context.scene)):
        cls.poll_message_set(message)
        return False
    return True


class NeedsFigure:
    """Mixin for operators that work on the active figure."""

    @classmethod
    def poll(cls, context):
        return figure_ready(cls, context)


def reports_errors(execute):
    """Wrap ``execute``: a :class:`PhotoPoseError` or an unreadable file becomes
    ``self.report({'ERROR'}, ...)`` and ``{'CANCELLED'}``."""

    @functools.wraps(execute)
    def wrapper(self, context):
        try:
            return execute(self, context)
        except PhotoPoseError as exc:
            self.report({"ERROR"}, str(exc))
        except OSError as exc:
            self.report({"ERROR"}, f"{getattr(exc, 'filename', '') or 'file'}: {exc.strerror or exc}")
        return {"CANCELLED"}

    return wrapper


class TimedSteps:
    """Mixin for an operator whose work is a generator of ``(stage, done, total)`` steps, run on a
    timer so the UI stays responsive: Blender's progress bar, a status line, and Esc, which closes
    the generator before it changed anything. The operator's :meth:`steps_done` gets the
    generator's return value and finishes (a :class:`PhotoPoseError` there, or from a step, is reported)."""

    #: Seconds of work per timer tick.
    tick = 0.05
    #: What Esc reports.
    cancelled_message = "cancelled: nothing was changed"

    def run_steps(self, context, steps) -> set[str]:
        self._steps = steps
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.progress_begin(0, 1000)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def steps_done(self, context, value) -> set[str]:
        raise NotImplementedError

    def _end_steps(self, context) -> None:
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()
            self._end_steps(context)
            self.report({"WARNING"}, self.cancelled_message)
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        deadline = time.perf_counter() + self.tick
        try:
            while time.perf_counter() < deadline:
                stage, done, total = next(self._steps)
        except StopIteration as stop:
            self._end_steps(context)
            try:
                return self.steps_done(context, stop.value)
            except PhotoPoseError as exc:
                self.report({"ERROR"}, str(exc))
                return {"CANCELLED"}
        except PhotoPoseError as exc:
            self._end_steps(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        context.window_manager.progress_update(int(1000 * done / max(total, 1)))
        context.workspace.status_text_set(f"Photo Pose: {stage} {done}/{total} — Esc to cancel")
        return {"RUNNING_MODAL"}
