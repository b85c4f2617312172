"""Ranking near-end choices (§4): the plausibility prior and the exact ranking.

- :mod:`.prior`: knees and elbows that bend backwards, joint ranges, girdle twist, the view term;
- :mod:`.ranking`: every near-end combination of a frame scored and ranked (by
  decomposition above 12 segments), the best per frame.

May import: :mod:`core.errors`, :mod:`core.model` and :mod:`core.solve.solver`.
"""
