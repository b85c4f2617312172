# SPDX-License-Identifier: GPL-3.0-or-later
"""Posing from one photo: markers -> the core's reconstruction -> the photo's size, the camera and
the rig's pose; ``s`` and its bounds, constraints, lengths, a switched model.

Reading the markers and solving live in :mod:`bridge.reconstruction`, the near-end choices and the
flip ghost in :mod:`bridge.choices`; both are re-exported here, so ``single.<name>`` keeps working."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import InputError, PhotoPoseError
from ..core.model import Model
from ..core.solve import constraints as core_constraints
from ..core.solve import solver
from ..core.solve.reconstruct import Reconstruction
from ..core.solve.reconstruct import scale_from_height as from_height
from . import bonemap as bonemap_io
from . import figure
from . import keys
from . import photo as photo_io
from . import rig as rig_io
from .figure import base_model, model_of, near_flags, photo_of, sync_segments
from .choices import FlipView, auto_near, flip_effect, flip_view, ghost_key, ghost_lines, ranked  # noqa: F401 - re-exported
from .reconstruction import DEPTH_IN_HEIGHTS, check_on_photo, depth, read_pixels, solve  # noqa: F401 - re-exported
from .reconstruction import _solve, lens, photo_distance, scale_bounds, targets


def set_scale(fig: Any, s: float | None = None) -> float:
    """Refresh ``s_min`` from the markers and set ``s`` (default: ``s_min``).

    The property clamps a value below ``s_min`` and its update re-poses (a failure
    there goes to ``fig.status``).  Returns the ``s`` in use.
    """
    baked = keys.baked_number(fig, fig.id_data.frame_current) is not None      # its s_min: the series' lengths
    _, _, low, limiting = scale_bounds(fig, keys.solved_model(fig, model_of(fig)) if baked else None)
    figure.set_bounds(fig, low, limiting)
    value = low if s is None else s
    fig.status = "" if value >= low else f"s cannot go below s_min = {low:.4g} (set by segment '{limiting}')"
    fig[figure.S_VALUE] = max(value, low)  # a raw write: not the user's override of a series frame
    message = safe_repose(fig)
    if message:
        fig.status = message
    return fig.s


def scale_from_height(fig: Any, pixels: float) -> float:
    """§3.3: ``s`` = the figure's height in pixels over its relative height (at least ``s_min``)."""
    model, _, low, limiting = scale_bounds(fig)
    s = from_height(model, pixels)
    if s < low:
        raise InputError(f"a figure {pixels:g} px tall gives s = {s:.4g}, below s_min = {low:.4g} "
                         f"(set by segment '{limiting}'): the markers need a taller figure")
    return s


def _names(text: str, known: Any = ()) -> tuple[str, ...]:
    """Comma-separated names as typed; one of ``known`` may also be typed as the panel shows it
    ("left shoulder", "Left Shoulder" for ``left_shoulder``)."""
    by_label = {name.replace("_", " ").lower(): name for name in known}
    out = []
    for name in (n.strip() for n in text.split(",")):
        if name:
            out.append(name if name in known else by_label.get(" ".join(name.replace("_", " ").lower().split()),
                                                                name))
    return tuple(out)


def scale_from_constraints(fig: Any) -> list:
    """Every local minimum of the scene's constraints over ``s`` (§2.1), best first."""
    if not len(fig.constraints):
        raise InputError("no constraints: add one (closure, coplanar, ...) first")
    model, pixels, low, _ = scale_bounds(fig)
    if np.isnan(pixels).any():
        missing = [j for j, row in zip(model.observed, pixels) if row[0] != row[0]]
        raise InputError(f"constraints need every joint; no marker for {', '.join(missing)}")
    segments = [seg.name for seg in model.segments]
    wanted = [core_constraints.Constraint(item.kind, _names(item.joints, model.joints),
                                          _names(item.segments, segments), float(item.value))
              for item in fig.constraints]
    plane = solver.image_plane(model, pixels[None])[0]
    return core_constraints.search(model, plane, near_flags(fig, model), wanted)


def apply_scale(fig: Any, model: Model, s: float) -> None:
    """Size the photo so that the figure is ``height`` tall at image scale ``s``; refit the camera
    (perspective with the figure's lens: the photo :func:`photo_distance` from it)."""
    photo = photo_of(fig)
    width, height = photo_io.image_size(photo)
    focal, _ = lens(fig)
    metres = fig.height / model.figure_height                # per model unit
    if focal is None:
        size = metres * max(width, height) / s
    else:
        size = metres * max(width, height) * photo_distance(model, s, focal) / focal
    photo.scale = (size, size, size)
    if fig.camera is not None:
        photo_io.fit_camera(fig.id_data, photo, fig.camera, focal)


def repose(fig: Any, near: np.ndarray | None = None) -> Reconstruction:
    """Solve and write everything that follows from it: photo size, camera, rig pose; with
    ``near``, at those near ends, which become the figure's.  Everything that can fail (the
    photo, the markers, the solve, the rig) is checked before anything is written.

    On a frame of a baked series the edit is keyed at once instead (:func:`bridge.keys.edit_frame`:
    solved with the series' lengths, the photo and camera left as the bake placed them, so photo,
    camera and rig stay in register on every frame)."""
    number = keys.baked_number(fig, fig.id_data.frame_current)
    solve_with = keys.solved_model(fig, model_of(fig)) if number is not None else None
    result, low, limiting = _solve(fig, with_confidence=True, near=near, model=solve_with)  # the list shows it
    model = result.model
    s = float(result.s[0])
    rig = fig.rig
    posed = rig is not None and rig.name in fig.id_data.objects
    if posed:
        bone_map = bonemap_io.driving_map(fig, rig, model)
        if bone_map is None:
            rig_io.check_rig(rig, model)
        elif rig.type != "ARMATURE":
            raise InputError(f"rig '{rig.name}' is not an armature")
        else:
            bone_map.check_bones([b.name for b in rig.data.bones], rig.name)
    if near is not None:
        figure.write_near(fig, model, near)
    figure.set_bounds(fig, low, limiting)
    figure.set_near_confidence(fig, {seg.name: float(c) for seg, c in zip(model.tree, result.confidence[0])},
                               result.uncertain(0))
    figure.set_markers_seen(fig, photo_io.marker_spots(photo_of(fig)))   # posed from these
    if number is not None and posed:
        fig.status = keys.edit_frame(fig, number, result)
        return result
    if not keys.has_bake(fig):          # a baked series' photo keeps the size its keys were placed for
        apply_scale(fig, model, s)
    if posed:
        world = targets(photo_of(fig), model, result)
        if bone_map is None:
            rig_io.pose_rig(rig, model, world)
        else:
            bonemap_io.pose(rig, model, bone_map, world)
    return result


