# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene state <-> core: read markers and settings into core inputs, write poses back."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import bpy
import numpy as np

from ..core.errors import InputError, PhotoPoseError
from ..core.model import Model, load_model
from ..core.solve.reconstruct import Reconstruction, reconstruct
from ..core.rank import ranking
from ..core.solve import solver
from . import bonemap as bonemap_io
from . import photo as photo_io
from . import rig as rig_io

#: The rig's root stands this many figure heights in front of the photo.
DEPTH_IN_HEIGHTS = 1.0


def active_or_none(scene: bpy.types.Scene) -> Any:
    """The scene's active figure (one per photo), or None before the first photo."""
    figures = scene.photo_pose.figures
    if not len(figures):
        return None
    return figures[min(max(scene.photo_pose.figure_index, 0), len(figures) - 1)]


def active(scene: bpy.types.Scene) -> Any:
    """The scene's active figure: every other function here takes a figure."""
    fig = active_or_none(scene)
    if fig is None:
        raise InputError("no reference photo: add one with Photo Pose > Add Photo")
    return fig


CUSTOM = "custom"


def base_model(fig: Any) -> Model:
    """The chosen preset, or the JSON model loaded into the scene (before length edits)."""
    if fig.model == CUSTOM:
        if not fig.custom_model:
            raise InputError("no JSON model loaded: use Load Model, or pick a preset")
        return _parse_custom(fig.custom_model)
    return load_model(fig.model)


@lru_cache(maxsize=8)
def _parse_custom(text: str) -> Model:
    from ..core import jsonio

    return Model.from_dict(jsonio.loads(text, "the scene's model"), source="the scene's model")


def model_of(fig: Any) -> Model:
    """The chosen model, with the lengths edited in the segment list."""
    preset = base_model(fig)
    items = fig.segments
    edited = tuple((item.name, round(float(item.length), 9)) for item in items
                   if item.name in {s.name for s in preset.tree} and item.length > 0
                   and abs(item.length - preset.segment(item.name).length) > 1e-6 * preset.segment(item.name).length)
    return _with_lengths(preset, edited) if edited else preset


@lru_cache(maxsize=16)
def _with_lengths(model: Model, lengths: tuple[tuple[str, float], ...]) -> Model:
    return model.with_lengths(dict(lengths))


def photo_of(fig: Any) -> bpy.types.Object:
    photo = fig.photo
    if photo is None or photo.name not in fig.id_data.objects:
        raise InputError("no reference photo: add one with Photo Pose > Add Photo")
    if photo.data is None or tuple(photo.data.size) == (0, 0):
        image = photo.data.filepath if photo.data is not None else "?"
        raise InputError(f"the photo's image '{image}' cannot be read (missing from disk?)")
    return photo


def read_pixels(photo: bpy.types.Object, model: Model) -> np.ndarray:
    """Marker positions as photo pixels ``(n_observed, 2)``, NaN where a joint has no marker."""
    out = np.full((len(model.observed), 2), np.nan)
    for joint, marker in photo_io.markers(photo).items():
        if joint in model.observed:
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


def sync_segments(fig: Any, reset_lengths: bool = False) -> None:
    """Make the near-end list match the model's tree segments, keeping near flags by name.

    A rebuilt list, or ``reset_lengths`` (a newly chosen model), takes its
    lengths from the unedited model; otherwise the user's edits stay.
    """
    model = base_model(fig)
    items = fig.segments
    if [item.name for item in items] == [seg.name for seg in model.tree]:
        if reset_lengths:
            for item, seg in zip(items, model.tree):
                item["length"] = seg.length
        return
    keep = {item.name: item.near_b for item in items}
    items.clear()
    for seg in model.tree:
        item = items.add()
        item.name, item.a, item.b = seg.name, seg.a, seg.b
        item["near_b"] = keep.get(seg.name, True)  # raw writes: no update callbacks while syncing
        item["length"] = seg.length


def near_flags(fig: Any, model: Model) -> np.ndarray:
    sync_segments(fig)
    return np.array([item.near_b for item in fig.segments], dtype=bool)


