"""``python3 -m bench``: the benchmarks and evaluations (print; never assert).

Sub-commands: ``perf`` (was ``python3 -m core bench``), ``table1``, and those of :data:`PASSTHROUGH`
(``nearends``, ``seriesbench``, ``priorbench``, ``train-prior``, ``fit-presets``, ``tune-proportions``,
``phone``, ``detect``), whose options their own modules parse.
Bad input prints one message on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from core.cli import EXIT_BAD_INPUT, Parser, UsageError, print_usage_error
from core.errors import PhotoPoseError


def _table1(args: argparse.Namespace) -> str:
    from .simulate import __doc__ as protocol, format_table, table1

    ortho = table1(args.trials, args.seed)
    persp = table1(args.trials, args.seed, perspective_solver=True)
    head = f"python3 -m bench table1 --trials {args.trials} --seed {args.seed}"
    return "\n\n".join([head, (protocol or "").strip(),
                        format_table(ortho, "Scaled orthographic solver (Taylor), mean RMS in units:"),
                        format_table(persp, "Perspective solver with the true focal length, mean RMS in units:")])


def _perf(args: argparse.Namespace) -> str:
    from . import perf

    return perf.bench_import(args.files) if args.import_ else perf.run(args.frames)


#: Sub-commands whose options belong to their own modules: name -> (module, help).
PASSTHROUGH = {
    "nearends": ("nearends", "near-end ranking accuracy on a BVH motion capture clip (--bvh FILE; see --help)"),
    "priorbench": ("priorbench",
                   "the learned near-end prior, leaving whole subjects out (--corpus FILE; see --help)"),
    "train-prior": ("train_prior",
                    "fit the learned near-end prior to a motion-capture corpus (--corpus FILE; see --help)"),
    "seriesbench": ("seriesbench", "a BVH clip filmed by fixed cameras: near ends over a series vs frame by frame"),
    "fit-presets": ("fit_presets",
                    "fit the human presets' girdles and spine to joint centres (--corpus FILE; see --help)"),
    "tune-proportions": ("tune_proportions",
                         "choose the proportions estimator's settings on the corpus (--corpus FILE)"),
    "phone": ("phone", "a BVH subject filmed by a phone: perspective and estimated proportions (--bvh FILE)"),
    "detect": ("detectbench", "the built-in joint detector: ms per photo, a 1,000-frame movie tracked, memory"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="python3 -m bench", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    t1 = sub.add_parser("table1", help="the paper's §3.1 simulation beside its Table 1")
    t1.add_argument("--trials", type=int, default=100)
    t1.add_argument("--seed", type=int, default=0)
    t1.set_defaults(run=_table1)
    perf = sub.add_parser("perf", help="performance figures of the core")
    perf.add_argument("--frames", type=int, default=10_000)
    perf.add_argument("--import", dest="import_", action="store_true",
                      help="time keypoints.load on --files OpenPose JSON files instead")
    perf.add_argument("--files", type=int, default=10_000, help="how many files --import writes and loads")
    perf.set_defaults(run=_perf)
    for name, (_, help_text) in PASSTHROUGH.items():
        sub.add_parser(name, add_help=False, help=help_text)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv[:1] and argv[0] in PASSTHROUGH:   # their options belong to their modules
            module = importlib.import_module(f".{PASSTHROUGH[argv[0]][0]}", __package__)
            return module.main(argv[1:])
        args = build_parser().parse_args(argv)
        print(args.run(args))
    except UsageError as exc:
        return print_usage_error(exc)
    except PhotoPoseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0
