#!/usr/bin/env python3
"""Mutation run: plant known bugs one at a time and check that the tests catch them (issue #16).

Each entry of :data:`MUTANTS` is a realistic bug (an off-by-one, a flipped sign, a dropped check, a
swapped index, a missing flag) in one area of Photo Pose -- solver, ranking, series, posing, bone
maps, importers, registration, undo, batch validation, output writing -- with the tests of the tier
it belongs to.  For every mutant the tool

1. copies the working tree (the files git tracks plus untracked, non-ignored ones:
   ``git ls-files --cached --others --exclude-standard``) into a fresh temporary folder, never
   touching the repository itself;
2. replaces the mutant's ``old`` snippet by ``new`` there (the snippet must occur exactly once in
   the file: a missing or ambiguous snippet refuses the mutant with a message saying so, so the
   list stays valid as the code changes);
3. runs ``.venv/bin/python -m pytest -c tests/pytest.ini -p no:cacheprovider -q -x <selection>``
   in that folder, for each of the mutant's selections (lists of pytest arguments: paths, maybe
   ``-k``), and prints whether it was *caught* (a selection failed) or *survived* (all passed).

Before any mutant, every distinct selection runs once on an unmutated copy (the *baseline*): a
mutant whose selection is red without the bug is reported "baseline red", not caught.  A selection
whose tests were all skipped or deselected (no bpy venv, no root for the chroots) is "not run".
The copy is one snapshot taken at the start, so the baseline and the mutants test the same code
even while the working tree changes.

This is a tool, not part of CI (nor of its time budget): run it by hand after changing the tests
or the code they guard, and keep the README's table up to date with ``--markdown``.

Usage (from the repository root; the venvs of ``tools/setup.sh`` must exist, none is created)::

    .venv/bin/python tools/mutate.py --list                 # the mutants, their tiers, snippet check
    .venv/bin/python tools/mutate.py                        # every mutant (bpy and real_blender too)
    .venv/bin/python tools/mutate.py --tier core,bench,layout
    .venv/bin/python tools/mutate.py --only 'series/*' posing/quaternion-sign-continuity
    .venv/bin/python tools/mutate.py --tier core --markdown # the result table as Markdown
    .venv/bin/python tools/mutate.py --only undo --keep     # keep the scratch copies to look at

A mutant's tier comes from its selection's paths: ``tests/core`` core, ``tests/bench`` bench,
``tests/bpy`` bpy, ``tests/real_blender`` real_blender, ``tests/test_*.py`` layout; ``--tier``
keeps the selections of those tiers.  real_blender selections need root (the Debian chroots) and
are left out with a note otherwise.  The environment is the one ``tools/test.sh`` gives the suite:
``PHOTOPOSE_BPY_PYTHONS`` (the bpy venvs that exist) and ``PHOTOPOSE_BLENDER_EXT``, with ``CI``
unset (a skip stays a skip) and ``HYPOTHESIS_PROFILE=ci`` unless set (the same examples on every
run, so caught/survived does not depend on luck).  pytest's temporary folders go inside the
scratch copy.  A selection path that does not exist (yet) is left out with a note.

Exit status: 0 every mutant that ran was caught; 1 some mutant survived; 2 a mutant was refused
(its snippet is missing or ambiguous), its baseline was red, or pytest itself failed.

Adding a mutant: read the code, pick a bug a user would notice (not a syntax error, not a change
that behaves the same), and append a ``Mutant`` to :data:`MUTANTS` with a unique ``id``
(``area-slug/what-breaks``), its ``area`` (one of :data:`AREAS`), a one-line ``description`` of
what the user sees, the repo-relative ``file``, an ``old`` snippet long enough to be unique in
that file (include the ``def``/``class`` line or a neighbour when the line repeats), the ``new``
text, and the ``selections`` that should catch it (``sel("tests/core/test_x.py", "-k", "name")``).
``also`` holds further ``(old, new)`` edits of the same file, applied in order (to move a check
rather than drop it).  Then run ``--list`` (the snippet check) and ``--only <id>``: a mutant that
survives is either a missing test (write it) or an equivalent mutant (replace it).
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHON = ROOT / ".venv" / "bin" / "python"
BPY_VERSIONS = ("4.2.0", "4.5.15", "5.0.1")
BLENDER_EXT = ROOT / ".venv-bpy-5.0.1/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py"

AREAS = ("solver", "ranking", "series", "posing", "bone maps", "importers", "registration", "undo",
         "batch validation", "output writing")
#: tests/<folder> -> tier; test files directly in tests/ are the layout tier (as tests/conftest.py)
TIER_FOLDERS = {"core": "core", "bench": "bench", "bpy": "bpy", "real_blender": "real_blender"}
TIERS = ("core", "bench", "layout", "bpy", "real_blender")


def sel(*args: str) -> tuple[str, ...]:
    """One selection: pytest arguments (test paths relative to the repository, ``-k EXPR`` ...)."""
    return tuple(args)


@dataclass(frozen=True)
class Mutant:
    """One planted bug: replace ``old`` (exactly once in ``file``) by ``new``, then ``also``'s edits."""

    id: str
    area: str
    description: str
    file: str
    old: str
    new: str
    selections: tuple[tuple[str, ...], ...]
    also: tuple[tuple[str, str], ...] = field(default=())

    @property
    def edits(self) -> tuple[tuple[str, str], ...]:
        return ((self.old, self.new),) + self.also


