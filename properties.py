# SPDX-License-Identifier: GPL-3.0-or-later
"""Everything Photo Pose keeps lives under ``scene.photo_pose`` (saved in the .blend, undoable):
a list of figures, one per photo, each with its markers' model, near ends, scale and rig."""

from __future__ import annotations

import math
import re

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)

from .bridge import figure, series, single
from .core.errors import PhotoPoseError
from .core.model import load_model, preset_names
from .core.solve import solver

_MODEL_ITEMS = [(name, load_model(name).name.replace("_", " ").title(), load_model(name).description[:200])
                for name in preset_names()] + [(figure.CUSTOM, "Custom (JSON)", "A model loaded from a JSON file")]


#: ``(property group, property)`` whose last value was refused: its update callback is skipped.
_REFUSED: set[tuple[int, str]] = set()


def _refuse(owner, key: str) -> None:
    _REFUSED.add((owner.as_pointer(), key))


def _unless_refused(key: str, update):
    """``update``, skipped once after a refused assignment of ``key`` (Blender calls it anyway)."""

    def run(self, context):
        token = (self.as_pointer(), key)
        if token in _REFUSED:
            _REFUSED.discard(token)
            return None
        return update(self, context)

    return run


def _bounded(key: str, default: float, low: float, high: float, update=None) -> dict:
    """``get``/``set`` for a float property stored under its own name (as Blender stores any
    property, so saved files read the same): a value that is not a finite number is refused (the
    property keeps its value and ``update`` is not run; Blender itself would store NaN and turn
    1e300 into 3.4e38), a finite one is clamped to ``low``-``high`` as Blender clamps its own."""

    def get(self):
        return self.get(key, default)

    def set(self, value):
        if math.isfinite(value):
            self[key] = min(max(float(value), low), high)
        else:
            _refuse(self, key)

    options = {"get": get, "set": set, "min": low, "max": high}
    if update is not None:
        options["update"] = _unless_refused(key, update)
    return options


def _figure_of(item):
    """The figure a segment item belongs to (its path is ``photo_pose.figures[i].segments[k]``)."""
    match = re.match(r"photo_pose\.figures\[(\d+)\]", item.path_from_id())
    return item.id_data.photo_pose.figures[int(match.group(1))]


def _on_near(self, context):
    fig = _figure_of(self)
    fig.status = ""
    series.record_override(fig, "near", self.name, float(self.near_b), context.scene.frame_current)
    message = single.safe_repose(fig)       # an error outranks the baked series' hint
    if message:
        fig.status = message


def _on_length(self, context):
    fig = _figure_of(self)
    fig.status = single.safe_repose(fig)


class PHOTOPOSE_PG_segment(bpy.types.PropertyGroup):
    a: StringProperty(name="First joint")
    b: StringProperty(name="Second joint")
    length: FloatProperty(name="Length", soft_min=0.01, precision=3,
                          **_bounded("length", 0.0, 1e-6, 1e6, update=_on_length),
                          description="Relative length of the segment (the model's units)")
    near_b: BoolProperty(name="Second joint nearer", default=True, update=_on_near,
                         description="Which end of the segment is nearer the camera")


def _on_bone(self, context):
    fig = _figure_of(self)
    fig.status = single.safe_repose(fig)


def _on_map_root(self, context):
    self.status = single.safe_repose(self)


def _is_armature(self, obj):
    return obj.type == "ARMATURE"


def _on_rig(self, context):
    # the picker lists armatures only (poll), but Python may assign any object: refused here,
    # the rig before it put back
    if self.rig is not None and self.rig.type != "ARMATURE":
        name = self.rig.name
        self.rig = self.previous_rig
        self.status = f"'{name}' is not an armature: the rig must be one (the generated rig or your character)"
    elif self.previous_rig != self.rig:
        self.previous_rig = self.rig


class PHOTOPOSE_PG_bone(bpy.types.PropertyGroup):
    """One row of a bone map: the bone that follows a model segment or body part (empty: none)."""

    segment: StringProperty(name="Part", description="Model segment, or body part (head, clavicle, hand, foot, toes)")
    bone: StringProperty(name="Bone", update=_on_bone,
                         description="Bone of the rig that follows this segment or part (empty: no bone; a girdle "
                         "then only twists its neighbours)")
    chain: StringProperty(name="Chain", update=_on_bone,
                          description="Further bones sharing the turn of a spine or of a neck and head, each a child "
                          "of the one before, separated by commas (empty: the one bone)")


