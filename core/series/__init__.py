"""A photo series: every frame solved, with near ends chosen jointly across frames.

- :mod:`.sequence`: near ends across frames, overrides, flags and the series solve (:func:`~.sequence.steps`);
- :mod:`.result`: what a solve returns (:class:`~.result.Series`, its :class:`~.result.Flag` s);
- :mod:`.scaling`: the scale policies and each frame's scale;
- :mod:`.pinhole`: the series through a perspective camera;
- :mod:`.dynprog`: Viterbi over frames;
- :mod:`.smoothing`: Gaussian smoothing over time;
- :mod:`.progress`: driving a computation that yields its progress.

May import: :mod:`core.errors`, :mod:`core.model`, :mod:`core.solve` and :mod:`core.rank`.
"""
