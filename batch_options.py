# SPDX-License-Identifier: GPL-3.0-or-later
"""The batch command's arguments: the parser of ``blender -b [scene.blend] -c photo_pose batch ...``
and the options read into what the series is solved with -- the camera from ``--focal``, ``--lens``
and ``--photo`` (its size read by Blender, its EXIF lens), the bone map from ``--map FILE|auto``.

Imports the core and, inside functions, bpy and :mod:`bridge.bonemap`; never :mod:`cli` (which
re-exports these names)."""

from __future__ import annotations

import argparse
import os

import numpy as np

from .core.cli import Parser
from .core.errors import InputError

PROG = "blender -b [scene.blend] -c photo_pose"


def _parser() -> argparse.ArgumentParser:
    parser = Parser(prog=PROG, description="Photo Pose from the command line.")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    batch = sub.add_parser("batch", help="keypoints of a photo series -> a keyed rig",
                           description="Turn a series of 2D keypoints (OpenPose, COCO, MediaPipe, CSV) into a "
                           "keyed rig: near ends chosen jointly over the frames, bulk keyframes, then save "
                           "and export.  Nothing is written until every frame is solved.")
    source = batch.add_mutually_exclusive_group(required=True)
    source.add_argument("--keypoints", metavar="DIR|FILE",
                        help="a keypoint file or a folder of them (OpenPose writes one JSON per frame)")
    source.add_argument("--photos", metavar="DIR|MOVIE",
                        help="a folder of photos (name order) or a movie: the built-in detector (BlazePose, "
                        "offline) tracks one person through them; keypoints in MediaPipe's layout")
    batch.add_argument("--box", default=None, metavar="X0,Y0,X1,Y1",
                       help="with --photos: the person to detect is inside this box (pixels, top-left origin)")
    batch.add_argument("--no-smooth-2d", action="store_true",
                       help="with --photos: keep the detected 2D joints unsmoothed over time")
    batch.add_argument("--format", default="auto", choices=["auto", "openpose", "coco", "mediapipe", "csv"],
                       help="keypoint format (default: detected from the files)")
    batch.add_argument("--model", default=None,
                       help="skeleton preset or model JSON (default: the format's own, e.g. body25 for "
                       "OpenPose BODY_25; taylor_human gives the paper's 11-bone figure)")
    batch.add_argument("--rig", default=None, metavar="ARMATURE",
                       help="an armature in the scene to key: a Photo Pose rig, or any rig with --map "
                       "(default: generate one)")
    batch.add_argument("--map", default=None, metavar="FILE|auto",
                       help="bone map preset (JSON, saved from the panel) for --rig, or 'auto' to detect it "
                       "from the bone names (parts it cannot map are warned about and left at rest, as long "
                       "as the limbs map); the reconstruction keeps the model's human proportions, the "
                       "rig is posed by direction and its size read from its bones")
    batch.add_argument("--height", type=float, default=1.75, help="real height of a generated rig, metres")
    camera = batch.add_mutually_exclusive_group()
    camera.add_argument("--lens", default=None, metavar="MM[:SENSOR_MM]",
                        help="the camera's lens: a 35 mm-equivalent focal length (a phone's main camera: "
                        "about 26), or focal length and sensor width in mm; needs the image size (from "
                        "the keypoint files or --photo)")
    camera.add_argument("--focal", type=float, default=None, metavar="PX",
                        help="the camera's focal length in pixels")
    batch.add_argument("--photo", default=None, metavar="IMAGE",
                       help="a photo of the series (the first): its size gives the principal point and, "
                       "without --lens/--focal, its EXIF the lens; no lens at all: scaled orthography")
    batch.add_argument("--lengths", default="estimated", choices=["estimated", "preset"],
                       help="relative lengths to solve with: the subject's estimated from the series "
                       "(default; the preset's where the estimate is weak) or the preset's human proportions")
    batch.add_argument("--fps", type=int, default=None, help="scene frame rate (default: keep the scene's)")
    batch.add_argument("--frame-start", type=int, default=1, help="scene frame of the first keypoint frame")
    batch.add_argument("--step", type=int, default=1, help="scene frames per keypoint frame")
    batch.add_argument("--scale", default="min",
                       help="per-frame s: min (default), constant, smoothed, height:PIXELS or a number")
    batch.add_argument("--continuity", type=float, default=1.0,
                       help="weight linking near ends of neighbouring frames (0: frames alone)")
    batch.add_argument("--smooth", type=float, default=0.0, help="Gaussian smoothing over time, in frames")
    batch.add_argument("--min-confidence", type=float, default=0.1,
                       help="points less confident than this are missing and inferred (default 0.1)")
    batch.add_argument("--image-size", default=None, metavar="WIDTHxHEIGHT",
                       help="the photos' size in pixels, for keypoint files without one (MediaPipe's "
                       "normalised landmarks)")
    batch.add_argument("--person", default="largest",
                       help="several people per frame: largest (default), confident, or an index")
    batch.add_argument("--on-error", default="stop", choices=["stop", "skip"],
                       help="a malformed keypoint file stops the batch (default) or is skipped")
    batch.add_argument("--no-root-motion", action="store_true", help="keep the root in place")
    batch.add_argument("--ground", action="store_true", help="keep the rig's lowest bone (a foot, a toe) on z = 0")
    batch.add_argument("--out", required=True, metavar="OUT.blend", help="save the scene here")
    batch.add_argument("--bvh", default=None, metavar="OUT.bvh", help="also export BVH (Blender's exporter)")
    batch.add_argument("--fbx", default=None, metavar="OUT.fbx", help="also export FBX (Blender's exporter)")
    batch.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def _camera(args: argparse.Namespace, keypoint_size: tuple[int, int] | None
            ) -> tuple[float | None, tuple[float, float] | None, str]:
    """``(focal px or None, principal point or None, what to say)`` from ``--focal``, ``--lens`` and
    ``--photo`` (its size and, without the other two, its EXIF)."""
    from .core.camera import lens as core_lens

    size = keypoint_size
    photo_lens = core_lens.ORTHOGRAPHIC
    if args.photo is not None:
        size = _image_size(args.photo)
        if args.lens is None and args.focal is None:
            photo_lens = core_lens.read_photo_lens(args.photo, *size)
    principal = (size[0] / 2.0, size[1] / 2.0) if size is not None else None
    if args.focal is not None:
        if not (np.isfinite(args.focal) and 1.0 <= args.focal <= 1e6):
            raise InputError(f"--focal {args.focal}: must be a focal length in pixels from 1 to 1000000")
        return float(args.focal), principal, f"camera: focal length {args.focal:g} px (--focal)"
    try:
        chosen = core_lens.parse_lens(args.lens) if args.lens is not None else photo_lens
    except InputError as exc:
        raise InputError(f"--lens {args.lens}: {exc}") from None
    if not chosen.known:
        where = f" ({os.path.basename(args.photo)} has no focal length in its EXIF)" if args.photo else ""
        return None, None, (f"camera: no lens given{where}: scaled orthography; pass --lens MM (35 mm "
                            "equivalent) or --focal PX for a phone's perspective")
    if size is None:
        raise InputError(f"--lens {args.lens}: the image size is needed to turn millimetres into pixels and "
                         "the keypoint files do not give it: pass --photo IMAGE (or --focal PX)")
    focal = chosen.focal_px(*size)
    return focal, principal, f"camera: {chosen.describe()}: focal length {focal:.0f} px on {size[0]} x {size[1]}"


