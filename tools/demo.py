"""The README's main job for now: reconstruct the bundled sample and plot three views.

``python tools/demo.py [--sample samples/taylor_pose.json] [--out out/demo.png]``
Prints the reconstruction as a table (auto near ends at s = s_min), the
ranked alternatives, the accuracy against the sample's ground truth, and
writes a PNG with the photo view and two novel views.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # dev script: make the repository's core importable

import core  # noqa: E402
from bench import evaluate  # noqa: E402
from core.rank import ranking
from core.solve import solver
from core.solve.reconstruct import parse_points, reconstruct  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sample", default=str(ROOT / "samples" / "taylor_pose.json"))
    parser.add_argument("--out", default=str(ROOT / "out" / "demo.png"))
    args = parser.parse_args(argv)

    doc = json.loads(Path(args.sample).read_text())
    model = core.load_model(doc["model"])
    pixels = parse_points(model, doc["points"])
    result = reconstruct(model, pixels, s="min", near="auto")
    joints = result.joints[0]
    print(f"sample {args.sample}: model {model.name}, s = s_min = {result.s[0]:.4f} px/unit "
          f"(set by '{model.tree[result.limiting[0]].name}')")
    print(f"{'joint':16s} {'u px':>7s} {'v px':>7s} {'X':>8s} {'Y':>8s} {'Z':>8s}")
    for j, name in enumerate(model.joints):
        u, v = (pixels[j] if j < len(model.observed) else (np.nan, np.nan))
        x, y, z = joints[j]
        print(f"{name:16s} {u:7.1f} {v:7.1f} {x:8.2f} {y:8.2f} {z:8.2f}")

    truth_near = solver.as_near(model, doc.get("near"), 1)[0] if "near" in doc else None
    plane = solver.image_plane(model, pixels[None])
    ranked = ranking.rank(model, plane[0], float(result.s[0]), top=5)
    print("\nmost plausible near-end choices (penalty, segments differing from the sample's truth):")
    for k in range(len(ranked.scores)):
        diff = ([seg.name for seg, a, b in zip(model.tree, ranked.near[k], truth_near) if a != b]
                if truth_near is not None else [])
        print(f"  #{k + 1}  {ranked.scores[k]:.4f}  {', '.join(diff) or 'matches the truth'}")

    truth_path = Path(args.sample).with_suffix(".truth.json")
    if truth_path.exists():
        truth_doc = json.loads(truth_path.read_text())
        truth = np.array([truth_doc["joints"][n] for n in model.observed])
        recon = joints[:len(model.observed)]
        aligned = evaluate.align_similarity(recon, truth)
        rms = float(evaluate.rms(aligned, truth))
        print(f"\naccuracy vs ground truth (similarity-aligned RMS): {rms:.3f} units "
              f"= {100 * rms / model.height:.2f}% of the figure's height")
        oracle = reconstruct(model, pixels, s=truth_doc["s"], near=truth_near).joints[0][:len(model.observed)]
        print(f"with the true s and near ends: {float(evaluate.rms(evaluate.align_similarity(oracle, truth), truth)):.3f} units")

    _plot(model, joints, Path(args.out))
    print(f"\nwrote {args.out}")
    return 0


def _plot(model, joints: np.ndarray, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    views = [("photo view (x, y)", 0, 1, 1), ("side view (z, y)", 2, 1, 1), ("top view (x, z)", 0, 2, -1)]
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.6))
    for ax, (title, i, k, flip) in zip(axes, views):
        for seg in model.segments:
            a, b = joints[model.joint_index(seg.a)], joints[model.joint_index(seg.b)]
            ax.plot([a[i], b[i]], [flip * a[k], flip * b[k]], "-", lw=2,
                    color="tab:blue" if "left" in seg.name else "tab:red" if "right" in seg.name else "k")
        ax.plot(joints[:, i], flip * joints[:, k], "o", color="k", ms=3)
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Photo Pose: {model.name} reconstructed at s = s_min (blue: left, red: right)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")


if __name__ == "__main__":
    raise SystemExit(main())
