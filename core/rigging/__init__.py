"""From a reconstruction to an armature: which bone follows which segment, and how it turns.

- :mod:`.bonemap`: bone maps, their detection from bone names (``rigmaps/*.json``), lengths from a rig;
- :mod:`.posing`: bone rotations pointing a chain at joint positions, vectorized over frames;
- :mod:`.proportions`: a subject's proportions estimated from a series.

May import: :mod:`core.errors`, :mod:`core.jsonio` and :mod:`core.model`.
"""