SERIES_TESTS = sel("tests/core/test_sequence.py", "tests/core/test_series_reference.py")
POSING_TESTS = sel("tests/core/test_posing.py", "tests/core/test_rig_parts.py")
INSTALLED = sel("tests/bpy/test_in_blender.py", "-k", "installed")
BPY_SERIES = sel("tests/bpy/test_in_blender.py", "-k", "series")
WINDOW_UNDO = sel("tests/real_blender", "-k", "window_undo")

MUTANTS: tuple[Mutant, ...] = (
    # ------------------------------------------------------------------ solver
    Mutant("solver/near-ends-reversed", "solver",
           "every joint marked nearer comes out farther: the depth step of each segment has the wrong sign",
           "core/solve/solver.py",
           "    dz = np.where(near, magnitude, -magnitude)\n    return assemble(model, plane, s, dz)",
           "    dz = np.where(near, -magnitude, magnitude)\n    return assemble(model, plane, s, dz)",
           (sel("tests/core/test_solver.py"),)),
    Mutant("solver/pixel-aspect-inverted", "solver",
           "photos with non-square pixels are stretched the wrong way (u divided by the pixel aspect, not multiplied)",
           "core/solve/solver.py",
           "plane = pixels * np.array([aspect, -1.0])",
           "plane = pixels * np.array([1.0 / aspect, -1.0])",
           (sel("tests/core/test_solver.py", "tests/core/test_reconstruct.py"),)),
    Mutant("solver/missing-end-measured", "solver",
           "a segment with an undetected end is measured to the image corner: a phantom length sets s_min",
           "core/solve/solver.py",
           "        d2[unseen > 0] = np.nan\n",
           "",
           (sel("tests/core/test_solver.py", "tests/core/test_occlusion.py", "tests/core/test_reconstruct.py"),)),
    # ------------------------------------------------------------------ ranking
    Mutant("ranking/worst-first", "ranking",
           "Ranked Near Ends offers the least plausible pose first",
           "core/rank/ranking.py",
           "    order = np.argsort(values, kind=\"stable\")\n    if top is not None:",
           "    order = np.argsort(-values, kind=\"stable\")\n    if top is not None:",
           (sel("tests/core/test_ranking.py", "tests/core/test_learned.py"),)),
    Mutant("ranking/learned-cost-sign", "ranking",
           "the learned prior is read backwards: each segment's less likely near end (by the network) is favoured",
           "core/rank/ranking.py",
           "(cost[:, :, 1] - cost[:, :, 0]) @ rows.T.astype(float)",
           "(cost[:, :, 0] - cost[:, :, 1]) @ rows.T.astype(float)",
           (sel("tests/core/test_ranking.py", "tests/core/test_learned.py", "tests/core/test_prior.py"),)),
    Mutant("ranking/confidence-of-the-other-end", "ranking",
           "the near-end list shows the confidence of the end not chosen (a 90 % sure choice shows 10 %)",
           "core/rank/ranking.py",
           "    return np.where(near, p, 1.0 - p)",
           "    return np.where(near, 1.0 - p, p)",
           (sel("tests/core/test_learned.py", "tests/core/test_ranking.py", "tests/core/test_reconstruct.py"),)),
    Mutant("ranking/top-choice-of-the-wrong-torso", "ranking",
           "frames ranked together (a series' hidden joints, reconstruct over many frames) take the least "
           "plausible torso setting's best limbs",
           "core/rank/ranking.py",
           "        h = total.argmin(-1)\n",
           "        h = total.argmax(-1)\n",
           (sel("tests/core/test_ranking.py", "-k", "top_choices"),)),
    Mutant("series/inferred-from-the-first-guess", "series",
           "a series' hidden joints are inferred from the starting near ends, not from the ranked ones",
           "core/solve/occlusion.py",
           "        start = ranked[i] if fixed is None else np.where(fixed[f], near[f], ranked[i])\n",
           "        start = near[f]\n",
           (sel("tests/core/test_occlusion.py", "-k", "together"),)),
    # ------------------------------------------------------------------ series
    Mutant("series/continuity-same-frame", "series",
           "the continuity term compares each frame with itself: near ends flicker between frames of a series",
           "core/series/sequence.py",
           "directions[:-1], directions[1:]",
           "directions[:-1], directions[:-1]",
           (SERIES_TESTS,)),
    Mutant("series/override-inverted", "series",
           "a near end set by hand on a frame of a series comes out as the other end",
           "core/series/sequence.py",
           "(rows[None, :, :] != sub_value[:, None, :])",
           "(rows[None, :, :] == sub_value[:, None, :])",
           (SERIES_TESTS,)),
    Mutant("series/hand-edit-keys-the-next-frame", "series",
           "a flip on a frame of a baked series is keyed on the frame after it",
           "bridge/keys.py",
           "    world[k] = here\n",
           "    world[min(k + 1, len(world) - 1)] = here\n",
           (BPY_SERIES,)),
    Mutant("series/hand-edit-not-keyed", "series",
           "a flip on a frame of a baked series poses the rig but its keys change only at the next bake",
           "bridge/single.py",
           "    if number is not None and posed:\n",
           "    if number is not None and not posed:\n",
           (BPY_SERIES,)),
    Mutant("posing/rekeyed-signs-ignore-the-old-keys", "posing",
           "a window keyed again takes the solve's quaternion signs: a sign jump at its edge",
           "core/rigging/posing.py",
           "        sign = np.where(known, np.sign(dot_ref), np.where(follow < 0, -1.0, 1.0))\n",
           "        sign = np.where(follow < 0, -1.0, 1.0)\n",
           (POSING_TESTS,)),
    Mutant("series/flip-flagged-a-frame-early", "series",
           "a segment that flips between two frames is flagged on the frame before the flip",
           "core/series/sequence.py",
           "        out.append(Flag(int(frames[f + 1]), \"flip\",",
           "        out.append(Flag(int(frames[f]), \"flip\",",
           (SERIES_TESTS,)),
    Mutant("series/viterbi-backtrack-shifted", "series",
           "the series' dynamic programme backtracks through the previous frame's pointers: the joint "
           "near-end choice is no longer the best one",
           "core/series/dynprog.py",
           "        path[f - 1] = back[f, np.arange(chains), path[f]]",
           "        path[f - 1] = back[f - 1, np.arange(chains), path[f]]",
           (SERIES_TESTS,)),
    # ------------------------------------------------------------------ posing
    Mutant("posing/quaternion-sign-continuity", "posing",
           "quaternion keys flip sign again after the second fix in a row: bones spin the long way between keys",
           "core/rigging/posing.py",
           "np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)",
           "np.where(dots < 0, -1.0, 1.0)",
           (POSING_TESTS,)),
    Mutant("posing/bake-keys-not-continuous", "posing",
           "the series bake keys the solver's raw quaternions (w >= 0): a bone turning past 180 degrees "
           "swings back the long way",
           "bridge/keys.py",
           "    quats = posing.continuous(quats)\n",
           "",
           (BPY_SERIES,)),
    Mutant("posing/chain-turn-in-local-axes", "posing",
           "a spine of several bones (Mixamo's Spine, Spine1, Spine2) shares its turn about the wrong axes: "
           "the chest does not end where the torso is",
           "core/rigging/posing.py",
           "fraction(rotation @ np.swapaxes(carried, -1, -2), float(chain.share[b]))",
           "fraction(np.swapaxes(carried, -1, -2) @ rotation, float(chain.share[b]))",
           (POSING_TESTS,)),
    Mutant("posing/head-offset-dropped", "posing",
           "a bone whose head sits off its joint at rest (a Hips bone below the pelvis centre) is moved onto "
           "the joint: the character is shifted by that offset",
           "core/rigging/posing.py",
           "            head = targets[:, chain.anchor[b]] + delta @ chain.offset[b]",
           "            head = targets[:, chain.anchor[b]]",
           (POSING_TESTS,)),
    # ------------------------------------------------------------------ bone maps
    Mutant("bonemaps/mixamo-forearms-swapped", "bone maps",
           "Auto-Map on a Mixamo character drives the left forearm bone with the right forearm and back",
           "core/rigging/rigmaps/mixamo.json",
           "\"left_forearm\": [\n      \"LeftForeArm\"",
           "\"left_forearm\": [\n      \"RightForeArm\"",
           (sel("tests/core/test_bonemap.py"), sel("tests/bpy/test_bonemap_blender.py")),
           also=(("\"right_forearm\": [\n      \"RightForeArm\"", "\"right_forearm\": [\n      \"LeftForeArm\""),)),
    Mutant("bonemaps/duplicate-bone-accepted", "bone maps",
           "a bone-map preset giving one bone to two parts loads without a word; one part's pose is lost",
           "core/rigging/mapdata.py",
           "                if bone in used:\n"
           "                    raise InputError(f\"{source}: bone '{bone}' is mapped to both '{used[bone]}' "
           "and '{part}'\")\n",
           "",
           (sel("tests/core/test_bonemap.py"),)),
    Mutant("bonemaps/rig-scale-mean", "bone maps",
           "a character with short legs is sized by the mean bone ratio: its torso and arms leave the photo",
           "core/rigging/bonemap.py",
           "    return float(np.median(ratios))",
           "    return float(np.mean(ratios))",
           (sel("tests/core/test_bonemap.py"),)),
    # ------------------------------------------------------------------ importers
    Mutant("importers/natural-order-lost", "importers",
           "files named shot2, shot10 are read in text order (shot10 first) and numbered so",
           "core/keypoints/files.py",
           "    return tuple(int(p) if k % 2 else p for k, p in enumerate(parts)), path",
           "    return tuple(parts), path",
           (sel("tests/core/test_keypoints.py"),)),
    Mutant("importers/coco-unlabelled-kept", "importers",
           "COCO ground truth's unlabelled keypoints (v = 0) become joints at the image's top-left corner",
           "core/keypoints/coco.py",
           "        if values[i + 2] > 0:",
           "        if values[i + 2] >= 0:",
           (sel("tests/core/test_keypoints.py"),)),
    Mutant("importers/openpose-zeros-kept", "importers",
           "OpenPose's (0, 0, 0) for an undetected keypoint is read as a joint at pixel (0, 0)",
           "core/keypoints/openpose.py",
           "zeros_missing=True,",
           "zeros_missing=False,",
           (sel("tests/core/test_keypoints.py"),)),
    Mutant("importers/mediapipe-y-by-width", "importers",
           "MediaPipe's normalised y is scaled by the image width: on a non-square photo every joint is off",
           "core/keypoints/mediapipe_landmarks.py",
           "    u, v = x * size[0], y * size[1]",
           "    u, v = x * size[0], y * size[0]",
           (sel("tests/core/test_keypoints.py"),)),
    # ------------------------------------------------------------------ registration
    Mutant("registration/first-class-left-registered", "registration",
           "disabling the extension leaves its first class (a property group) registered",
           "__init__.py",
           "    for cls in reversed(list(_classes())):",
           "    for cls in list(_classes())[:0:-1]:",
           (INSTALLED,)),
    Mutant("registration/overlay-left-on-disable", "registration",
           "disabling the extension leaves the ghost and inset overlay's draw handlers in every 3D viewport",
           "__init__.py",
           "    overlay.unregister_overlay()\n",
           "",
           (INSTALLED,)),
    Mutant("registration/draw-handler-not-removed", "registration",
           "unregister forgets the viewport draw handlers but clears their handles: disabled code keeps drawing",
           "overlay.py",
           "        bpy.types.SpaceView3D.draw_handler_remove(_handles.pop(), \"WINDOW\")\n",
           "        _handles.pop()\n",
           (INSTALLED,)),
    Mutant("registration/keys-left-on-disable", "registration",
           "disabling the extension leaves its F key in the add-on key configuration",
           "__init__.py",
           "    keymaps.unregister_keymaps()\n",
           "",
           (INSTALLED,)),
    Mutant("registration/frame-handler-left", "registration",
           "disabling the extension leaves the series' frame-change handler: scrubbing runs unloaded code",
           "__init__.py",
           "    series.unregister_handlers()\n",
           "",
           (INSTALLED,)),
    # ------------------------------------------------------------------ undo
    Mutant("undo/flip-near-end-no-undo", "undo",
           "Ctrl+Z after Flip Near End undoes the step before it (the flip pushes no undo step)",
           "operators/pose.py",
           "    bl_idname = \"photo_pose.flip_near_end\"\n    bl_label = \"Flip Near End\"\n"
           "    bl_options = {\"REGISTER\", \"UNDO\"}",
           "    bl_idname = \"photo_pose.flip_near_end\"\n    bl_label = \"Flip Near End\"\n"
           "    bl_options = {\"REGISTER\"}",
           (INSTALLED, WINDOW_UNDO)),
    Mutant("undo/auto-map-no-undo", "undo",
           "Ctrl+Z after Auto-Map Bones keeps the map and undoes the step before it",
           "operators/bonemap.py",
           "    bl_idname = \"photo_pose.auto_map\"\n    bl_label = \"Auto-Map Bones\"\n"
           "    bl_options = {\"REGISTER\", \"UNDO\"}",
           "    bl_idname = \"photo_pose.auto_map\"\n    bl_label = \"Auto-Map Bones\"\n"
           "    bl_options = {\"REGISTER\"}",
           (INSTALLED, WINDOW_UNDO)),
    Mutant("undo/auto-near-ends-no-undo", "undo",
           "Ctrl+Z after Auto Near Ends keeps the automatic choice and undoes the step before it",
           "operators/pose.py",
           "    bl_idname = \"photo_pose.auto_near_ends\"\n    bl_label = \"Auto Near Ends\"\n"
           "    bl_options = {\"REGISTER\", \"UNDO\"}",
           "    bl_idname = \"photo_pose.auto_near_ends\"\n    bl_label = \"Auto Near Ends\"\n"
           "    bl_options = {\"REGISTER\"}",
           (INSTALLED, WINDOW_UNDO)),
    # ------------------------------------------------------------------ batch validation
    Mutant("batch/fps-checked-after-save", "batch validation",
           "the batch with --fps 0 overwrites the user's .blend before refusing the option",
           "cli.py",
           "    if args.fps is not None and not 1 <= args.fps <= 1000:\n"
           "        raise InputError(f\"--fps {args.fps}: must be between 1 and 1000\")\n",
           "",
           (BPY_SERIES,),
           also=(("                              int(frames[0]), int(frames[-1]), progress)\n",
                  "                              int(frames[0]), int(frames[-1]), progress)\n"
                  "    if args.fps is not None and not 1 <= args.fps <= 1000:\n"
                  "        raise InputError(f\"--fps {args.fps}: must be between 1 and 1000\")\n"),)),
    Mutant("batch/step-zero-accepted", "batch validation",
           "--step 0 (or a Step of 0 in the panel) is accepted: every keypoint frame is keyed on one scene frame",
           "bridge/bake.py",
           "if name == \"frame_step\" and not 1 <= number <= MAX_FRAME:",
           "if name == \"frame_step\" and not 0 <= number <= MAX_FRAME:",
           (BPY_SERIES,)),
    Mutant("batch/scale-word-traceback", "batch validation",
           "--scale fast (a misspelt word) ends the batch with a Python traceback instead of exit 2 naming it",
           "core/cli.py",
           "        return float(text)\n    except ValueError:",
           "        return float(text)\n    except TypeError:",
           (sel("tests/core/test_cli.py"), BPY_SERIES)),
    # ------------------------------------------------------------------ output writing
    Mutant("output/fbx-never-written", "output writing",
           "the batch accepts --fbx but never writes the file",
           "cli.py",
           "((out, \"BLEND\"), (bvh, \"BVH\"), (fbx, \"FBX\"))",
           "((out, \"BLEND\"), (bvh, \"BVH\"))",
           (BPY_SERIES,)),
    Mutant("output/export-last-frame-dropped", "output writing",
           "the batch's BVH and FBX stop one frame before the last keyed frame",
           "cli.py",
           "int(frames[0]), int(frames[-1]), progress)",
           "int(frames[0]), int(frames[-1]) - 1, progress)",
           (BPY_SERIES,)),
    Mutant("output/written-in-place", "output writing",
           "the batch writes each output straight over its target: a Ctrl+C between two files leaves a new .blend "
           "beside an old BVH",
           "cli.py",
           "            temp = outputs.temporary(path)\n",
           "            temp = path\n",
           (sel("tests/bpy/test_batch_signals.py"),)),
    Mutant("output/input-overwritten", "output writing",
           "batch --keypoints in.json --out in.json replaces the keypoint file with a .blend",
           "cli.py",
           "        if key in inputs:\n",
           "        if key in inputs and False:\n",
           (BPY_SERIES,)),
    Mutant("output/sigterm-mid-export-traceback", "output writing",
           "SIGTERM during the BVH export prints a traceback and leaves a truncated BVH (the signal raises "
           "inside Blender's exporter instead of stopping at the next step)",
           "cli.py",
           "    def _caught(self, signum, frame) -> None:\n        self.signum = signum\n",
           "    def _caught(self, signum, frame) -> None:\n        raise Cancelled(signum)\n",
           (sel("tests/bpy/test_batch_signals.py"),)),
    Mutant("output/detector-y-by-width", "output writing",
           "python3 -m core detect writes y normalised by the width: joints of a non-square photo read back off",
           "core/detect/keypoints.py",
           "\"y\": float(p[1] / height)",
           "\"y\": float(p[1] / width)",
           (sel("tests/core/test_detect_cli.py", "-k", "frame_entry or document"),)),
    Mutant("output/detector-size-swapped", "output writing",
           "python3 -m core detect writes a portrait photo's size as landscape (width and height swapped)",
           "core/detect/command.py",
           "(numbers[k], path, (image.shape[1], image.shape[0]))",
           "(numbers[k], path, (image.shape[0], image.shape[1]))",
           (sel("tests/core/test_detect_cli.py"),)),
)


