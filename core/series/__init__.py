"""A photo series: every frame solved, with near ends chosen jointly across frames.

- :mod:`.sequence`: scale policies, overrides, flags and the series solve (:func:`~.sequence.steps`);
- :mod:`.dynprog`: Viterbi over frames;
- :mod:`.smoothing`: Gaussian smoothing over time;
- :mod:`.progress`: driving a computation that yields its progress.

May import: :mod:`core.errors`, :mod:`core.model`, :mod:`core.solve` and :mod:`core.rank`.
"""
