# SPDX-License-Identifier: GPL-3.0-or-later
"""The extension's command line: ``blender -b [scene.blend] -c photo_pose batch ...``.

Registered with ``bpy.utils.register_cli_command``; the same :func:`main` can be
called with an argv list where Blender runs as a Python module (``bpy``).
Exit status: 0 done, 2 bad input (one message naming the file, line, joint or
option on stderr), 130 cancelled (nothing written).

The parser and the options read into the camera and the bone map live in :mod:`batch_options`,
the claims on the outputs in :mod:`batch_claim`; ``PROG``, ``_parser`` and ``_camera`` stay
importable from here.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from typing import Callable, Sequence

import numpy as np

from .batch_claim import _Claim
from .batch_options import PROG, _camera, _mapped, _parser  # noqa: F401 - PROG re-exported
from .core.cli import parse_scale
from .core import outputs
from .core.errors import InputError, PhotoPoseError

def _identity(path: str) -> tuple:
    """What makes two paths the same file: the resolved path, and the inode when it exists."""
    try:
        info = os.stat(path)
        return ("inode", info.st_dev, info.st_ino)
    except OSError:
        return ("path", os.path.realpath(path))


def _regular(entry: os.DirEntry) -> bool:
    """A folder entry is a regular file (or a link to one); a looping link is not."""
    try:
        return entry.is_file()
    except OSError:
        return False


def _input_files(args: argparse.Namespace) -> dict[tuple, str]:
    """Every file the batch reads, by :func:`_identity`: the keypoint or photo file or the regular
    files directly in its folder, ``--photo``, ``--map`` and a ``--model`` file."""
    found: dict[tuple, str] = {}
    for option, value in (("--keypoints", args.keypoints), ("--photos", args.photos), ("--photo", args.photo),
                          ("--map", args.map), ("--model", args.model)):
        if not value or not os.path.exists(value):
            continue
        paths = [value]
        if os.path.isdir(value):
            with os.scandir(value) as entries:
                paths = [e.path for e in entries if _regular(e)]
        for path in paths:
            found.setdefault(_identity(path), f"{option} {path}")
    return found


def _outputs(args: argparse.Namespace) -> tuple[str | None, str | None, str | None]:
    """``--out``, ``--bvh``, ``--fbx`` checked (:func:`core.outputs.check`), none the same file as another or
    as any input: a batch never overwrites what it reads nor one of its own outputs."""
    named = [(option, outputs.check(value, option)) for option, value in
             (("--out", args.out), ("--bvh", args.bvh), ("--fbx", args.fbx))]
    inputs = _input_files(args)
    seen: dict[tuple, str] = {}
    for option, path in named:
        if path is None:
            continue
        key = _identity(path)
        if key in inputs:
            raise InputError(f"{option} {path}: is an input of this batch ({inputs[key]}); "
                             "an output must not replace what it reads")
        if key in seen:
            raise InputError(f"{option} {path}: is also {seen[key]}; each output needs its own file")
        seen[key] = f"{option} {path}"
    return named[0][1], named[1][1], named[2][1]


class Progress:
    """Progress lines ``stage done/total, rate, ETA`` at most every ``every`` seconds."""

    def __init__(self, quiet: bool = False, every: float = 0.5, stream=None):
        self.quiet, self.every, self.stream = quiet, every, stream or sys.stdout
        self.start = time.perf_counter()
        self.last = -np.inf
        self.stage = ""

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.perf_counter()
        if stage == "write":                 # the output files, not frames
            if not self.quiet and done:
                print(f"photo_pose: written {done}/{total} files (renamed into place together at the end)",
                      file=self.stream, flush=True)
            return
        if self.quiet or (stage == self.stage and done < total and now - self.last < self.every):
            return
        self.stage, self.last = stage, now
        rate = done / max(now - self.start, 1e-9)
        eta = (total - done) / rate if rate > 0 and done < total else 0.0
        print(f"photo_pose: {stage}: {done}/{total} frames, {rate:.0f} frames/s, ETA {eta:.1f} s",
              file=self.stream, flush=True)


#: the batch's option for each bake setting (its messages name them)
OPTION_NAMES = {"smooth": "--smooth", "frame_start": "--frame-start", "frame_step": "--step",
                "height_m": "--height", "continuity": "--continuity"}


def batch(args: argparse.Namespace, progress: Callable[[str, int, int], None]) -> dict:
    """Run the batch; ``progress`` may raise ``KeyboardInterrupt`` to cancel (nothing is written).
    The outputs are checked first and claimed for the whole run (:class:`_Claim`)."""
    start = time.perf_counter()
    paths = _outputs(args)
    with _Claim([path for path in paths if path is not None]):
        return _run(args, progress, start, *paths)


def _run(args: argparse.Namespace, progress: Callable[[str, int, int], None], start: float,
         out: str | None, bvh: str | None, fbx: str | None) -> dict:
    """The batch's work once its outputs are checked and claimed."""
    import bpy

    from .bridge import bake
    from .bridge import rig as rig_io
    from .core import jsonio, keypoints
    from .core import model as core_model
    from .core.keypoints import checks

    min_confidence = jsonio.confidence_threshold(args.min_confidence, "--min-confidence")
    image_size = None if args.image_size is None else checks.parse_image_size(args.image_size)
    bake.check_options(OPTION_NAMES, smooth=args.smooth, frame_start=args.frame_start, frame_step=args.step,
                       height_m=args.height, continuity=args.continuity)
    if args.fps is not None and not 1 <= args.fps <= 1000:
        raise InputError(f"--fps {args.fps}: must be between 1 and 1000")
    person = int(args.person) if args.person.isdigit() else args.person
    scene = bpy.context.scene
    rig = None
    model = None
    if args.rig is not None:
        rig = bpy.data.objects.get(args.rig)
        if rig is None or rig.name not in scene.objects:
            raise InputError(f"--rig {args.rig}: no such object in the scene")
        model = core_model.load_model(args.model or rig.get(rig_io.RIG_KEY) or "taylor_human")
    elif args.model is not None:
        model = core_model.load_model(args.model)
    if args.map is not None and rig is None:
        raise InputError("--map needs --rig ARMATURE: the armature the map drives")
    if args.photos is not None:
        from .bridge import detection
        if args.format != "auto":
            raise InputError(f"--format {args.format} names a keypoint file format: --photos detects the joints "
                             "itself (MediaPipe's layout)")
        from .core.detect.command import parse_box

        box = parse_box(args.box)
        fps = float(args.fps or scene.render.fps)
        if image_size is not None:
            raise InputError("--image-size is the keypoint files' size: --photos reads each photo's own")
        loaded, runs = detection.detect_files(args.photos, model or core_model.load_model("mediapipe_pose"), box,
                                              fps, min_confidence or None, not args.no_smooth_2d, progress)
        detected_note = f"detected: {len(loaded)} frames with a person, person detector run {runs}x"
        if args.photo is None and os.path.isdir(args.photos):  # the first photo: its size and EXIF lens
            from .core.detect.images import photos_in
            args.photo = photos_in(args.photos)[0]
    else:
        if args.box is not None:
            raise InputError("--box picks the person for the detector: use it with --photos")
        loaded = keypoints.load(args.keypoints, args.format, model=model, min_confidence=min_confidence or None,
                                person=person, on_error=args.on_error, image_size=image_size)
        detected_note = None
    model = loaded.model
    bone_map = None
    height = args.height
    map_warnings: list[str] = []
    if rig is not None and args.map is not None:
        bone_map, height, map_warnings = _mapped(rig, model, args.map)
    elif rig is not None and not rig_io.is_humanoid(rig):
        rig_io.check_rig(rig, model)
    progress("read", len(loaded), len(loaded))
    scale = parse_scale(args.scale, "--scale", ("min", "constant", "smoothed"))
    focal, principal, lens_note = _camera(args, loaded.image_size)
    settings = bake.SeriesSettings(model, loaded.frames, loaded.points, loaded.confidence, scale=scale,
                                   continuity=args.continuity, smooth=args.smooth,
                                   root_motion=not args.no_root_motion, ground=args.ground,
                                   frame_start=args.frame_start, frame_step=args.step, height_m=height,
                                   rig_name="PhotoPoseRig", bone_map=bone_map, focal=focal,
                                   principal=principal, lengths=args.lengths)
    settings.check(OPTION_NAMES)          # the last scene frame within Blender's range
    lengths_note = bake.lengths_model(settings)[1]
    # Everything is solved before the scene changes and files are written.
    result, baked = bake.solve_and_bake(bpy.context, settings, progress, rig=rig)
    rig, keys, frames = baked.rig, baked.keys, baked.frames
    rig_warnings = [f"rig '{rig.name}': {w}" for w in baked.warnings]  # non-uniform scale, fighting constraints
    if args.fps is not None:
        scene.render.fps = args.fps
    scene.frame_start, scene.frame_end = int(frames[0]), int(frames[-1])
    scene.frame_set(int(frames[0]))
    progress("write", 0, 1)                    # a last chance to cancel before the files
    written = _write_together(bpy.context, rig, ((out, "BLEND"), (bvh, "BVH"), (fbx, "FBX")),
                              int(frames[0]), int(frames[-1]), progress)
    return {"frames": len(result.frames), "keys": keys, "rig": rig.name, "model": model.name,
            "inferred_frames": int(result.inferred.any(-1).sum()),
            "inferred_joints": int(result.inferred.sum()),
            "flagged_frames": len(result.flagged_frames()),
            "uncertain_frames": len({f.frame for f in result.flags if f.kind == "uncertain"}),
            "skipped": [str(f) for f in result.skipped],
            "warnings": list(loaded.warnings) + map_warnings + rig_warnings, "seconds": time.perf_counter() - start, "written": written,
            "format": loaded.format, "at_rest": _at_rest(rig, model, bone_map),
            "camera": lens_note, "lengths": lengths_note, "detected": detected_note}


