# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators (``PHOTOPOSE_OT_*`` <-> ``bpy.ops.photo_pose.*``): thin, they call ``bridge``."""

from . import bonemap, detect, photo, place, pose, series

classes = (photo.classes + place.classes + detect.classes + pose.classes + series.classes
           + bonemap.classes)
