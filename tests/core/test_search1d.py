"""core.solve.search1d: golden-section search and every local minimum of a function on a grid."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from helpers import SOME
from core.solve.search1d import golden, minima


# ------------------------------------------------------------------ golden
@SOME
@given(vertex=st.floats(-50, 50), width=st.floats(0.01, 20), where=st.floats(0.05, 0.95), curve=st.floats(0.1, 100))
def test_golden_finds_the_vertex_of_a_parabola_in_its_bracket(vertex, width, where, curve):
    lo, hi = vertex - where * width, vertex + (1 - where) * width
    x, f = golden(lambda t: curve * (t - vertex) ** 2 + 3.0, np.array([lo]), np.array([hi]))
    assert abs(x[0] - vertex) < 1e-6 * (1 + abs(vertex))
    assert f[0] == curve * (x[0] - vertex) ** 2 + 3.0 and f[0] >= 3.0


@SOME
@given(vertices=st.lists(st.floats(-20, 20), min_size=1, max_size=6))
def test_golden_on_many_brackets_equals_each_bracket_alone(vertices):
    vertices = np.array(vertices)
    fn = lambda t: np.cosh(t - vertices)  # noqa: E731
    lo, hi = vertices - 1.3, vertices + 0.7
    xs, fs = golden(fn, lo, hi)
    for k, v in enumerate(vertices):
        x, f = golden(lambda t, v=v: np.cosh(t - v), lo[k:k + 1], hi[k:k + 1])
        assert abs(xs[k] - v) < 1e-6 and abs(x[0] - xs[k]) < 1e-6 and abs(f[0] - fs[k]) < 1e-12


# ------------------------------------------------------------------ minima
@SOME
@given(w=st.floats(0.3, 3.0), phase=st.floats(0, 2 * math.pi), tilt=st.floats(-0.05, 0.05))
def test_every_local_minimum_of_a_wave_is_found(w, phase, tilt):
    """``cos(w x + phase) + tilt x`` on [0, 30]: the minima solve ``w sin(w x + phase) = tilt``."""
    fn = lambda x: np.cos(w * x + phase) + tilt * x  # noqa: E731
    grid = np.linspace(0.0, 30.0, 2000)               # >= 60 points per period
    found = minima(fn, grid)
    base = math.asin(tilt / w)                          # sin(theta) = tilt / w with cos(theta) < 0: a minimum
    theta0 = math.pi - base
    true = [(theta0 + 2 * math.pi * k - phase) / w for k in range(-2, 40)]
    true = [x for x in true if grid[1] <= x <= grid[-2]]
    xs = [x for x, _ in found]
    for x in true:                                      # every interior minimum, to 1e-6
        assert min(abs(x - y) for y in xs) < 1e-6, (x, xs)
    step = grid[1] - grid[0]
    for y in xs:                                        # and nothing else but the ends of the grid
        assert min([abs(y - x) for x in true] + [y - grid[0], grid[-1] - y]) < max(1e-6, step) + 1e-12
    values = [f for _, f in found]
    assert values == sorted(values)                     # best first
    np.testing.assert_allclose(values, fn(np.array(xs)), rtol=0, atol=1e-15)


def test_minima_of_a_quartic_are_both_wells_best_first():
    fn = lambda x: (x ** 2 - 4) ** 2 + 0.5 * x  # noqa: E731  two wells near -2 and +2, the left deeper
    found = minima(fn, np.linspace(-5, 5, 101))
    assert len(found) == 2
    (x1, f1), (x2, f2) = found
    assert f1 < f2 and x1 < 0 < x2
    for x in (x1, x2):                                  # f'(x) = 4 x (x^2 - 4) + 0.5 = 0
        assert abs(4 * x * (x * x - 4) + 0.5) < 1e-5


def test_minima_at_the_ends_and_none_where_the_function_is_never_finite():
    assert abs(minima(lambda x: x, np.linspace(1.0, 2.0, 11))[0][0] - 1.0) < 1e-6
    assert minima(lambda x: np.full_like(x, np.inf), np.linspace(0, 1, 5)) == []
    # inf outside (0.5, 1]: the minimum on the finite part is found
    found = minima(lambda x: np.where(x > 0.5, (x - 0.8) ** 2, np.inf), np.linspace(0, 1, 41))
    assert len(found) == 1 and abs(found[0][0] - 0.8) < 1e-6


def test_duplicate_minima_are_merged():
    # a grid with the same point twice brackets the one minimum twice
    grid = np.array([0.0, 0.5, 1.0, 1.0, 1.5, 2.0])
    found = minima(lambda x: (x - 1.0) ** 2, grid)
    assert len(found) == 1 and abs(found[0][0] - 1.0) < 1e-6