def _write_together(context, rig, targets, first: int, last: int, progress) -> list[str]:
    """Write every output to a temporary file beside its target and, only when all were written,
    rename them into place together.  On any failure
    or cancel every earlier file is byte-identical and no temporary file is left.  ``progress``
    is told after each file (it may raise ``KeyboardInterrupt`` to cancel)."""
    import bpy

    from .bridge import export

    wanted = [(path, kind) for path, kind in targets if path is not None]
    temps: list[tuple[str, str]] = []
    try:
        for n, (path, kind) in enumerate(wanted):
            temp = outputs.temporary(path)
            temps.append((temp, path))
            if kind == "BLEND":
                # a copy: the session keeps its own file name; Blender writes TEMP@ and renames it
                try:
                    bpy.ops.wm.save_as_mainfile(filepath=temp, check_existing=False, copy=True)
                except RuntimeError as exc:          # a full disk, a vanished folder
                    raise InputError(str(export.failure(exc, f"--out {path}: Blender could not save"))
                                     .replace(temp, path)) from None
                if not os.path.isfile(temp):
                    raise InputError(f"--out {path}: Blender did not write the file")
            else:
                export.export_as(context, rig, temp, path, kind, first, last)
            progress("write", n + 1, len(wanted))
        # (a signal now only sets _StopOnSignal's flag, which is no longer looked at: the renames
        # are never interrupted, and the run has finished)
        for temp, path in temps:
            os.replace(temp, path)
        temps = []
    finally:
        for temp, _ in temps:
            for leftover in (temp, temp + "@"):
                try:
                    os.remove(leftover)
                except FileNotFoundError:
                    pass
    return [path for path, _ in wanted]


