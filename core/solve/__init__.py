"""Solving one frame: Taylor's reconstruction and everything that pins it down.

- :mod:`.solver`: eq. 1-3 under scaled orthography, vectorized over frames;
- :mod:`.perspective`: the exact solver for a known focal length;
- :mod:`.family`: every pose that fits, ``s`` times the near-end choices;
- :mod:`.constraints`, :mod:`.search1d`: §2.1, constraints that pin ``s`` by a 1-D search;
- :mod:`.occlusion`: hidden joints inferred (§4);
- :mod:`.reconstruct`: the one-call :func:`~.reconstruct.reconstruct`.

May import: :mod:`core.errors`, :mod:`core.jsonio`, :mod:`core.model`, and
:mod:`core.rank` (the family, occlusion and ``reconstruct`` rank near ends).
"""
