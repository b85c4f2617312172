"""bench.nearends: the near-end benchmark on a synthetic CMU-like clip; its cameras look at the pelvis."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import cmu_like_clip
from bench.bvh import parse_bvh


def test_mocap_benchmark_on_synthetic_clip(tmp_path, capsys) -> None:
    from bench import nearends as mocap_bench

    path = tmp_path / "clip.bvh"
    path.write_text(cmu_like_clip(8))
    result = mocap_bench.run(str(path), cameras=2, seed=0, noise_px=0.0, frames_step=2)
    assert result["frames_used"] == 4 and result["views"] == 8
    lengths = result["lengths_m"]
    assert lengths["left_thigh"] == pytest.approx(0.42) and lengths["right_forearm"] == pytest.approx(0.20)
    assert result["length_std_m"]["left_foreleg"] < 1e-12
    for name in ("true", "table2"):
        m = result["models"][name]
        assert 0.0 <= m["near_accuracy"] <= 1.0 and 0.0 <= m["top5_exact"] <= 1.0
        assert m["top1_exact"] <= m["top5_exact"] and m["top1_matters"] <= m["top5_matters"]
        assert m["rms_best_of_top5_cm"]["mean"] <= m["rms_top1_cm"]["mean"] + 1e-9
        assert set(m["segments"]) == {s.name for s in mocap_bench.load_model("taylor_human").tree}
    # true lengths, true near ends, no noise: only perspective and the s = s_min choice remain
    assert result["models"]["true"]["rms_oracle_cm"]["mean"] < 10.0
    assert mocap_bench.main(["--bvh", str(path), "--cameras", "1", "--step", "4"]) == 0
    printed = capsys.readouterr().out
    assert "near-end accuracy" in printed and "python3 -m bench nearends --bvh" in printed


def test_benchmark_cameras_look_at_the_pelvis() -> None:
    from bench import nearends as mocap_bench

    model = mocap_bench.load_model("taylor_human")
    motion = parse_bvh(cmu_like_clip(3))
    world = mocap_bench.model_joints(model, motion)
    images = mocap_bench.make_images(model, world, 5, 0.0, np.random.default_rng(0))
    root = model.joint_index(model.root)
    np.testing.assert_allclose(images.truth[:, root], np.tile([0.0, 0.0, -mocap_bench.DISTANCE_M], (15, 1)),
                               atol=1e-9)
    # camera-frame distances are those of the world: a rigid change of frame
    d_world = np.linalg.norm(world[images.frames][:, 0] - world[images.frames][:, 3], axis=-1)
    np.testing.assert_allclose(np.linalg.norm(images.truth[:, 0] - images.truth[:, 3], axis=-1), d_world)
    assert np.isfinite(images.pixels).all() and images.focal > 0
