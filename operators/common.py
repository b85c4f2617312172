# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared operator plumbing: polls that say why, and the core's typed errors become reports."""

from __future__ import annotations

import functools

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