_KINDS = [("closure", "Closure", "Two joints coincide, or are 'value' apart"),
          ("coplanar", "Coplanar", "Four or more joints lie on one plane"),
          ("colinear", "Colinear", "Three or more joints lie on one line"),
          ("perpendicular", "Perpendicular", "Two segments are at right angles"),
          ("angle", "Angle", "Two segments make 'value' degrees")]


class PHOTOPOSE_PG_constraint(bpy.types.PropertyGroup):
    kind: EnumProperty(name="Kind", items=_KINDS, default="coplanar")
    joints: StringProperty(name="Joints", description="Joint names, separated by commas")
    segments: StringProperty(name="Segments", description="Two segment names, separated by a comma")
    value: FloatProperty(name="Value", description="Distance (closure) or degrees (angle)",
                         **_bounded("value", 0.0, -1e6, 1e6))


class PHOTOPOSE_PG_minimum(bpy.types.PropertyGroup):
    s: FloatProperty(name="s", precision=5)
    residual: FloatProperty(name="Residual", precision=8)


def _get_s(self):
    return self.get(figure.S_VALUE, 1.0)


def _set_s(self, value):
    if not math.isfinite(value):
        self.status = "s must be a finite number of pixels per unit; it is unchanged"
        _refuse(self, "s")
        return
    low = figure.s_min(self)
    # the property is float32: s_min read back and written again is a rounding below it, not the
    # user asking for less
    if value < low * (1 - 1e-6):
        self.status = f"s cannot go below s_min = {low:.4g} (set by segment '{figure.limiting(self) or '?'}')"
    elif low > 0 and value > solver.MAX_S_FACTOR * low:
        self.status = f"s cannot go above {solver.MAX_S_FACTOR:.0e} x s_min"
        value = solver.MAX_S_FACTOR * low
    else:
        self.status = ""
    self[figure.S_VALUE] = max(value, low)


def _get_s_factor(self):
    low = figure.s_min(self)
    return self.s / low if low > 0 else 1.0


def _set_s_factor(self, value):
    low = figure.s_min(self)
    if math.isfinite(value) and low > 0:
        self.s = max(float(value), 1.0) * low        # through s: its checks, override and repose


def _on_s(self, context):
    series.record_override(self, "s", "", float(self.s), context.scene.frame_current)
    message = single.safe_repose(self)
    if message:
        self.status = message


def _on_model(self, context):
    # what was made for the old model (bone map, series choices, flags) no longer fits: cleared,
    # and the status line says so
    try:
        self.status = single.model_switched(self)
    except PhotoPoseError as exc:
        self.status = str(exc)


def _on_lens(self, context):
    single.lens_changed(self)


_LENS_MODES = [("PHOTO", "From Photo", "The lens the photo's EXIF gives (orthographic when it gives none)"),
               ("EQUIVALENT", "35 mm Equivalent", "A typed 35 mm-equivalent focal length (a phone's main "
                "camera: about 26 mm)"),
               ("SENSOR", "Focal and Sensor", "A typed focal length and the sensor's width, in mm"),
               ("NONE", "Unknown (Orthographic)", "Scaled orthography, Taylor's camera: no perspective")]

_LENGTH_SOURCES = [("ESTIMATED", "Estimated", "The subject's proportions estimated from the whole series "
                    "(the preset's where the estimate is weak)"),
                   ("PRESET", "Preset", "The model's human proportions, with the lengths you edited")]


class PHOTOPOSE_PG_photo(bpy.types.PropertyGroup):
    """One photo of a photo series (shown from its scene frame on)."""

    image: PointerProperty(name="Image", type=bpy.types.Image)


class PHOTOPOSE_PG_flag(bpy.types.PropertyGroup):
    """A series frame worth a look: a near end flips, joints were inferred, confidence dropped."""

    frame: IntProperty(name="Frame", description="Scene frame")
    kind: StringProperty(name="Kind")
    detail: StringProperty(name="Detail")


