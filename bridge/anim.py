# SPDX-License-Identifier: GPL-3.0-or-later
"""Bulk keyframes on an object, the same on every Blender this extension supports.

* 4.2 / 4.3: classic actions, ``action.fcurves``;
* 4.4 / 4.5: slotted actions (``action.fcurves`` is only a proxy of the first slot);
* 5.0+: ``Action.fcurves`` is gone: curves live in a layer's keyframe strip's
  channelbag for the object's slot.

Keys are written with ``keyframe_points.add(n)`` + ``foreach_set("co", float32)``
+ ``fcurve.update()`` (handles), never ``keyframe_insert`` per frame.  Writing a
range again replaces the keys inside that range and keeps the others.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import bpy
import numpy as np

SLOTTED = hasattr(bpy.types, "ActionSlot")


@dataclass(frozen=True)
class Curve:
    data_path: str
    index: int
    group: str


def _slot_for(action: bpy.types.Action, obj: bpy.types.Object) -> Any:
    for slot in action.slots:
        if slot.target_id_type == "OBJECT" and slot.name_display == obj.name:
            return slot
    return action.slots.new(id_type="OBJECT", name=obj.name)


def channels(obj: bpy.types.Object, action_name: str) -> Any:
    """The F-Curve container animating ``obj`` (creating the action, slot, layer and strip)."""
    anim = obj.animation_data or obj.animation_data_create()
    action = anim.action
    if action is None:
        action = bpy.data.actions.new(action_name)
        anim.action = action
    if not SLOTTED:
        return action
    slot = anim.action_slot
    if slot is None or slot.target_id_type != "OBJECT":
        slot = _slot_for(action, obj)
        anim.action_slot = slot
    layer = action.layers[0] if len(action.layers) else action.layers.new("Layer")
    strip = layer.strips[0] if len(layer.strips) else layer.strips.new(type="KEYFRAME")
    return strip.channelbag(slot, ensure=True)


def _new_curve(container: Any, curve: Curve) -> bpy.types.FCurve:
    if not SLOTTED:
        return container.fcurves.new(curve.data_path, index=curve.index, action_group=curve.group)
    try:
        return container.fcurves.new(curve.data_path, index=curve.index, group_name=curve.group)
    except TypeError:  # 4.4 / 4.5: no group keyword
        fc = container.fcurves.new(curve.data_path, index=curve.index)
        groups = getattr(container, "groups", None)
        if groups is not None:
            group = groups.get(curve.group) if hasattr(groups, "get") else None
            fc.group = group or groups.new(curve.group)
        return fc


def write(obj: bpy.types.Object, curves: Sequence[Curve], frames: np.ndarray, values: np.ndarray,
          action_name: str) -> int:
    """Key ``values`` ``(F, C)`` of ``curves`` at ``frames`` ``(F,)`` on ``obj``.

    Keys of an existing curve inside ``[frames.min(), frames.max()]`` are
    replaced; keys outside stay (their handles are recomputed).  Returns the
    number of keys written.
    """
    frames = np.asarray(frames, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    container = channels(obj, action_name)
    low, high = float(frames.min()), float(frames.max())
    written = 0
    for c, curve in enumerate(curves):
        key_frames, key_values = frames, values[:, c]
        old = container.fcurves.find(curve.data_path, index=curve.index)
        if old is not None:
            count = len(old.keyframe_points)
            if count:
                co = np.empty(2 * count, dtype=np.float32)
                old.keyframe_points.foreach_get("co", co)
                co = co.reshape(-1, 2)
                keep = (co[:, 0] < low - 0.5) | (co[:, 0] > high + 0.5)
                key_frames = np.concatenate([co[keep, 0], frames])
                key_values = np.concatenate([co[keep, 1], key_values])
                order = np.argsort(key_frames, kind="stable")
                key_frames, key_values = key_frames[order], key_values[order]
            container.fcurves.remove(old)
        fc = _new_curve(container, curve)
        fc.keyframe_points.add(len(key_frames))
        co = np.empty(2 * len(key_frames), dtype=np.float32)
        co[0::2], co[1::2] = key_frames, key_values
        fc.keyframe_points.foreach_set("co", co)
        fc.update()
        written += len(key_frames)
    obj.update_tag()
    return written


def curves(obj: bpy.types.Object) -> Any:
    """The F-Curves animating ``obj`` (its action's, in its slot), or ``()``."""
    anim = obj.animation_data
    if anim is None or anim.action is None:
        return ()
    if not SLOTTED:
        return anim.action.fcurves
    if anim.action_slot is None or not len(anim.action.layers) or not len(anim.action.layers[0].strips):
        return ()
    bag = anim.action.layers[0].strips[0].channelbag(anim.action_slot)
    return () if bag is None else bag.fcurves


def keys(obj: bpy.types.Object) -> dict[tuple[str, int], np.ndarray]:
    """Every F-Curve of ``obj``'s action and slot: ``(data_path, index) -> (K, 2)`` frame, value."""
    out = {}
    for fc in curves(obj):
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        out[(fc.data_path, fc.array_index)] = co.reshape(-1, 2)
    return out


def show(obj: bpy.types.Object, frame: float) -> None:
    """Set ``obj``'s animated properties to their keys' values at ``frame`` (what the animation
    system shows there), without changing the scene's frame."""
    for fc in curves(obj):
        try:
            target = obj.path_resolve(fc.data_path, False)     # the property itself, not a copy
        except ValueError:           # a curve for a bone that is gone
            continue
        target[fc.array_index] = fc.evaluate(frame)
    obj.update_tag()


def keyed_frames(obj: bpy.types.Object) -> dict[tuple[str, int], np.ndarray]:
    """``(data_path, index) -> key frames`` of ``obj``'s curves."""
    return {key: co[:, 0].copy() for key, co in keys(obj).items()}