def write_near(fig: Any, model: Model, near: np.ndarray) -> None:
    sync_segments(fig)
    for item, flag in zip(fig.segments, near):
        item["near_b"] = bool(flag)


def scale_bounds(fig: Any) -> tuple[Model, np.ndarray, float, str]:
    """Model, marker pixels, ``s_min`` and the segment setting it."""
    model = model_of(fig)
    pixels = read_pixels(photo_of(fig), model)
    plane = solver.image_plane(model, solver.as_points(model, pixels)[:1])
    low, limiting = solver.s_min(model, plane)
    from ..core.solve import occlusion

    low = max(float(low[0]), float(occlusion.reach_s_min(model, plane)[0]))
    return model, pixels, low, model.tree[int(limiting[0])].name


def _solve(fig: Any) -> tuple[Reconstruction, float, str]:
    model, pixels, low, limiting = scale_bounds(fig)
    s = max(fig.s, low)
    return reconstruct(model, pixels, s=s, near=near_flags(fig, model)), low, limiting


def solve(fig: Any) -> Reconstruction:
    """The core's reconstruction of the figure's markers at its ``s`` and near ends."""
    return _solve(fig)[0]


def _depth(photo: bpy.types.Object, model: Model, s: float) -> float:
    """Photo-local depth of the rig's root: :data:`DEPTH_IN_HEIGHTS` figure heights in front."""
    width, height = photo_io.image_size(photo)
    return DEPTH_IN_HEIGHTS * s * model.figure_height / max(width, height)


def auto_near(fig: Any) -> tuple[np.ndarray, float]:
    """The most plausible near ends at the current ``s`` (the full ranking's top)."""
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    result = reconstruct(model, pixels, s=s, near="auto")
    return result.near[0], float(result.scores[0]) if result.scores is not None else 0.0


def ranked(fig: Any, top: int = 10) -> ranking.Ranked:
    model, pixels, low, _ = scale_bounds(fig)
    if np.isnan(pixels).any():
        raise InputError("every joint needs a marker to rank near-end choices")
    plane = solver.image_plane(model, pixels[None])
    return ranking.rank(model, plane[0], max(fig.s, low), top=top)


def set_scale(fig: Any, s: float | None = None) -> float:
    """Refresh ``s_min`` from the markers and set ``s`` (default: ``s_min``).

    The property clamps a value below ``s_min`` and its update re-poses (a failure
    there goes to ``fig.status``).  Returns the ``s`` in use.
    """
    _, _, low, limiting = scale_bounds(fig)
    fig["s_min_value"], fig["limiting"] = low, limiting
    value = low if s is None else s
    fig.status = "" if value >= low else f"s cannot go below s_min = {low:.4g} (set by segment '{limiting}')"
    fig["s_value"] = max(value, low)  # a raw write: not the user's override of a series frame
    message = safe_repose(fig)
    if message:
        fig.status = message
    return fig.s


def scale_from_height(fig: Any, pixels: float) -> float:
    """§3.3: ``s`` = the figure's height in pixels over its relative height (at least ``s_min``)."""
    from ..core.solve.reconstruct import scale_from_height as from_height

    model, _, low, limiting = scale_bounds(fig)
    s = from_height(model, pixels)
    if s < low:
        raise InputError(f"a figure {pixels:g} px tall gives s = {s:.4g}, below s_min = {low:.4g} "
                         f"(set by segment '{limiting}'): the markers need a taller figure")
    return s


def _names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def scale_from_constraints(fig: Any) -> list:
    """Every local minimum of the scene's constraints over ``s`` (§2.1), best first."""
    from ..core.solve import constraints as core_constraints
    if not len(fig.constraints):
        raise InputError("no constraints: add one (closure, coplanar, ...) first")
    model, pixels, low, _ = scale_bounds(fig)
    if np.isnan(pixels).any():
        missing = [j for j, row in zip(model.observed, pixels) if row[0] != row[0]]
        raise InputError(f"constraints need every joint; no marker for {', '.join(missing)}")
    wanted = [core_constraints.Constraint(item.kind, _names(item.joints), _names(item.segments),
                                          float(item.value)) for item in fig.constraints]
    plane = solver.image_plane(model, pixels[None])[0]
    return core_constraints.search(model, plane, near_flags(fig, model), wanted)


