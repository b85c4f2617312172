"""From a reconstruction to an armature: which bone follows which segment, and how it turns.

- :mod:`.body`: what a bone follows: the segments, and for human models the head, clavicles, feet
  and hands (frames of two directions) or nothing (at rest, without keypoints);
- :mod:`.humanoid`: the generated rig of a human model, a conventional humanoid in rest;
- :mod:`.mapdata`: the bone-map type (chains included), its JSON presets and their validation;
- :mod:`.automap`: a map detected from bone names (``rigmaps/*.json``);
- :mod:`.bonemap`: the rig's rest joints and size (and the two above, re-exported);
- :mod:`.chain`: a chain of bones to pose, for the generated rig or a mapped armature;
- :mod:`.posing`: bone rotations pointing a chain at joint positions, vectorized over frames;
- :mod:`.proportions`: a subject's proportions estimated from a series.

May import: :mod:`core.errors`, :mod:`core.jsonio` and :mod:`core.model`.
"""
