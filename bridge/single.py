# SPDX-License-Identifier: GPL-3.0-or-later
"""Posing from one photo: markers -> the core's reconstruction -> the photo's size, the camera and
the rig's pose; ``s`` and its bounds, ranked near ends, constraints, the flip ghost, lengths."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import bpy
import numpy as np
from mathutils import Vector

from ..core.errors import InputError, PhotoPoseError
from ..core.model import Model
from ..core.rank import ranking
from ..core.solve import constraints as core_constraints
from ..core.solve import occlusion, solver
from ..core.solve.reconstruct import Reconstruction, reconstruct
from ..core.solve.reconstruct import scale_from_height as from_height
from . import bonemap as bonemap_io
from . import camera as camera_io
from . import figure
from . import keys
from . import photo as photo_io
from . import rig as rig_io
from .figure import base_model, model_of, near_flags, photo_of, sync_segments

#: The rig's root stands this many figure heights in front of the photo.
DEPTH_IN_HEIGHTS = 1.0


def read_pixels(photo: bpy.types.Object, model: Model) -> np.ndarray:
    """Marker positions as photo pixels ``(n_observed, 2)``, NaN where a joint has no marker or
    its marker is hidden (a series frame where the joint was not found: inferred, not the spot
    of the frame before)."""
    out = np.full((len(model.observed), 2), np.nan)
    for joint, marker in photo_io.markers(photo).items():
        if joint in model.observed and not marker.hide_viewport:
            out[model.observed.index(joint)] = photo_io.local_to_pixel(photo, marker.location)
    check_on_photo(photo, model, out, "marker")
    return out


def check_on_photo(photo: bpy.types.Object, model: Model, pixels: np.ndarray, what: str) -> None:
    """Refuse points outside the photo, naming the joint."""
    width, height = photo_io.image_size(photo)
    for joint, (u, v) in zip(model.observed, pixels):
        if u == u and not (-0.5 <= u <= width + 0.5 and -0.5 <= v <= height + 0.5):
            raise InputError(f"{what} of '{joint}' is off the photo at pixel ({u:.1f}, {v:.1f}); "
                             f"the photo is {width} x {height} px")


def lens(fig: Any) -> tuple[float | None, tuple[float, float] | None]:
    """``(focal px, principal point)`` of the figure's photo, ``(None, None)`` for orthographic."""
    focal = camera_io.focal_px(fig)
    if focal is None:
        return None, None
    width, height = photo_io.image_size(photo_of(fig))
    return focal, (width / 2.0, height / 2.0)


def scale_bounds(fig: Any, model: Model | None = None, near: np.ndarray | None = None
                 ) -> tuple[Model, np.ndarray, float, str]:
    """Model (default: the figure's), marker pixels, ``s_min`` and the segment setting it.  With a
    lens, ``s_min`` is the perspective one for ``near`` (default: the figure's near ends; the anchor
    joint's farthest feasible depth).  (:func:`_solve` passes it on, so the pinhole's scan for it
    runs once per update.)"""
    model = model_of(fig) if model is None else model
    pixels = read_pixels(photo_of(fig), model)
    plane = solver.image_plane(model, solver.as_points(model, pixels)[:1])
    low, limiting = solver.s_min(model, plane)
    low = max(float(low[0]), float(occlusion.reach_s_min(model, plane)[0]))
    focal, principal = lens(fig)
    if focal is not None:
        near = near_flags(fig, model) if near is None else near
        found = reconstruct(model, pixels, s="min", near=near, focal=focal, principal=principal,
                            with_confidence=False)
        low = float(found.s_min[0])
    return model, pixels, low, model.tree[int(limiting[0])].name


def _solve(fig: Any, with_confidence: bool = False, near: np.ndarray | None = None,
           model: Model | None = None) -> tuple[Reconstruction, float, str]:
    model, pixels, low, limiting = scale_bounds(fig, model, near)     # a flip may need a larger s
    s = max(fig.s, low)
    focal, principal = lens(fig)
    near = near_flags(fig, model) if near is None else near
    result = reconstruct(model, pixels, s=s, near=near, with_confidence=with_confidence,
                         focal=focal, principal=principal, known_s_min=None if focal is None else [low])
    return result, low, limiting


def solve(fig: Any) -> Reconstruction:
    """The core's reconstruction of the figure's markers at its ``s`` and near ends."""
    return _solve(fig)[0]


def depth(photo: bpy.types.Object, model: Model, s: float) -> float:
    """Photo-local depth of the rig's root: :data:`DEPTH_IN_HEIGHTS` figure heights in front."""
    width, height = photo_io.image_size(photo)
    return DEPTH_IN_HEIGHTS * s * model.figure_height / max(width, height)


def photo_distance(model: Model, s: float, focal: float) -> float:
    """A perspective photo's distance from its camera, model units: :data:`DEPTH_IN_HEIGHTS`
    figure heights behind the anchor joint's depth ``focal / s``."""
    return focal / s + DEPTH_IN_HEIGHTS * model.figure_height


def targets(photo: bpy.types.Object, model: Model, result: Reconstruction, f: int = 0) -> dict[str, Any]:
    """World positions of frame ``f``'s reconstructed joints, each on the ray through its pixel
    (orthographic, or through the perspective camera when the reconstruction has a focal)."""
    s = float(result.s[f])
    if result.focal is None:
        return rig_io.targets_from_reconstruction(photo, model, result.joints[f], s, depth(photo, model, s))
    camera = result.joints[f].copy()
    camera[:, 2] -= result.depth[f]
    local = photo_io.perspective_local(photo, camera, result.focal, photo_distance(model, s, result.focal))
    matrix = photo.matrix_basis
    return {name: matrix @ Vector(local[j]) for j, name in enumerate(model.joints)}


