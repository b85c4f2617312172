# SPDX-License-Identifier: GPL-3.0-or-later
"""Baking a photo series: one pipeline for the panel and the batch command.

:class:`SeriesSettings` holds everything a series solve and bake needs, filled either from a
figure (:meth:`SeriesSettings.from_figure`, the panel) or by the batch command from its options.
:func:`solve_steps` solves it (a generator of progress; nothing in the scene changes),
:func:`bake_solved` writes a solved series into the scene (the rig, its keys and, for a figure,
the photo's scale, the per-frame choices and the flags), and :func:`solve_and_bake` runs both.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Iterator, Mapping

import bpy
import numpy as np

from ..core.errors import InputError
from ..core.model import Model
from ..core.rigging import proportions
from ..core.series import sequence as core_series
from ..core.series.progress import run
from ..core.series.sequence import Series
from . import bonemap as bonemap_io
from . import figure
from . import rig as rig_io
from . import series
from . import single
from . import keys
from .keys import Stage, bake, bake_steps, chain_of, targets  # noqa: F401  (the pipeline's keying steps)


# ------------------------------------------------------------------ checks
#: Blender's frame range for a scene (``MINFRAME``/``MAXFRAME``): keys beyond it cannot be shown
MIN_FRAME, MAX_FRAME = 0, 1048574
#: the largest Gaussian smoothing, frames of sigma (its kernel is 6 sigma long)
MAX_SMOOTH = 1000.0
#: a figure's real height, metres (a generated rig's size; a mapped character's height)
HEIGHT_RANGE = (0.01, 1000.0)
#: the largest continuity weight (x CONTINUITY_WEIGHT); beyond it the photos no longer count
MAX_CONTINUITY = 1000.0
#: what the panel calls each option (the batch passes its own option names)
LABELS = {"smooth": "Smoothing", "frame_start": "Start Frame", "frame_step": "Frame Step",
          "height_m": "Height", "continuity": "Continuity"}


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return None
    return float(value)


def check_options(labels: Mapping[str, str] = LABELS, **options: Any) -> None:
    """Refuse bake options out of range, naming the option as ``labels`` says, before anything
    changes: ``smooth``, ``frame_start``, ``frame_step``, ``height_m``, ``continuity`` (each optional)."""
    def bad(name: str, why: str) -> InputError:
        return InputError(f"{labels.get(name, name)} {options[name]!r}: {why}")

    for name, value in options.items():
        number = _number(value)
        if name == "smooth" and not (number is not None and 0.0 <= number <= MAX_SMOOTH):
            raise bad(name, f"must be a number of frames from 0 to {MAX_SMOOTH:g}")
        if name == "continuity" and not (number is not None and 0.0 <= number <= MAX_CONTINUITY):
            raise bad(name, f"must be a weight from 0 to {MAX_CONTINUITY:g}")
        if name == "height_m" and not (number is not None and HEIGHT_RANGE[0] <= number <= HEIGHT_RANGE[1]):
            raise bad(name, f"must be a height from {HEIGHT_RANGE[0]:g} to {HEIGHT_RANGE[1]:g} metres")
        if name in ("frame_start", "frame_step") and (number is None or number != int(number)):
            raise bad(name, "must be a whole number of frames")
        if name == "frame_start" and not MIN_FRAME <= number <= MAX_FRAME:
            raise bad(name, f"must be a scene frame from {MIN_FRAME} to {MAX_FRAME} (Blender's range)")
        if name == "frame_step" and not 1 <= number <= MAX_FRAME:
            raise bad(name, f"must be from 1 to {MAX_FRAME} scene frames per keypoint frame")


# ------------------------------------------------------------------ world targets
# ------------------------------------------------------------------ the series pipeline
@dataclass(frozen=True)
class SeriesSettings:
    """Everything one series solve and bake reads: the keypoints, the solve's options and where
    the keys go.  Filled from a figure (:meth:`from_figure`) or by the batch command."""

    model: Model
    numbers: np.ndarray                 #: keypoint frame numbers (F,)
    pixels: np.ndarray                  #: (F, n_observed, 2), NaN for missing
    confidence: np.ndarray              #: (F, n_observed)
    scale: Any = "min"                  #: a :func:`core.series.sequence.steps` scale policy
    continuity: float = 1.0
    smooth: float = 0.0                 #: Gaussian sigma over time, frames
    root_motion: bool = True
    ground: bool = False
    frame_start: int = 1                #: scene frame of the first keypoint frame
    frame_step: int = 1                 #: scene frames per keypoint frame
    height_m: float = 1.75              #: a generated rig's height
    rig_name: str = "PhotoPoseRig"      #: a generated rig's name
    bone_map: Any = None                #: a :class:`core.rigging.bonemap.BoneMap` for any armature
    near_overrides: Mapping[int, Mapping[str, str]] = field(default_factory=dict)
    s_overrides: Mapping[int, float] = field(default_factory=dict)
    focal: float | None = None          #: the pinhole's focal length in pixels; None: orthographic
    principal: Any = None               #: its principal point (px); None: the keypoints' centre
    #: the relative lengths solved with: "estimated" (the subject's, from the series; the preset
    #: where weak) or "preset" (the model's human proportions)
    lengths: str = "estimated"

    @classmethod
    def from_figure(cls, fig: Any) -> "SeriesSettings":
        """The figure's stored keypoints, bake settings and overrides (the panel's Series box).
        Overrides of frames the keypoints no longer have are dropped."""
        model = figure.model_of(fig)
        numbers, pixels, confidence = series.stored(fig, model)
        options = series.overrides(fig, model)
        valid = set(int(n) for n in numbers)
        near = {n: v for n, v in options["near_overrides"].items() if n in valid}
        s_over = {n: v for n, v in options["s_overrides"].items() if n in valid}
        focal, principal = single.lens(fig)
        return cls(model, numbers, pixels, confidence, scale=options["s"], continuity=options["continuity"],
                   smooth=fig.smooth, root_motion=fig.root_motion, ground=fig.ground,
                   frame_start=fig.series_start, frame_step=fig.series_step, height_m=fig.height,
                   rig_name=figure.rig_name(fig), bone_map=bonemap_io.map_of(fig, model),
                   near_overrides=near, s_overrides=s_over, focal=focal, principal=principal,
                   lengths=fig.series_lengths.lower())

    def check(self, labels: Mapping[str, str] = LABELS) -> None:
        """Refuse settings the bake cannot honour (:func:`check_options`; the series' last scene
        frame within Blender's range), naming the option, before the scene changes."""
        check_options(labels, smooth=self.smooth, frame_start=self.frame_start, frame_step=self.frame_step,
                      height_m=self.height_m, continuity=self.continuity)
        if len(self.numbers):
            span = int(self.numbers[-1]) - int(self.numbers[0])
            last = int(self.frame_start) + span * int(self.frame_step)
            if last > MAX_FRAME:
                raise InputError(f"{labels.get('frame_step', 'frame_step')} {self.frame_step}, "
                                 f"{labels.get('frame_start', 'frame_start')} {self.frame_start}: the series' "
                                 f"last keypoint frame ({int(self.numbers[-1])}) would be keyed at scene frame "
                                 f"{last}, beyond Blender's last frame {MAX_FRAME}")

    def scene_frames(self, numbers: np.ndarray) -> np.ndarray:
        """Scene frames of solved keypoint frame ``numbers``: the series' first keypoint frame at
        ``frame_start`` (solved or not: the keys meet the markers, which count from it, and the
        flags, even when the first frame is skipped)."""
        first = self.numbers[0] if len(self.numbers) else 0
        return self.frame_start + (numbers - first) * self.frame_step if len(numbers) else numbers


def solve_steps(settings: SeriesSettings) -> Iterator[tuple[str, int, int]]:
    """Generator: solve the series (yields progress) and return the core's :class:`Series`, its
    model carrying the lengths in use (:func:`lengths_model`).  Nothing in the scene changes.  A
    point without a position has no confidence."""
    settings.check()
    confidence = np.where(np.isnan(settings.pixels[..., 0]), np.nan, settings.confidence)
    model, _ = lengths_model(settings)
    return (yield from core_series.steps(model, settings.pixels, settings.numbers,
                                         s=settings.scale, continuity=settings.continuity,
                                         near_overrides=settings.near_overrides,
                                         s_overrides=settings.s_overrides, confidence=confidence,
                                         focal=settings.focal, principal=settings.principal))


def lengths_model(settings: SeriesSettings) -> tuple[Model, str]:
    """The model the series is solved with and what to say about it: the subject's lengths
    estimated from the series (the preset's where the estimate is weak or the series too short)
    or the preset's."""
    if settings.lengths == "preset":
        return settings.model, "lengths: the preset's human proportions"
    if settings.lengths != "estimated":
        raise InputError(f"lengths must be 'estimated' or 'preset', got {settings.lengths!r}")
    try:
        found = proportions.estimate_series(settings.model, settings.pixels)
    except InputError as exc:
        return settings.model, f"lengths: the preset's ({exc})"
    note = f"lengths: the subject's, estimated from {found.frames} frames"
    if found.weak:
        note += "; the preset's for " + "; ".join(f"{name} ({why})" for name, why in found.weak.items())
    return found.model(settings.model), note


@dataclass(frozen=True)
class Baked:
    """What :func:`bake_solved` wrote."""

    rig: Any
    keys: int
    frames: np.ndarray                  #: the scene frames keyed
    warnings: tuple[str, ...]           #: about the driven rig (non-uniform scale, constraints)


def bake_solved(context: bpy.types.Context, settings: SeriesSettings, result: Series, rig: Any = None,
                fig: Any = None) -> Baked:
    """Write a solved series into the scene: create the rig when there is none, key it.

    With a figure (the panel) the joints sit in front of its photo at the figure's ``s`` (the photo
    and camera are refitted), the figure's rig is used or made, and the per-frame choices and flags
    are kept on the figure.  Without one (the batch) the camera looks along +Y and the rig stands
    ``height_m`` tall with its first frame's root over the origin."""
    settings.check()                      # before the rig is made or anything is keyed
    _check_finite(result)
    model = settings.model
    if fig is not None:
        rig = fig.rig if fig.rig is not None and fig.rig.name in context.scene.objects else None
    if rig is None:
        # a generated rig takes the lengths solved with (the subject's when estimated): it meets the photo
        rig = rig_io.create_rig(context, result.model, settings.height_m, settings.rig_name)
        if fig is not None:
            fig.rig = rig
    stage = Stage(settings.height_m, root_motion=settings.root_motion, ground=0.0 if settings.ground else None)
    if fig is not None:
        photo = figure.photo_of(fig)
        s_ref = max(fig.s, figure.s_min(fig)) or float(result.s[0])
        single.apply_scale(fig, model, s_ref)
        context.view_layer.update()
        stage = replace(stage, photo=photo, depth=single.depth(photo, model, s_ref),
                        photo_distance=(single.photo_distance(model, s_ref, result.focal)
                                        if result.focal is not None else 0.0))
    world = targets(model, result, stage)
    frames = settings.scene_frames(result.frames)
    written = bake(rig, model, frames, world, settings.smooth, settings.bone_map, stage.ground)
    warnings = tuple(bonemap_io.warnings(rig, settings.bone_map)) if settings.bone_map is not None else ()
    if fig is not None:
        series.write_series(fig, result)
        keys.store_bake(fig, world, result, stage, settings.smooth, settings.frame_start, settings.frame_step)
        figure.set_rig_warnings(fig, list(warnings))
    return Baked(rig, written, frames, warnings)


def _check_finite(result: Series) -> None:
    """Refuse a solved series with a NaN or infinite joint or scale (naming the first such frame):
    no key, property or file may get one."""
    bad = ~(np.isfinite(result.joints).all(axis=(1, 2)) & np.isfinite(result.s))
    if result.depth is not None:
        bad |= ~np.isfinite(result.depth)
    if bad.any():
        raise InputError(f"frame {int(result.frames[np.flatnonzero(bad)[0]])}: the solve gave a non-finite "
                         f"joint or scale ({int(bad.sum())} frames); nothing was keyed")


def solve_and_bake(context: bpy.types.Context, settings: SeriesSettings,
                   progress: Callable[[str, int, int], None] | None = None, rig: Any = None,
                   fig: Any = None) -> tuple[Series, Baked]:
    """:func:`solve_steps` run to the end (``progress`` told each step; it may raise to cancel,
    and then nothing has changed), then :func:`bake_solved`."""
    result = run(solve_steps(settings), progress)
    baked = bake_solved(context, settings, result, rig=rig, fig=fig)
    if progress is not None:
        progress("keys", len(baked.frames), len(baked.frames))
    return result, baked