def _image_size(path: str) -> tuple[int, int]:
    """The size of the image at ``path``, read by Blender (the image is not kept)."""
    import bpy

    if not os.path.isfile(path):
        raise InputError(f"--photo {path}: no such file")
    try:
        image = bpy.data.images.load(os.path.abspath(path), check_existing=False)
    except RuntimeError as exc:
        raise InputError(f"--photo {path}: Blender cannot read it as an image ({exc})") from None
    try:
        width, height = (int(v) for v in image.size)
    finally:
        bpy.data.images.remove(image)
    if width <= 0 or height <= 0:
        raise InputError(f"--photo {path}: Blender cannot read its pixels")
    return width, height


def _mapped(rig, model, source: str):
    """``(bone map, the rig's height for the model, warnings)`` for ``--map FILE|auto``.  Auto
    goes on when the limbs map, warning about the parts it could not map."""
    from .bridge import bonemap as bonemap_io
    from .core.rigging import bonemap

    if rig.type != "ARMATURE":
        raise InputError(f"--rig {rig.name}: not an armature")
    warnings = []
    if source == "auto":
        found = bonemap_io.detect(rig, model)
        if not found.limbs_mapped(model):
            raise InputError(f"--map auto: {found.message()}; the limbs must map: save a map from the panel "
                             f"and pass --map FILE")
        if found.unmapped:
            warnings.append(f"--map auto on '{rig.name}': no bone found for {', '.join(found.unmapped)}; "
                            f"those bones stay at rest")
        bone_map = found.map
    else:
        bone_map = bonemap.load(source, model)
    bone_map.check_bones([b.name for b in rig.data.bones], rig.name)
    return bone_map, bonemap_io.rig_height(rig, model, bone_map), warnings
