"""``python3 -m core detect``: photos (PNG files or folders of them) -> a MediaPipe JSON keypoint file."""

from __future__ import annotations

import argparse
import os
import sys
import time

from .. import jsonio
from ..errors import InputError
from ..keypoints import files
from . import images, keypoints, tracking
from .blazepose import detect


def parse_box(text: str | None, option: str = "--box") -> tuple[float, float, float, float] | None:
    """``X0,Y0,X1,Y1`` in pixels (top-left origin) -> a box, or an InputError naming the option."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(abs(v) < 1e7 for v in values) or values[2] <= values[0] or values[3] <= values[1]:
        raise InputError(f"{option} {text!r}: give X0,Y0,X1,Y1 in pixels with X1 > X0 and Y1 > Y0")
    return values[0], values[1], values[2], values[3]


def inputs(paths: list[str]) -> list[str]:
    """The photos named: files as given, folders as their PNG files in name order."""
    out: list[str] = []
    for path in paths:
        if os.path.isdir(path):
            found = [p for p in images.photos_in(path) if p.lower().endswith(".png")]
            if not found:
                raise InputError(f"{path}: no PNG photos in it")
            out.extend(found)
        elif os.path.isfile(path):
            out.append(path)
        else:
            raise InputError(f"{path}: no such file or folder")
    return out


def run(args: argparse.Namespace) -> dict:
    photos = inputs(args.inputs)
    out = os.path.abspath(args.out)
    if any(os.path.abspath(p) == out for p in photos):
        raise InputError(f"--out {args.out}: that is one of the photos; choose another file")
    if os.path.isdir(out):
        raise InputError(f"--out {args.out}: is a folder; name a .json file")
    if not os.path.isdir(os.path.dirname(out)):
        raise InputError(f"--out {args.out}: its folder does not exist")
    box = parse_box(args.box)
    if not args.each:
        sizes = {images.read_png_size(p) for p in photos}
        if len(sizes) > 1:
            raise InputError(f"the photos have {len(sizes)} different sizes ({', '.join(f'{w}x{h}' for w, h in sorted(sizes))}): "
                             "one person is tracked through photos of one size; use --each for unrelated photos")
    numbers, _ = files.frame_numbers(photos)       # the keypoint importers' numbering: names' trailing numbers
    if len(set(numbers)) != len(numbers):
        numbers = list(range(len(photos)))
    tracker = None if args.each else tracking.Tracker(box, fps=args.fps)
    entries, poses, started = [], [], time.perf_counter()
    for k, path in enumerate(photos):
        image = images.read_png(path)
        pose = detect(image, box, path) if tracker is None else tracker.step(image, path)
        poses.append(pose)
        entries.append((numbers[k], path, (image.shape[1], image.shape[0])))
        if not args.quiet:
            print(f"{path}: {'person' if pose else 'nobody'}", file=sys.stderr)
    if args.smooth and tracker is not None:
        poses = tracking.smooth(poses, args.fps)
    doc = keypoints.document([keypoints.frame_entry(n, p, s, pose) for (n, p, s), pose in zip(entries, poses)])
    temporary = out + ".part"
    try:
        with open(temporary, "w", encoding="utf-8") as handle:
            handle.write(jsonio.dumps(doc))
        os.replace(temporary, out)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    sizes = {size for _, _, size in entries}
    if len(sizes) > 1:
        print(f"warning: the photos have {len(sizes)} different sizes; the keypoint importers read one image "
              "size per series, so import the frames of one size at a time (or with on_error=skip)",
              file=sys.stderr)
    found = sum(p is not None for p in poses)
    return {"out": out, "photos": len(photos), "found": found, "nobody": len(photos) - found,
            "detector_runs": len(photos) if tracker is None else tracker.detections,
            "seconds": round(time.perf_counter() - started, 3)}


def add_parser(sub) -> None:
    det = sub.add_parser("detect", help="find a person's joints in photos (BlazePose in numpy); write "
                                        "MediaPipe JSON keypoints")
    det.add_argument("inputs", nargs="+", metavar="PHOTO|DIR",
                     help="PNG photos, or folders of them (a series, in name order); JPEG and movies "
                          "are read by the Blender batch command (--photos)")
    det.add_argument("--out", required=True, metavar="KEYPOINTS.json",
                     help="the keypoint file to write (MediaPipe JSON, read by every importer)")
    det.add_argument("--box", default=None, metavar="X0,Y0,X1,Y1",
                     help="look for the person inside this box (pixels, top-left origin)")
    det.add_argument("--each", action="store_true",
                     help="detect in every photo on its own (unrelated photos) instead of tracking one "
                          "person through the series")
    det.add_argument("--smooth", action="store_true", help="smooth the tracked 2D joints over time")
    det.add_argument("--fps", type=float, default=30.0, help="frame rate of the series (tracking filters)")
    det.add_argument("--quiet", action="store_true", help="no line per photo on stderr")
    det.set_defaults(run=run)