# ====================================================================== checks
class Refused(Exception):
    """A mutant that cannot be planted in this tree (its snippet is missing or ambiguous)."""


def _selection_paths(selection: tuple[str, ...]) -> list[str]:
    """The test paths of a selection (the arguments that are neither options nor option values)."""
    paths, skip = [], False
    for arg in selection:
        if skip:
            skip = False
        elif arg in ("-k", "-m", "-p", "-o"):
            skip = True
        elif not arg.startswith("-"):
            paths.append(arg)
    return paths


def tier_of(selection: tuple[str, ...]) -> str:
    """The one tier of a selection, from its paths (``tests/<folder>/...`` or ``tests/test_*.py``)."""
    tiers = set()
    for path in _selection_paths(selection):
        parts = Path(path.split("::")[0]).parts
        if not parts or parts[0] != "tests" or len(parts) < 2:
            raise ValueError(f"selection {' '.join(selection)}: {path} is not under tests/")
        tiers.add("layout" if len(parts) == 2 and parts[1].endswith(".py") else TIER_FOLDERS.get(parts[1], "?"))
    if not tiers or "?" in tiers or len(tiers) > 1:
        raise ValueError(f"selection {' '.join(selection)}: needs test paths of one tier folder, got {sorted(tiers)}")
    return tiers.pop()