def _restorable(handler):
    """A handler Python can put back.  A handler Blender installed in C shows as None and cannot
    be put back from Python; the default takes its place (the batch is the command's last step)."""
    return signal.SIG_DFL if handler is None else handler


class Cancelled(KeyboardInterrupt):
    """The batch was asked to stop by a signal (``signum``)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class _StopOnSignal:
    """While the batch runs: SIGINT and SIGTERM only set a flag, and the batch stops at its next
    step (a progress report, between two output files) with :class:`Cancelled` -- never inside
    Blender's own savers, where an exception would be printed as a traceback."""

    SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM") if hasattr(signal, n))

    def __init__(self, progress):
        self.progress, self.signum, self.saved = progress, None, {}

    def _caught(self, signum, frame) -> None:
        self.signum = signum

    def __enter__(self):
        for sig in self.SIGNALS:
            try:
                self.saved[sig] = signal.signal(sig, self._caught)
            except ValueError:               # not the main thread (Blender as a module in a thread)
                break
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, _restorable(handler))

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self.signum is not None:
            raise Cancelled(self.signum)
        self.progress(stage, done, total)
        if self.signum is not None:
            raise Cancelled(self.signum)


def _at_rest(rig, model, bone_map) -> str:
    """What the keyed rig keeps at rest for want of keypoints (``rig 'X' keeps at rest: ...``)."""
    from .bridge import bonemap as bonemap_io

    driving = bone_map if bone_map is not None else bonemap_io.driving_map(None, rig, model)
    note = bonemap_io.resting(model, driving) if driving is not None else ""
    return f"rig '{rig.name}' keeps {note}" if note else ""