def apply_scale(fig: Any, model: Model, s: float) -> None:
    """Size the photo so that the figure is ``height`` tall at image scale ``s``; refit the camera."""
    photo = photo_of(fig)
    width, height = photo_io.image_size(photo)
    size = fig.height * max(width, height) / (s * model.figure_height)
    photo.scale = (size, size, size)
    if fig.camera is not None:
        photo_io.fit_camera(fig.id_data, photo, fig.camera)


def repose(fig: Any) -> Reconstruction:
    """Solve and write everything that follows from it: photo size, camera, rig pose."""
    result, low, limiting = _solve(fig)
    model = result.model
    s = float(result.s[0])
    fig["s_min_value"], fig["limiting"] = low, limiting
    apply_scale(fig, model, s)
    rig = fig.rig
    if rig is not None and rig.name in fig.id_data.objects:
        photo = photo_of(fig)
        targets = rig_io.targets_from_reconstruction(photo, model, result.joints[0], s, _depth(photo, model, s))
        bone_map = bonemap_io.map_of(fig, model)
        if bone_map is None:
            rig_io.check_rig(rig, model)
            rig_io.pose_rig(rig, model, targets)
        else:
            bonemap_io.pose(rig, model, bone_map, targets)
    return result


def world_targets(fig: Any) -> tuple[Model, dict[str, Any]]:
    """The model and the world joint targets the rig is posed onto (as :func:`repose` computes them)."""
    result, _, _ = _solve(fig)
    photo = photo_of(fig)
    s = float(result.s[0])
    return result.model, rig_io.targets_from_reconstruction(photo, result.model, result.joints[0], s,
                                                            _depth(photo, result.model, s))


def apply_lengths(fig: Any) -> str:
    """Make the segment list's lengths the mapped rig's (``lengths_from_rig``) or the preset's,
    and the figure's height the rig's; returns what is in use, for the panel."""
    model = base_model(fig)
    rig = fig.rig
    bone_map = bonemap_io.map_of(fig, model) if rig is not None else None
    if fig.lengths_from_rig and bone_map is not None and rig.type == "ARMATURE":
        lengths, height = bonemap_io.rig_lengths(rig, model, bone_map)
        sync_segments(fig)
        for item in fig.segments:
            item["length"] = lengths.get(item.name, model.segment(item.name).length)
        fig.height = height
        kept = [seg.name for seg in model.tree if seg.name not in lengths]
        fig["lengths_source"] = f"from rig '{rig.name}'" + (f" (preset for {', '.join(kept)})" if kept else "")
    else:
        sync_segments(fig, reset_lengths=True)
        fig["lengths_source"] = f"preset table of '{model.name}'"
    return fig["lengths_source"]


def ghost_lines(fig: Any) -> list[tuple[Any, Any]]:
    """World-space lines of the pose the selected segment's flip would give: only the
    segments that would move (the flipped limb and what hangs from it)."""
    rig = fig.rig
    if rig is None or not 0 <= fig.segment_index < len(fig.segments):
        return []
    model, pixels, low, _ = scale_bounds(fig)
    s = max(fig.s, low)
    near = near_flags(fig, model)
    flipped = near.copy()
    flipped[fig.segment_index] = ~flipped[fig.segment_index]
    photo = photo_of(fig)
    depth = _depth(photo, model, s)
    now = reconstruct(model, pixels, s=s, near=near).joints[0]
    alt = reconstruct(model, pixels, s=s, near=flipped).joints[0]
    moved = np.linalg.norm(alt - now, axis=-1) > 1e-9 * model.figure_height
    world = rig_io.targets_from_reconstruction(photo, model, alt, s, depth)
    return [(world[seg.a], world[seg.b]) for seg in model.segments
            if moved[model.joint_index(seg.a)] or moved[model.joint_index(seg.b)]]