def check_definitions(mutants: tuple[Mutant, ...] = MUTANTS) -> None:
    """The list itself is well formed (unique ids, known areas, one tier per selection)."""
    seen = set()
    for m in mutants:
        if m.id in seen:
            raise SystemExit(f"mutate.py: mutant id {m.id} appears twice")
        seen.add(m.id)
        if m.area not in AREAS:
            raise SystemExit(f"mutate.py: {m.id}: area {m.area!r} is not one of {', '.join(AREAS)}")
        if not m.selections:
            raise SystemExit(f"mutate.py: {m.id}: no test selection")
        for old, new in m.edits:
            if not old or old == new:
                raise SystemExit(f"mutate.py: {m.id}: an edit must replace a non-empty snippet by something else")
        for selection in m.selections:
            try:
                tier_of(selection)
            except ValueError as exc:
                raise SystemExit(f"mutate.py: {m.id}: {exc}") from None


def mutated_text(m: Mutant, text: str) -> str:
    """``text`` with the mutant's edits applied in order; :class:`Refused` when a snippet is not
    there exactly once."""
    for k, (old, new) in enumerate(m.edits):
        count = text.count(old)
        if count != 1:
            which = "its snippet" if len(m.edits) == 1 else f"its snippet #{k + 1}"
            first = old.strip().splitlines()[0] if old.strip() else old
            problem = "is not in" if count == 0 else f"occurs {count} times in"
            raise Refused(f"{m.id}: {which} {problem} {m.file} ({first[:70]!r}); the code changed: update "
                          f"MUTANTS in tools/mutate.py ({'make it unique' if count else 'find the new code'})")
        text = text.replace(old, new, 1)
    return text