class PHOTOPOSE_PG_override(bpy.types.PropertyGroup):
    """A user's choice on one series frame, kept when the series is solved again."""

    number: IntProperty(name="Keypoint frame", description="Frame number in the imported keypoints")
    kind: StringProperty(name="Kind", description="'near' (a segment's near end) or 's' (the scale)")
    segment: StringProperty(name="Segment")
    value: FloatProperty(name="Value", description="1: the segment's second joint is nearer; or the s value")


_SCALE_POLICIES = [("min", "Minimum", "Every frame at its own s_min (Taylor's default)"),
                   ("constant", "Constant", "One s for the series, the largest s_min: camera and subject "
                    "keep their distance"),
                   ("smoothed", "Smoothed", "s_min smoothed over neighbouring frames (never below s_min)"),
                   ("height", "From Height", "One s from the figure's height in pixels (below)")]


class PHOTOPOSE_PG_figure(bpy.types.PropertyGroup):
    """One photo and everything made from it: markers, near ends, scale, rig."""

    model: EnumProperty(name="Model", items=_MODEL_ITEMS, default="taylor_human", update=_on_model,
                        description="Skeleton model whose joints are marked on the photo")
    custom_model: StringProperty(name="Custom model", description="The loaded JSON model (kept in the .blend)")
    photo: PointerProperty(name="Photo", type=bpy.types.Object, description="Reference photo (image empty)")
    camera: PointerProperty(name="Camera", type=bpy.types.Object, description="Camera matching the photo")
    rig: PointerProperty(name="Rig", type=bpy.types.Object, poll=_is_armature, update=_on_rig,
                         description="Armature posed from the photo (the generated rig, or your character: "
                         "then Auto-Map its bones)")
    previous_rig: PointerProperty(type=bpy.types.Object, options={"HIDDEN"},
                                  description="The rig before the last assignment (put back if that was refused)")
    bone_map: CollectionProperty(type=PHOTOPOSE_PG_bone)
    map_root: StringProperty(name="Root Bone", update=_on_map_root,
                             description="Bone outside the segments that follows the pelvis (turned by the spine "
                             "and the pelvic line, moved with the hip centre); empty: the first mapped bone")
    map_family: StringProperty(name="Rig Family", description="Where the bone map came from")
    segments: CollectionProperty(type=PHOTOPOSE_PG_segment)
    segment_index: IntProperty(name="Segment")
    s: FloatProperty(name="Scale s", description="Image scale in pixels per model unit (Taylor's s); "
                     "the pose re-solves live while dragging", get=_get_s, set=_set_s, update=_unless_refused("s", _on_s),
                     min=0.0, soft_min=0.0, precision=4)
    s_factor: FloatProperty(name="s / s_min", description="The scale as a factor of its smallest feasible value "
                            "s_min (1: Taylor's default, the limiting segment in the photo plane); larger: "
                            "every segment reaches further in depth", get=_get_s_factor, set=_set_s_factor,
                            min=1.0, max=1e6, soft_min=1.0, soft_max=3.0, step=1, precision=3)
    height: FloatProperty(name="Height", default=1.75, soft_max=5.0, unit="LENGTH",
                          **_bounded("height", 1.75, 0.01, 1000.0),
                          description="Real height of the figure: the generated rig is made this tall; a mapped "
                          "character's own height (Auto-Map reads it), which the photo is scaled to")
    status: StringProperty(name="Status", description="Last message of a live update")
    lens_mode: EnumProperty(name="Lens", items=_LENS_MODES, default="PHOTO", update=_on_lens,
                            description="The camera's lens: the camera becomes a perspective camera with it "
                            "and the rig is posed through it")
    lens_35mm: FloatProperty(name="Focal Length (35 mm equiv.)", default=26.0,
                             **_bounded("lens_35mm", 26.0, 0.5, 5000.0, update=_on_lens),
                             subtype="DISTANCE_CAMERA",
                             description="35 mm-equivalent focal length, over the frame's diagonal")
    lens_mm: FloatProperty(name="Focal Length", default=4.25,
                           **_bounded("lens_mm", 4.25, 0.5, 5000.0, update=_on_lens),
                           subtype="DISTANCE_CAMERA", description="The lens's real focal length")
    sensor_mm: FloatProperty(name="Sensor Width", default=5.6,
                             **_bounded("sensor_mm", 5.6, 0.5, 500.0, update=_on_lens),
                             subtype="DISTANCE_CAMERA", description="The sensor's width along the photo's longer side")
    series_lengths: EnumProperty(name="Lengths", items=_LENGTH_SOURCES, default="ESTIMATED",
                                 description="The relative lengths a series is solved with")
    constraints: CollectionProperty(type=PHOTOPOSE_PG_constraint)
    constraint_index: IntProperty(name="Constraint")
    minima: CollectionProperty(type=PHOTOPOSE_PG_minimum)
    # photo series
    # (Blender's scene frame range, as bridge.bake.check_options checks it for the batch too)
    series_start: IntProperty(name="Start Frame", default=1, min=0, max=1048574,
                              description="Scene frame of the first keypoint frame")
    series_step: IntProperty(name="Frame Step", default=1, min=1, max=1048574, soft_max=24,
                             description="Scene frames from one keypoint frame to the next")
    series_format: StringProperty(name="Format", description="Format the series was imported from")
    photos: CollectionProperty(type=PHOTOPOSE_PG_photo)
    flags: CollectionProperty(type=PHOTOPOSE_PG_flag)
    flag_index: IntProperty(name="Flag")
    overrides: CollectionProperty(type=PHOTOPOSE_PG_override)
    scale_policy: EnumProperty(name="Scale", items=_SCALE_POLICIES, default="min",
                               description="How each frame's s is chosen")
    height_px: FloatProperty(name="Height in Pixels", default=400.0, subtype="PIXEL",
                             **_bounded("height_px", 400.0, 1.0, 1e6),
                             description="The figure's height in the photos (for the From Height scale)")
    continuity: FloatProperty(name="Continuity", default=1.0, soft_max=10.0,
                              **_bounded("continuity", 1.0, 0.0, 1000.0),
                              description="How strongly near ends stay the same from frame to frame "
                              "(0: every frame on its own)")
    smooth: FloatProperty(name="Smoothing", default=0.0, soft_max=10.0,
                          **_bounded("smooth", 0.0, 0.0, 1000.0),
                          description="Gaussian smoothing of the joints over time, in frames (0: off)")
    root_motion: BoolProperty(name="Root Motion", default=True,
                              description="The rig's root follows the pelvis across the photo plane")
    ground: BoolProperty(name="Keep on Ground", default=False,
                         description="Move the rig up or down so its lowest bone (a foot, a toe) stays on the ground (z = 0)")


