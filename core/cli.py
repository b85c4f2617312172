"""``python3 -m core``: the core's command line.

Subcommands: ``reconstruct``, ``models``, ``keypoints``, ``detect`` (the benchmarks are ``python3 -m bench``,
outside the extension).
Bad input prints one message naming the problem on stderr and exits with
status 2, printing nothing on stdout.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, Sequence

import numpy as np

from . import jsonio
from .errors import InputError, PhotoPoseError
from .keypoints import checks
from .model import load_model, preset_names
from .solve.reconstruct import parse_points, reconstruct

EXIT_BAD_INPUT = 2


class UsageError(InputError):
    """A command line that argparse refuses; ``str()`` is ``"PROG: message"``."""

    def __init__(self, prog: str, detail: str, usage: str):
        super().__init__(f"{prog}: {detail}")
        self.prog, self.detail, self.usage = prog, detail, usage


class Parser(argparse.ArgumentParser):
    """argparse that raises :class:`UsageError` instead of exiting (Blender must not exit on a typo).
    The command lines here, ``python3 -m bench`` and the batch command all use it."""

    def error(self, message: str):
        raise UsageError(self.prog, message, self.format_usage())


def print_usage_error(exc: UsageError) -> int:
    """What argparse itself prints for a refused command line; returns the exit status (2)."""
    sys.stderr.write(exc.usage)
    sys.stderr.write(f"{exc.prog}: error: {exc.detail}\n")
    return EXIT_BAD_INPUT


def parse_scale(text: str, option: str, words: tuple[str, ...] = ("min",), parallel: bool = False) -> Any:
    """A scale given on a command line: one of ``words``, ``height:PIXELS``, ``parallel:SEGMENT``
    (when ``parallel``) or a number, as :func:`core.solve.reconstruct.reconstruct` and
    :func:`core.series.sequence.steps` take it."""
    if text in words:
        return text
    if text.startswith("height:"):
        try:
            return ("height", float(text.split(":", 1)[1]))
        except ValueError:
            raise InputError(f"{option} {text}: height:PIXELS needs a number") from None
    if parallel and text.startswith("parallel:"):
        return ("parallel", text.split(":", 1)[1])
    try:
        return float(text)
    except ValueError:
        forms = ", ".join(words + ("height:PIXELS",) + (("parallel:SEGMENT",) if parallel else ()))
        raise InputError(f"{option} {text!r}: use {forms} or a number") from None


def _reconstruct(args: argparse.Namespace) -> dict[str, Any]:
    doc = jsonio.load(args.input)
    where = args.input
    if not isinstance(doc, dict):
        raise InputError(f"{where}: expected an object with 'model' and 'points'")
    unknown = sorted(set(doc) - {"model", "points", "near", "aspect", "image_size", "principal", "focal"})
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}")
    if "model" not in doc or not isinstance(doc["model"], str):
        raise InputError(f"{where}: 'model' must name a preset ({', '.join(preset_names())}) or a model file")
    if "points" not in doc:
        raise InputError(f"{where}: no 'points'")
    model = load_model(doc["model"])
    threshold = jsonio.confidence_threshold(args.min_confidence, "--min-confidence")
    points = parse_points(model, doc["points"], f"{where}: points", threshold)
    if np.isnan(points).all():
        raise InputError(f"{where}: no joint has a position")
    near_mode = args.near or ("given" if "near" in doc else "auto")
    if near_mode == "given":
        if "near" not in doc:
            raise InputError(f"{where}: --near given but the file has no 'near'")
        if not isinstance(doc["near"], dict):
            raise InputError(f"{where}: 'near' must map segment names to the nearer joint")
        near: Any = doc["near"]
    else:
        near = "auto"
    aspect = jsonio.finite_number(doc.get("aspect", 1.0), f"{where}: 'aspect'")
    focal = args.focal if args.focal is not None else doc.get("focal")
    if focal is not None:
        focal = jsonio.finite_number(focal, f"{where}: focal")
    principal = doc.get("principal")
    if principal is None and "image_size" in doc:
        size = doc["image_size"]
        if not isinstance(size, list) or len(size) != 2:
            raise InputError(f"{where}: 'image_size' must be [width, height]")
        width, height = checks.image_size(size[0], size[1], f"{where}: 'image_size'")
        principal = [width / 2, height / 2]
    result = reconstruct(model, points, s=parse_scale(args.s, "--s", parallel=True), near=near, aspect=aspect, clamp=args.clamp,
                         focal=focal, principal=principal)
    out = result.frame(0)
    if args.alternatives:
        out["alternatives"] = _alternatives(model, result, points, aspect, args.alternatives)
    return out


#: The most near-end combinations ``--alternatives`` lists.
MAX_ALTERNATIVES = 1000


def _alternatives(model: Any, result: Any, points: np.ndarray, aspect: float, top: int) -> list[dict[str, Any]]:
    """The ``top`` most plausible near-end combinations of the (completed) frame, with the prior's
    penalty and probability; with a focal length, ranked in the orthographic approximation."""
    from .rank import ranking
    from .solve import solver

    if not 1 <= top <= MAX_ALTERNATIVES:
        raise InputError(f"--alternatives must be a whole number from 1 to {MAX_ALTERNATIVES}, got {top}")
    if result.focal is None:
        s = result.s[:1]
        plane = solver.image_plane(model, solver.reproject(model, result.joints[:1], s, aspect), aspect)
    else:
        plane = solver.image_plane(model, points[None], aspect)
        s = solver.s_min(model, plane)[0]
    ranked = ranking.rank(model, plane[0], float(s[0]), top=top)
    log_z = float(ranking.log_partition(model, plane, s)[0])
    return [{"near": solver.near_to_dict(model, row), "penalty": round(float(score), 6),
             "probability": round(float(np.exp(-score - log_z)), 6)}
            for row, score in zip(ranked.near, ranked.scores)]


def _models(_: argparse.Namespace) -> str:
    lines = [f"{'model':16s} {'joints':>6s} {'segments':>8s}  source"]
    for name in preset_names():
        m = load_model(name)
        lines.append(f"{name:16s} {len(m.joints):6d} {len(m.segments):8d}  {m.source[:90]}")
    return "\n".join(lines)


def _person(text: str) -> Any:
    """``--person``: an index or a selection mode."""
    return int(text) if text.strip().isdigit() else text


def _keypoints(args: argparse.Namespace) -> dict[str, Any]:
    """A JSON summary of a keypoint series (``core.keypoints.load``)."""
    from . import keypoints

    series = keypoints.load(args.path, format=args.format, model=args.model,
                            min_confidence=jsonio.confidence_threshold(args.min_confidence, "--min-confidence"),
                            person=_person(args.person), on_error=args.on_error,
                            image_size=None if args.image_size is None else checks.parse_image_size(args.image_size))
    seen = ~np.isnan(series.points[..., 0])
    return {"format": series.format, "model": series.model.name, "frames": len(series),
            "first_frame": int(series.frames[0]), "last_frame": int(series.frames[-1]),
            "image_size": list(series.image_size) if series.image_size else None,
            "points": int(seen.sum()), "missing_points": int((~seen).sum()),
            "joints_seen": {j: int(seen[:, k].sum()) for k, j in enumerate(series.model.observed)},
            "warnings": list(series.warnings)}


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="python3 -m core", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    rec = sub.add_parser("reconstruct", help="reconstruct one frame of keypoints from a JSON file")
    rec.add_argument("input", help='JSON: {"model": ..., "points": {"joint": [u, v] or null}, "near": {...}}')
    rec.add_argument("--s", default="min", help="min (default), a number, height:<pixels> or parallel:<segment>")
    rec.add_argument("--near", choices=("auto", "given"), default=None,
                     help="auto: most plausible by the prior; given: the file's 'near' "
                          "(default: given when the file has 'near', else auto)")
    rec.add_argument("--focal", type=float, default=None, help="focal length in pixels: exact perspective solver")
    rec.add_argument("--clamp", action="store_true", help="raise s below s_min to s_min instead of failing")
    rec.add_argument("--min-confidence", type=float, default=None,
                     help="points given as [u, v, confidence] below this count as missing (inferred)")
    rec.add_argument("--alternatives", type=int, default=0, metavar="N",
                     help="also list the N most plausible near-end combinations with penalty and probability")
    rec.set_defaults(run=_reconstruct)
    sub.add_parser("models", help="list the bundled models").set_defaults(run=_models)
    kp = sub.add_parser("keypoints", help="load a keypoint series (OpenPose, COCO, MediaPipe, CSV); "
                                          "print a JSON summary")
    kp.add_argument("path", help="a keypoint file or a directory of them")
    kp.add_argument("--format", default="auto", choices=("auto", "openpose", "coco", "mediapipe", "csv"))
    kp.add_argument("--model", default=None, help="preset name or model file (default: the format's own)")
    kp.add_argument("--min-confidence", type=float, default=None, help="points below it count as missing")
    kp.add_argument("--person", default="largest", help="largest (default), confident, or a person index")
    kp.add_argument("--image-size", default=None, metavar="WIDTHxHEIGHT",
                    help="the photos' size in pixels, for files without one (MediaPipe's normalised landmarks)")
    kp.add_argument("--on-error", choices=("stop", "skip"), default="stop",
                    help="stop at the first bad file (default) or skip it with a warning")
    kp.set_defaults(run=_keypoints)
    from .detect import command as detect_command
    detect_command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        with np.errstate(all="ignore"):      # the outputs are checked; no RuntimeWarning beside the message
            out = args.run(args)
    except UsageError as exc:
        return print_usage_error(exc)
    except PhotoPoseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if isinstance(out, int):
        return out
    if isinstance(out, dict):
        print(jsonio.dumps(out))
    elif out:
        print(out)
    return 0
