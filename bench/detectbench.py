"""The built-in joint detector's cost: one photo, a 1,000-frame movie with tracking, memory.

Run::

    python3 -m bench detect [--photos samples/walk] [--frames 1000] [--repeat 10]

Protocol: the networks are loaded once (load time printed apart). *One photo*: the full pipeline
(person detection, region, landmarks) on each photo of ``--photos`` (PNG, decoded beforehand) and
on the test venv's real photos when present (matplotlib's Grace Hopper, scikit-image's astronaut
and cameraman), ``--repeat`` times; the median and the 90th percentile in ms, and the split between
detector, landmark model and crops. *Movie*: ``--frames`` frames cycled from the photos, tracked as
MediaPipe's video mode does (the detector on the first frame, every later frame cropped from the
previous landmarks), then smoothed; wall time and frames per second. *Memory*: the process's peak
resident size (``ru_maxrss``) after all of it, and the networks' float32 weights.
Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from typing import Sequence

import numpy as np

from core.detect import blazepose, crop, images, tracking


def _real_photos() -> list[tuple[str, np.ndarray]]:
    out = []
    try:
        import matplotlib
        out.append(os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", "grace_hopper.jpg"))
        import skimage
        out += [os.path.join(os.path.dirname(skimage.__file__), "data", n) for n in ("astronaut.png", "camera.png")]
    except ImportError:
        pass
    photos = []
    for path in out:
        try:
            from PIL import Image
            photos.append((os.path.basename(path), np.asarray(Image.open(path).convert("RGB"))))
        except (ImportError, OSError):
            continue
    return photos


def _timed(function, *args):
    start = time.perf_counter()
    value = function(*args)
    return value, (time.perf_counter() - start) * 1000.0


def run(folder: str, frames: int, repeat: int) -> str:
    start = time.perf_counter()
    nets = blazepose.networks()
    load_ms = (time.perf_counter() - start) * 1000.0
    paths = [p for p in images.photos_in(folder) if p.lower().endswith(".png")]
    photos = [(os.path.basename(p), images.read_png(p)) for p in paths] + _real_photos()
    blazepose.detect(photos[0][1], nets=nets)  # warm up
    total, parts = [], {"detector": [], "landmarks": [], "crops": []}
    for _ in range(repeat):
        for _, image in photos:
            _, ms = _timed(blazepose.detect, image, None, "the photo", nets)
            total.append(ms)
    image = photos[0][1]
    for _ in range(repeat):
        people, ms = _timed(blazepose.detect_people, image, None, nets)
        parts["detector"].append(ms)
        area = blazepose.region(people[0].keypoints[0], people[0].keypoints[1])
        _, ms = _timed(blazepose.landmarks, image, area, nets)
        parts["landmarks"].append(ms)
        grown, _ = crop.letterbox(blazepose.Rect(image.shape[1] / 2, image.shape[0] / 2, image.shape[1],
                                                 image.shape[0]), (224, 224))
        _, a = _timed(crop.warp, image, grown, (224, 224), False)
        _, b = _timed(crop.warp, image, area, (256, 256), True)
        parts["crops"].append(a + b)
    cycle = [image for _, image in photos[:len(paths)]] or [image]
    movie = (cycle[k % len(cycle)] for k in range(frames))
    tracker = tracking.Tracker(nets=nets)
    started = time.perf_counter()
    poses = [tracker.step(frame) for frame in movie]
    tracked = time.perf_counter() - started
    started = time.perf_counter()
    tracking.smooth(poses, 30.0)
    smoothed = time.perf_counter() - started
    weights = sum(4 * c.size for g in (nets.detector, nets.landmarks) for c in _constants(g))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    sizes = sorted({f"{im.shape[1]}x{im.shape[0]}" for _, im in photos})
    lines = [
        f"detector: BlazePose full in numpy {np.__version__}, {os.cpu_count()} CPUs; networks loaded in {load_ms:.0f} ms",
        f"one photo ({len(photos)} photos: {', '.join(sizes)}; x{repeat}): median {np.median(total):.1f} ms, "
        f"90th percentile {np.percentile(total, 90):.1f} ms (target <= 150 ms)",
        f"  split on {photos[0][0]}: detector {np.median(parts['detector']):.1f} ms (incl. its crop), landmarks "
        f"{np.median(parts['landmarks']):.1f} ms (incl. its crop), the two crops {np.median(parts['crops']):.1f} ms",
        f"movie: {frames} frames tracked in {tracked:.1f} s ({frames / tracked:.1f} frames/s; detector run "
        f"{tracker.detections}x, {sum(p is not None for p in poses)} frames with a person) + smoothing "
        f"{smoothed * 1000:.0f} ms (target <= 60 s)",
        f"memory: peak resident {peak:.0f} MB; network weights {weights / 1e6:.1f} MB as float32",
    ]
    return "\n".join(lines)


def _constants(graph) -> list[np.ndarray]:
    found = {}
    for step in graph.steps:
        for cell in (step.__closure__ or ()):
            value = cell.cell_contents
            if isinstance(value, np.ndarray) and value.dtype == np.float32:
                found[id(value)] = value
    return list(found.values())


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m bench detect", description=__doc__.splitlines()[0])
    parser.add_argument("--photos", default=os.path.join(os.path.dirname(__file__), os.pardir, "samples", "walk"),
                        help="a folder of PNG photos (default: samples/walk)")
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args(argv)
    print(run(args.photos, args.frames, args.repeat))
    return 0


if __name__ == "__main__":
    sys.exit(main())