class PHOTOPOSE_PG_settings(bpy.types.PropertyGroup):
    """``scene.photo_pose``: the scene's figures, one per photo, and viewport options."""

    figures: CollectionProperty(type=PHOTOPOSE_PG_figure)
    figure_index: IntProperty(name="Figure", description="The figure the panel shows and edits")
    show_joints: BoolProperty(name="Joint Overlay", default=True,
                              description="Ring each marker in its side's colour (the subject's left blue, right "
                              "red), draw lines between joints and hidden joints where the solve puts them (grey)")
    show_names: BoolProperty(name="Names", default=True, description="Write each joint's name beside its marker")
    show_ghost: BoolProperty(name="Flip Ghost", default=True,
                             description="Draw in magenta where the selected segment's limb would go if flipped")
    show_inset: BoolProperty(name="Side View", default=True,
                             description="A side view of the pose in the 3D view's corner, with the flip ghost: "
                             "depth, which a flip changes, seen without leaving the camera view (F flips)")


classes = (PHOTOPOSE_PG_segment, PHOTOPOSE_PG_bone, PHOTOPOSE_PG_constraint, PHOTOPOSE_PG_minimum, PHOTOPOSE_PG_photo,
           PHOTOPOSE_PG_flag, PHOTOPOSE_PG_override, PHOTOPOSE_PG_figure,
           PHOTOPOSE_PG_settings)


def register_properties():
    bpy.types.Scene.photo_pose = PointerProperty(type=PHOTOPOSE_PG_settings)


def unregister_properties():
    del bpy.types.Scene.photo_pose
