"""bench.perf: the import benchmark prints its figures."""

from __future__ import annotations


def test_bench_import_prints_its_figures():
    from bench import perf as bench

    text = bench.bench_import(count=30)
    assert "import 30 OpenPose BODY_25 JSON files" in text and "files/s" in text
