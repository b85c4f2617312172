"""bench.seriesbench: the series benchmark on a synthetic CMU-like clip, through its command too."""

from __future__ import annotations

from helpers import cmu_like_clip


def test_series_benchmark_on_synthetic_clip(tmp_path, capsys) -> None:
    from bench import seriesbench as series_bench
    from bench.cli import main

    path = tmp_path / "clip.bvh"
    path.write_text(cmu_like_clip(12))
    result = series_bench.run(str(path), cameras=2, seed=0, noise_px=0.0, frames_step=1)
    assert result["frames"] == 12 and set(result["methods"]) == {"series", "frames alone"}
    for m in result["methods"].values():
        assert 0.0 <= m["near_accuracy"] <= 1.0 and m["rms_cm"] >= 0.0
    assert main(["seriesbench", "--bvh", str(path), "--cameras", "1", "--step", "3"]) == 0
    assert "frames alone" in capsys.readouterr().out
    assert main(["seriesbench", "--bvh", str(tmp_path / "missing.bvh")]) == 2