def snippet_status(m: Mutant, tree: Path) -> str:
    path = tree / m.file
    if not path.is_file():
        return f"no file {m.file}"
    try:
        mutated_text(m, path.read_text(encoding="utf-8"))
    except Refused as exc:
        return str(exc).split(": ", 1)[1]
    return "ok"


# ====================================================================== scratch copies
def tree_files(root: Path) -> list[str]:
    out = subprocess.run(["git", "-C", str(root), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, check=True)
    return sorted({name for name in out.stdout.decode("utf-8", "surrogateescape").split("\0") if name})


def snapshot(root: Path, names: list[str]) -> Path:
    """A copy of ``names`` (relative to ``root``) in a new temporary folder; files git still lists
    but that were deleted are left out."""
    dest = Path(tempfile.mkdtemp(prefix="photo-pose-snapshot-"))
    for name in names:
        src = root / name
        if not (src.is_file() or src.is_symlink()):
            continue
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target, follow_symlinks=False)
    return dest


def scratch_copy(snap: Path, prefix: str) -> Path:
    dest = Path(tempfile.mkdtemp(prefix=prefix))
    shutil.copytree(snap, dest, symlinks=True, dirs_exist_ok=True)
    return dest


def plant(m: Mutant, scratch: Path) -> None:
    path = scratch / m.file
    if not path.is_file():
        raise Refused(f"{m.id}: {m.file} does not exist")
    before = path.read_text(encoding="utf-8")
    after = mutated_text(m, before)
    path.write_text(after, encoding="utf-8")
    if path.read_text(encoding="utf-8") != after or after == before:
        raise Refused(f"{m.id}: {m.file} did not change in the scratch copy")