def main(argv: Sequence[str] | None = None, progress: Callable[[str, int, int], None] | None = None) -> int:
    """``photo_pose`` command: returns the exit status (never raises on bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser()
    try:
        if not argv or argv[0] in ("-h", "--help"):
            parser.print_help()
            return 0
        if argv[0] == "batch" and any(a in ("-h", "--help") for a in argv[1:]):
            parser.parse_args(["batch", "--help"])  # prints the batch help, then exits
        args = parser.parse_args(argv)
        # every output is checked for NaN; numpy's RuntimeWarnings would only print beside the message
        with _StopOnSignal(progress or Progress(args.quiet)) as steps, np.errstate(all="ignore"):
            report = batch(args, steps)
    except SystemExit as done:  # --help
        return int(done.code or 0)
    except Cancelled as stop:
        name = "SIGTERM" if stop.signum == getattr(signal, "SIGTERM", None) else "SIGINT"
        print(f"photo_pose: cancelled ({name}); nothing was written", file=sys.stderr)
        return 143 if name == "SIGTERM" else 130
    except KeyboardInterrupt:
        print("photo_pose: cancelled; nothing was written", file=sys.stderr)
        return 130
    except PhotoPoseError as exc:
        print(f"photo_pose: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"photo_pose: error: {getattr(exc, 'filename', '') or 'file'}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    for line in report["warnings"][:20]:
        print(f"photo_pose: warning: {line}", file=sys.stderr)
    for line in report["skipped"]:
        print(f"photo_pose: skipped {line}", file=sys.stderr)
    print(f"photo_pose: done: {report['frames']} frames ({report['format']}, model {report['model']}) keyed on "
          f"'{report['rig']}' ({report['keys']} keys); {report['inferred_joints']} joints inferred in "
          f"{report['inferred_frames']} frames; {report['flagged_frames']} frames flagged "
          f"({report['uncertain_frames']} with near ends to check); "
          f"{len(report['skipped'])} skipped; {report['seconds']:.2f} s")
    if report["detected"]:
        print(f"photo_pose: {report['detected']}")
    print(f"photo_pose: {report['camera']}")
    print(f"photo_pose: {report['lengths']}")
    for path in report["written"]:
        print(f"photo_pose: wrote {path}")
    if report["at_rest"]:
        print(f"photo_pose: {report['at_rest']}")
    return 0


def cli_command(argv: Sequence[str]) -> int:
    """The function registered with ``bpy.utils.register_cli_command``."""
    return main(list(argv))