def safe_repose(fig: Any) -> str:
    """:func:`repose` for update callbacks: returns an error message instead of raising."""
    try:
        repose(fig)
    except PhotoPoseError as exc:
        return str(exc)
    return ""


# ------------------------------------------------------------------ photo series
def record_override(fig: Any, kind: str, segment: str, value: float, frame: int) -> None:
    """In a photo series, remember a near end or ``s`` the user set on the frame shown."""
    from . import series as series_io

    if not series_io.has_series(fig):
        return
    numbers = np.array(fig[series_io.FRAMES], dtype=np.int64)
    i = series_io.index_at(fig, numbers, frame)
    if i < 0:
        return
    number = int(numbers[i])
    for item in fig.overrides:
        if item.number == number and item.kind == kind and item.segment == segment:
            item.value = value
            return
    item = fig.overrides.add()
    item.number, item.kind, item.segment, item.value = number, kind, segment, value


def series_options(fig: Any, model: Model) -> dict[str, Any]:
    """The figure's series settings and overrides as :func:`core.series.steps` keywords."""
    near: dict[int, dict[str, str]] = {}
    s_over: dict[int, float] = {}
    names = {seg.name: seg for seg in model.tree}
    for item in fig.overrides:
        if item.kind == "near" and item.segment in names:
            seg = names[item.segment]
            near.setdefault(item.number, {})[seg.name] = seg.b if item.value >= 0.5 else seg.a
        elif item.kind == "s":
            s_over[item.number] = item.value
    policy: Any = fig.scale_policy
    if policy == "height":
        policy = ("height", fig.height_px)
    return dict(s=policy, continuity=fig.continuity, near_overrides=near, s_overrides=s_over)


def series_steps(fig: Any):
    """Generator: solve the figure's series (yields progress), returns the core Series.

    Nothing in the scene changes until the caller writes the result."""
    from ..core.series import sequence as core_series
    from . import series as series_io

    model = model_of(fig)
    numbers, pixels, confidence = series_io.stored(fig, model)
    options = series_options(fig, model)
    valid = set(int(n) for n in numbers)
    for number in list(options["near_overrides"]) + list(options["s_overrides"]):
        if number not in valid:  # the keypoints were imported again without that frame
            options["near_overrides"].pop(number, None)
            options["s_overrides"].pop(number, None)
    confidence = np.where(np.isnan(pixels[..., 0]), np.nan, confidence)
    return (yield from core_series.steps(model, pixels, numbers, confidence=confidence, **options))


def write_series(fig: Any, result: Any) -> None:
    """Keep a solved series' per-frame near ends and ``s`` on the figure and list its flags."""
    from . import series as series_io

    fig["series_solved"] = [int(n) for n in result.frames]
    fig["series_near"] = result.near.astype(int).ravel().tolist()
    fig["series_s"] = [float(v) for v in result.s]
    fig["series_s_min"] = [float(v) for v in result.s_min]
    fig.flags.clear()
    numbers = np.array(fig[series_io.FRAMES], dtype=np.int64)
    first = int(numbers[0])
    for flag in list(result.skipped) + list(result.flags):
        item = fig.flags.add()
        item.frame = int(fig.series_start + (flag.frame - first) * fig.series_step)
        item.kind, item.detail = flag.kind, flag.detail


def show_solved(fig: Any, number: int) -> None:
    """Show the solved near ends and ``s`` of keypoint frame ``number`` (raw writes: no update);
    nothing when that frame was not solved."""
    if "series_solved" not in fig.keys():
        return
    solved = np.array(fig["series_solved"], dtype=np.int64)
    k = int(np.searchsorted(solved, number))
    if k >= len(solved) or solved[k] != number:
        return
    count = len(fig.segments)
    near = fig["series_near"][k * count:(k + 1) * count]
    if len(near) == count:
        for item, flag in zip(fig.segments, near):
            item["near_b"] = bool(flag)
    fig["s_min_value"] = float(fig["series_s_min"][k])
    fig["s_value"] = float(fig["series_s"][k])