# ====================================================================== running pytest
def environment() -> dict[str, str]:
    """What tools/test.sh gives the suite, with CI unset and pinned hypothesis examples."""
    env = dict(os.environ)
    env.pop("CI", None)
    env.setdefault("HYPOTHESIS_PROFILE", "ci")
    pythons = [str(ROOT / f".venv-bpy-{v}" / "bin" / "python") for v in BPY_VERSIONS]
    env["PHOTOPOSE_BPY_PYTHONS"] = os.pathsep.join(p for p in pythons if os.path.exists(p))
    if BLENDER_EXT.is_file():
        env["PHOTOPOSE_BLENDER_EXT"] = str(BLENDER_EXT)
    else:
        env.pop("PHOTOPOSE_BLENDER_EXT", None)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


_COUNT = re.compile(r"(\d+) (failed|passed|skipped|deselected|errors?|xfailed|xpassed)\b")
_SUMMARY = re.compile(r"(?:\d+ (?:failed|passed|skipped|deselected|errors?|xfailed|xpassed|warnings?)|no tests ran)"
                      r".* in [0-9.]+s")
#: the header of a failure's report: ``____ test_name[param] ____`` or ``____ ERROR collecting x.py ____``
_FAILED = re.compile(r"^_+ (\S.*?) _+$", re.M)


@dataclass
class Run:
    """One pytest run of one selection: ``outcome`` pass / fail / notrun / error."""

    outcome: str
    summary: str
    seconds: float
    first_failure: str = ""
    output: str = ""


def parse(returncode: int, output: str, seconds: float) -> Run:
    lines = [line.strip("= ").strip() for line in output.splitlines()]
    summary = next((line for line in reversed(lines) if _SUMMARY.search(line)), "")
    counts: dict[str, int] = {}
    for number, word in _COUNT.findall(summary):
        counts["error" if word.startswith("error") else word] = int(number)
    summary = re.sub(r" in [0-9.]+s.*$", "", summary) or f"pytest exit status {returncode}"
    failures = _FAILED.findall(output)
    first = failures[0] if failures else ""
    ran = counts.get("passed", 0) + counts.get("failed", 0) + counts.get("error", 0) + counts.get("xpassed", 0)
    if returncode == 0:
        if ran == 0 and counts.get("xfailed", 0) == 0:
            why = "skipped" if counts.get("skipped") else "deselected" if counts.get("deselected") else "nothing ran"
            return Run("notrun", f"not run ({why}: {summary})", seconds, output=output)
        return Run("pass", summary, seconds, output=output)
    if returncode == 1:
        return Run("fail", summary, seconds, first, output)
    if returncode == 2 and counts.get("error"):      # an error while collecting (an import failed)
        return Run("fail", summary + " (collection)", seconds, first, output)
    if returncode == 5 and counts.get("deselected"):
        return Run("notrun", f"not run (deselected: {summary})", seconds, output=output)
    what = {2: "interrupted", 3: "internal error", 4: "usage error", 5: "no tests collected"}.get(returncode, "")
    return Run("error", f"pytest exit status {returncode}{': ' + what if what else ''} ({summary})", seconds,
               output=output)


