"""Photo Pose's benchmarks and evaluation: not part of the extension (never in the built zip).

``python3 -m bench`` from the repository root (see :mod:`.cli`):

- :mod:`.perf`: speed of the core (``perf``, ``perf --import``);
- :mod:`.simulate`: the paper's §3.1 experiment beside its Table 1 (``table1``);
- :mod:`.nearends`: near-end ranking accuracy on real motion capture (``nearends``);
- :mod:`.seriesbench`: a clip filmed by fixed cameras, series vs frame by frame (``seriesbench``);
- :mod:`.evaluate`: similarity alignment and RMS against ground truth;
- :mod:`.bvh`: a BVH reader and forward kinematics (motion capture, and reading exports back);
- :mod:`.harness`: installs the built extension into a Blender (bpy or a real binary) for the
  in-Blender benchmarks (``tools/bench_*.py``) and the Blender test tiers.

May import :mod:`core` (absolutely: ``from core import ...``) and numpy; the core never imports this.
"""