def auto_near(fig: Any) -> tuple[np.ndarray, float]:
    """The most plausible near ends at the current ``s`` (the full ranking's top)."""
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    focal, principal = lens(fig)
    result = reconstruct(model, pixels, s=s, near="auto", with_confidence=False,   # repose shows it
                         focal=focal, principal=principal)
    return result.near[0], float(result.scores[0]) if result.scores is not None else 0.0


def ranked(fig: Any, top: int = 10) -> ranking.Ranked:
    """The ``top`` most plausible near-end choices at the current ``s``.  Hidden joints are
    inferred first, as Auto Near Ends infers them, and the choices ranked on the completed image."""
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    if np.isnan(pixels).any():
        inferred = reconstruct(model, pixels, s=s, near="auto", with_confidence=False)
        pixels = solver.reproject(model, inferred.joints[:1], inferred.s[:1])[0]
    plane = solver.image_plane(model, pixels[None])
    return ranking.rank(model, plane[0], s, top=top)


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


def ghost_key(fig: Any) -> tuple:
    """Everything :func:`ghost_lines` reads, as a value to compare: the viewport redraws often and
    the ghost changes only with these (through a lens each one costs two pinhole solves)."""
    photo = fig.photo
    markers = tuple(sorted((joint, tuple(m.location), m.hide_viewport)
                           for joint, m in photo_io.markers(photo).items())) if photo else ()
    return (fig.as_pointer(), fig.s, fig.segment_index, fig.model, fig.custom_model, fig.height,
            tuple((item.near_b, item.length) for item in fig.segments), fig.lens_mode, fig.lens_35mm, fig.lens_mm,
            fig.sensor_mm, tuple(figure.photo_lens(fig).items()), markers,
            tuple(map(tuple, photo.matrix_world)) if photo is not None else (),
            fig.rig.name if fig.rig is not None else "")


@dataclass(frozen=True)
class FlipView:
    """The pose now and the pose the selected segment's flip would give (frame 0 of each), for
    the viewport's ghost and its side-view inset."""

    now: Reconstruction
    alt: Reconstruction
    segment: int                 # the selected segment, index into model.tree
    moved: np.ndarray            # (J,) joints the flip moves (the flipped limb and what hangs from it)

    def side(self) -> tuple[np.ndarray, np.ndarray]:
        """Both poses seen from the side, ``(J, 2)`` each: ``(depth away from the camera, height)``
        in model units (camera frame: ``-z``, ``y``; the camera looks from negative depth)."""
        return tuple(np.stack([-r.joints[0, :, 2], r.joints[0, :, 1]], axis=-1) for r in (self.now, self.alt))

    def depth_change(self) -> float:
        """How far the flip moves the selected segment's far end in depth, over its length."""
        model = self.now.model
        seg = model.tree[self.segment]
        a, b = model.joint_index(seg.a), model.joint_index(seg.b)
        dz = [float(r.joints[0, b, 2] - r.joints[0, a, 2]) for r in (self.now, self.alt)]
        return abs(dz[1] - dz[0]) / seg.length


def flip_view(fig: Any) -> FlipView | None:
    """The selected segment's flip as :class:`FlipView`; None without a rig or a selected segment."""
    if fig.rig is None or not 0 <= fig.segment_index < len(fig.segments):
        return None
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    near = near_flags(fig, model)
    flipped = near.copy()
    flipped[fig.segment_index] = ~flipped[fig.segment_index]
    focal, principal = lens(fig)
    now = reconstruct(model, pixels, s=s, near=near, with_confidence=False, focal=focal, principal=principal)
    alt = reconstruct(model, pixels, s=s, near=flipped, with_confidence=False, focal=focal, principal=principal,
                      clamp=True)
    moved = np.linalg.norm(alt.joints[0] - now.joints[0], axis=-1) > 1e-9 * model.figure_height
    return FlipView(now, alt, fig.segment_index, moved)


def ghost_lines(fig: Any, view: FlipView | None = None) -> list[tuple[Any, Any]]:
    """World-space lines of the pose the selected segment's flip would give: only the
    segments that would move (the flipped limb and what hangs from it)."""
    view = flip_view(fig) if view is None else view
    if view is None:
        return []
    model = view.alt.model
    world = targets(photo_of(fig), model, view.alt)
    return [(world[seg.a], world[seg.b]) for seg in model.segments
            if view.moved[model.joint_index(seg.a)] or view.moved[model.joint_index(seg.b)]]


def flip_effect(result: Reconstruction, k: int) -> str:
    """What flipping tree segment ``k`` did to the pose ``result`` (frame 0), in words: which end
    came nearer and by how much -- or why nothing visible changed (a segment lying in the photo
    plane; an end hidden, so the depth of an inferred joint moved)."""
    model = result.model
    seg = model.tree[k]
    a, b = model.joint_index(seg.a), model.joint_index(seg.b)
    dz = float(result.joints[0, b, 2] - result.joints[0, a, 2])
    nearer = seg.b if dz > 0 else seg.a
    hidden = [name for name, j in ((seg.a, a), (seg.b, b)) if result.inferred[0, j]]
    if abs(dz) < 0.02 * seg.length:
        return (f"lies in the photo plane (both ends at one depth): flipping it changes nothing; "
                "its near end matters only when it is foreshortened")
    note = f" ({', '.join(h.replace('_', ' ') for h in hidden)} hidden: inferred again)" if hidden else ""
    return (f"{nearer.replace('_', ' ')} is now the nearer end, {abs(dz) / seg.length:.0%} of the segment's "
            f"length nearer the camera{note}; the side view in the corner shows it")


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