def run_pytest(scratch: Path, selection: tuple[str, ...], timeout: float | None) -> Run:
    command = [str(PYTHON), "-m", "pytest", "-c", "tests/pytest.ini", "-p", "no:cacheprovider", "-q", "-x",
               f"--basetemp={scratch / '.mutate-tmp'}", *selection]
    start = time.perf_counter()
    try:
        done = subprocess.run(command, cwd=scratch, env=environment(), capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode(errors="replace") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        return Run("timeout", f"timed out after {timeout:.0f} s", time.perf_counter() - start, output=out)
    return parse(done.returncode, done.stdout + done.stderr, time.perf_counter() - start)


def present(snap: Path, selection: tuple[str, ...]) -> tuple[tuple[str, ...], list[str]]:
    """The selection without the test paths that do not exist in the snapshot, and those left out."""
    missing = [p for p in _selection_paths(selection) if not (snap / p.split("::")[0]).exists()]
    return tuple(a for a in selection if a not in missing), missing


# ====================================================================== the run
@dataclass
class Result:
    mutant: Mutant
    result: str = "not run"       # caught / survived / not run / baseline red / error / refused
    tiers: str = ""
    seconds: float = 0.0
    details: list[str] = field(default_factory=list)


def _label(selection: tuple[str, ...]) -> str:
    return shlex.join(selection)


def _short_failure(name: str) -> str:
    return name[:70]


def combine(parts: list[str]) -> str:
    """One mutant's result from its selections' results."""
    for result in ("caught", "survived", "error", "baseline red"):
        if result in parts:
            return result
    return "not run"


def print_table(rows: list[list[str]], header: list[str], markdown: bool) -> None:
    if markdown:
        print("| " + " | ".join(header) + " |")
        print("|" + "|".join("---" for _ in header) + "|")
        for row in rows:
            print("| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |")
        return
    widths = [max(len(header[i]), *(len(r[i]) for r in rows)) if rows else len(header[i]) for i in range(len(header))]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())


def list_mutants(mutants: list[Mutant], markdown: bool) -> int:
    rows, bad = [], 0
    for m in mutants:
        status = snippet_status(m, ROOT)
        bad += status != "ok"
        tiers = ",".join(dict.fromkeys(tier_of(s) for s in m.selections))
        selection = " + ".join(_label(s) for s in m.selections)
        rows.append([m.id, m.area, tiers, m.file, status, m.description, selection])
    if markdown:
        print_table(rows, ["id", "area", "tier", "file", "snippet", "bug", "selection"], markdown)
    else:
        width = max(len(r[0]) for r in rows) if rows else 2
        for m_id, area, tiers, path, status, bug, selection in rows:
            print(f"{m_id:<{width}}  {area} [{tiers}]  {path}" + ("" if status == "ok" else f"  REFUSED: {status}"))
            print(f"{'':<{width}}  bug:   {bug}")
            print(f"{'':<{width}}  tests: {selection}")
    per_area = {a: sum(m.area == a for m in mutants) for a in AREAS}
    print(f"\n{len(mutants)} mutants: " + ", ".join(f"{a} {n}" for a, n in per_area.items() if n)
          + (f"; {bad} refused (snippet missing or ambiguous)" if bad else ""))
    return 2 if bad else 0