def world_targets(fig: Any) -> tuple[Model, dict[str, Any]]:
    """The model and the world joint targets the rig is posed onto (as :func:`repose` computes them)."""
    result, _, _ = _solve(fig)
    return result.model, targets(photo_of(fig), result.model, result)


def fit_rig(fig: Any, bone_map: Any = None) -> str:
    """Size the figure to its mapped character: ``height`` becomes the rig's height for the model
    (:func:`bridge.bonemap.rig_height`), so the photo, the camera and the rig stay in register
    whatever the rig's size.  The reconstruction keeps the model's lengths.  ``bone_map`` (default:
    the figure's) is read before anything changes.  Returns what the panel shows."""
    model = model_of(fig)
    rig = fig.rig
    if bone_map is None:
        bone_map = bonemap_io.map_of(fig, model) if rig is not None else None
    if bone_map is None or rig is None or rig.type != "ARMATURE":
        figure.set_rig_size(fig, "")
        return ""
    height = bonemap_io.rig_height(rig, model, bone_map)       # may refuse: nothing written yet
    before = fig.height
    fig.height = height
    change = f"Height {before:.3g} m -> {fig.height:.3g} m: " if abs(fig.height - before) > 5e-4 * before else ""
    figure.set_rig_size(fig, f"{change}'{rig.name}' is {height:.3g} m tall for this model: the photo is scaled to it")
    return figure.rig_size(fig)


def lengths_in_use(fig: Any) -> str:
    """Which relative lengths the reconstruction uses, for the panel: the preset's human
    proportions, with the segments the user edited."""
    base, model = base_model(fig), model_of(fig)
    edited = [seg.name for seg, now in zip(base.tree, model.tree) if abs(seg.length - now.length) > 1e-6 * seg.length]
    text = f"preset table of '{base.name}'"
    return text + (f", {len(edited)} edited ({', '.join(edited[:3])}{', ...' if len(edited) > 3 else ''})"
                   if edited else "")


def model_switched(fig: Any) -> str:
    """After the figure's model changed: clear what was made for the old one -- the bone map,
    hand-set series choices, the series' flags and last solve, the ranked choice, constraints
    naming joints the model lacks -- and say what was cleared and what the rig needs ("" when
    nothing was there)."""
    model = base_model(fig)
    before = [item.name for item in fig.segments]
    sync_segments(fig, reset_lengths=True)
    if before == [seg.name for seg in model.tree]:
        return ""                        # the same skeleton (a keypoint file naming the model again)
    cleared = []
    for what, items in (("bone map", fig.bone_map), ("hand-set series choice", fig.overrides),
                        ("series flag", fig.flags), ("scale minimum", fig.minima)):
        if len(items):
            cleared.append(f"{len(items)} {what}{'s' if len(items) > 1 and what != 'bone map' else ''}"
                           if what != "bone map" else f"the bone map ({len(items)} rows)")
            items.clear()
    known = set(model.joints)
    stale = [k for k, item in enumerate(fig.constraints)
             if not set(_names(item.joints, model.joints)) <= known]
    for k in reversed(stale):
        fig.constraints.remove(k)
    if stale:
        cleared.append(f"{len(stale)} constraint{'s' if len(stale) > 1 else ''} naming joints it lacks")
    figure.forget_solved(fig)
    figure.set_rank(fig, 0)
    fig.map_root = fig.map_family = ""
    notes = [f"model is now {model.name}"]
    if cleared:
        notes.append("cleared " + ", ".join(cleared))
    rig = fig.rig
    if rig is not None and rig.get(rig_io.RIG_KEY) not in (None, model.name):
        notes.append(f"rig '{rig.name}' was made for {rig[rig_io.RIG_KEY]}: Create Rig again")
    elif rig is not None and rig.get(rig_io.RIG_KEY) is None:
        notes.append(f"map '{rig.name}' again (Auto-Map)")
    return "; ".join(notes) if len(notes) > 1 else ""


def safe_repose(fig: Any) -> str:
    """:func:`repose` for update callbacks: returns an error message instead of raising."""
    try:
        repose(fig)
    except PhotoPoseError as exc:
        return str(exc)
    return ""


def lens_changed(fig: Any) -> None:
    """After the lens setting changes: the camera takes the lens and the rig is posed through it
    (with no markers yet, only the camera changes).  Never raises: a failure goes to ``fig.status``."""
    photo, camera = fig.photo, fig.camera
    if photo is None or camera is None or photo.data is None:
        return
    try:
        if photo_io.markers(photo):
            fig.status = safe_repose(fig)
            if not fig.status:
                return
        photo_io.fit_camera(fig.id_data, photo, camera, lens(fig)[0])
    except PhotoPoseError as exc:
        fig.status = str(exc)