def choose(patterns: list[str] | None) -> list[Mutant]:
    if not patterns:
        return list(MUTANTS)
    chosen = []
    for pattern in patterns:
        hits = [m for m in MUTANTS if fnmatch.fnmatchcase(m.id, pattern) or m.area == pattern
                or m.id.split("/")[0] == pattern]
        if not hits:
            raise SystemExit(f"mutate.py: --only {pattern}: no mutant id or area matches (see --list)")
        chosen += [m for m in hits if m not in chosen]
    return chosen


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tools/mutate.py", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--list", action="store_true", help="print the mutants (and check their snippets); run nothing")
    parser.add_argument("--only", nargs="+", metavar="ID", help="these mutants (ids, shell patterns or areas)")
    parser.add_argument("--tier", default=",".join(TIERS),
                        help=f"comma-separated tiers whose selections run (default: all: {','.join(TIERS)})")
    parser.add_argument("--keep", action="store_true", help="keep the scratch copies (their paths are printed)")
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown (for the README)")
    parser.add_argument("--timeout", type=float, default=None,
                        help="seconds per mutated pytest run (default: 4 x its baseline + 120); a timeout counts as caught")
    args = parser.parse_args(argv)
    check_definitions()
    tiers = [t.strip() for t in args.tier.split(",") if t.strip()]
    unknown = [t for t in tiers if t not in TIERS]
    if unknown:
        parser.error(f"--tier: unknown tier(s) {', '.join(unknown)}; the tiers are {', '.join(TIERS)}")
    mutants = [m for m in choose(args.only) if any(tier_of(s) in tiers for s in m.selections)]
    if args.list:
        return list_mutants(mutants, args.markdown)
    if not mutants:
        print(f"mutate.py: no mutant has a selection in tier(s) {', '.join(tiers)}")
        return 0
    if not PYTHON.exists():
        raise SystemExit(f"mutate.py: {PYTHON} does not exist: run tools/setup.sh first")
    is_root = hasattr(os, "geteuid") and os.geteuid() == 0

    names = tree_files(ROOT)
    snap = snapshot(ROOT, names)
    print(f"snapshot of {ROOT} ({len(names)} files) in {snap}", flush=True)
    results = [Result(m) for m in mutants]
    plans: dict[str, list[tuple[tuple[str, ...], str]]] = {}   # mutant id -> [(selection to run, its tier)]
    notes: dict[str, list[str]] = {}
    for r in results:
        plans[r.mutant.id], notes[r.mutant.id] = [], []
        for selection in r.mutant.selections:
            tier = tier_of(selection)
            if tier not in tiers:
                continue
            if tier == "real_blender" and not is_root:
                notes[r.mutant.id].append(f"{_label(selection)}: not run (real_blender needs root)")
                continue
            kept, missing = present(snap, selection)
            if missing:
                notes[r.mutant.id].append(f"{', '.join(missing)} missing: left out")
            if not _selection_paths(kept):
                notes[r.mutant.id].append(f"{_label(selection)}: not run (no test file)")
                continue
            plans[r.mutant.id].append((kept, tier))
        r.tiers = ",".join(dict.fromkeys(tier_of(s) for s in r.mutant.selections if tier_of(s) in tiers))

    # refuse stale mutants before spending time on baselines
    for r in results:
        path = snap / r.mutant.file
        try:
            if not path.is_file():
                raise Refused(f"{r.mutant.id}: {r.mutant.file} does not exist")
            mutated_text(r.mutant, path.read_text(encoding="utf-8"))
        except Refused as exc:
            r.result = "refused"
            r.details.append(str(exc))
            print(f"refused  {exc}", flush=True)

    baseline: dict[tuple[str, ...], Run] = {}
    wanted = list(dict.fromkeys(s for r in results if r.result != "refused" for s, _ in plans[r.mutant.id]))
    if wanted:
        base = scratch_copy(snap, "photo-pose-baseline-")
        try:
            for selection in wanted:
                run = run_pytest(base, selection, None)
                baseline[selection] = run
                state = {"pass": "green", "fail": "RED", "notrun": "not run", "error": "ERROR",
                         "timeout": "ERROR"}[run.outcome]
                extra = f" [{_short_failure(run.first_failure)}]" if run.first_failure else ""
                print(f"baseline {state:<8} {_label(selection)}  ({run.summary}{extra}) {run.seconds:.1f} s", flush=True)
                if run.outcome in ("fail", "error", "timeout"):
                    print("\n".join("         | " + line for line in run.output.strip().splitlines()[-15:]), flush=True)
        finally:
            if args.keep:
                print(f"         baseline copy kept: {base}")
            else:
                shutil.rmtree(base, ignore_errors=True)

    for r in results:
        if r.result == "refused":
            continue
        m = r.mutant
        parts: list[str] = []
        r.details += notes[m.id]
        todo = [(s, t) for s, t in plans[m.id] if baseline[s].outcome == "pass"]
        for selection, _ in plans[m.id]:
            run = baseline[selection]
            if run.outcome == "fail":
                parts.append("baseline red")
                r.details.append(f"{_label(selection)}: baseline red ({run.summary})")
            elif run.outcome in ("error", "timeout"):
                parts.append("error")
                r.details.append(f"{_label(selection)}: baseline error ({run.summary})")
            elif run.outcome == "notrun":
                r.details.append(f"{_label(selection)}: {run.summary}")
        start = time.perf_counter()
        scratch = None
        try:
            if todo:
                scratch = scratch_copy(snap, "photo-pose-mutant-")
                plant(m, scratch)
            for selection, _ in todo:
                limit = args.timeout or 4 * baseline[selection].seconds + 120
                run = run_pytest(scratch, selection, limit)
                if run.outcome in ("fail", "timeout"):
                    parts.append("caught")
                    extra = f": {_short_failure(run.first_failure)}" if run.first_failure else ""
                    r.details.append(f"{_label(selection)}: {run.summary}{extra}")
                    break                      # caught: the other selections need not run
                if run.outcome == "pass":
                    parts.append("survived")
                    r.details.append(f"{_label(selection)}: {run.summary}")
                elif run.outcome == "notrun":
                    r.details.append(f"{_label(selection)}: {run.summary}")
                else:
                    parts.append("error")
                    r.details.append(f"{_label(selection)}: {run.summary}")
                    print("\n".join("         | " + line for line in run.output.strip().splitlines()[-15:]))
        except Refused as exc:
            parts.append("refused")
            r.details.append(str(exc))
        finally:
            if scratch is not None:
                if args.keep:
                    r.details.append(f"scratch kept: {scratch}")
                else:
                    shutil.rmtree(scratch, ignore_errors=True)
        r.seconds = time.perf_counter() - start
        r.result = "refused" if "refused" in parts else combine(parts)
        print(f"{r.result:<9} {m.id}  ({'; '.join(r.details) or 'nothing to run'}) {r.seconds:.1f} s", flush=True)

    if not args.keep:
        shutil.rmtree(snap, ignore_errors=True)
    print()
    rows = [[r.mutant.id, r.mutant.area, r.tiers, r.result, f"{r.seconds:.1f}"] for r in results]
    header = ["id", "area", "tier", "result", "seconds"]
    if args.markdown:
        rows = [row[:3] + [r.mutant.description] + row[3:] for row, r in zip(rows, results)]
        header = header[:3] + ["bug"] + header[3:]
    print_table(rows, header, args.markdown)
    caught = sum(r.result == "caught" for r in results)
    survived = sum(r.result == "survived" for r in results)
    other = len(results) - caught - survived
    kinds = {k: sum(r.result == k for r in results) for k in ("baseline red", "error", "refused")}
    why = ", ".join(f"{n} {k}" for k, n in kinds.items() if n)
    print(f"\n{caught} caught, {survived} survived, {other} not run" + (f" ({why})" if why else ""))
    if survived:
        return 1
    return 2 if any(kinds.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
