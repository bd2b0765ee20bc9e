"""The secant stop of the lambda search's golden section (issue 21 item 6).

`secant_floor` is checked against convex functions whose minimum is known
in closed form or on a dense grid; the golden section and `search_lambda`
with the stop against the same searches run out (stop_rtol = 0) and the
analytic minimiser; `certify` on the paper's Case 2 against the search
without the stop, through the proof.
"""

import math

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.certification.lam_search import (golden_section, search_lambda,
                                               secant_floor)

STOP = "certificate.lam_search_stop_rtol"


@pytest.fixture
def restore_stop():
    saved = cp.defaults[STOP]
    yield
    cp.defaults[STOP] = saved


def test_secant_floor_is_exact_on_a_kink():
    # f = |x - 0.5|: the secants (0, 0.4) and (0.6, 1) meet at (0.5, 0),
    # the true minimum
    xs = (0.0, 0.4, 0.6, 1.0)
    assert secant_floor(xs, [abs(x - 0.5) for x in xs]) == pytest.approx(
        0.0, abs=1e-15)


def test_secant_floor_bounds_convex_functions():
    rng = np.random.default_rng(2112)
    grid = np.linspace(0.0, 1.0, 20001)
    gaps = []
    for _ in range(200):
        a, b, c, d, x0, x1 = rng.uniform(0.0, 1.0, 6)
        f = (lambda x, a=a, b=b, c=c, d=d, x0=x0, x1=x1:
             a * (x - x0) ** 2 + b * np.abs(x - x1) + c * np.exp(3 * d * x))
        xs = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 2)]))
        lo = secant_floor(xs, f(xs))
        fmin = float(f(grid).min())
        assert lo <= fmin + 1e-12
        gaps.append(min(f(xs)) - lo)
    assert min(gaps) >= 0


def test_secant_floor_without_information():
    # f unknown (inf) at both ends: the outer gaps have no secant
    assert secant_floor((0, 1, 2, 3), [math.inf, 1.0, 2.0, math.inf]) == \
        -math.inf
    # one end unknown: the secant through the two inner points bounds the
    # left gap, the one through (2, 3) the middle gap
    lo = secant_floor((0, 1, 2, 3), [math.inf, 1.0, 2.0, 4.0])
    assert lo == pytest.approx(0.0)      # line through (1,1), (2,2) at 0


def test_golden_stop_saves_calls_within_tolerance():
    xstar, fstar = 0.37, 2.0

    def run(stop):
        calls = []

        def g(x):
            return fstar + 5.0 * (x - xstar) ** 2

        def f(x):
            calls.append(x)
            return g(x)
        golden_section(f, 0.0, 1.0, width=1e-6, stop_rtol=stop,
                       ends=(g(0.0), g(1.0)))
        return calls, min(g(x) for x in calls)
    full, best_full = run(0.0)
    short, best_short = run(1e-3)
    assert len(short) < len(full)
    assert best_short <= fstar * (1 + 1e-3)
    assert best_full <= fstar * (1 + 1e-10)
    # the stopped run is a prefix of the full one (same golden points)
    assert full[:len(short)] == short


class _Stand:
    """A certificate stand-in with bound 1 + (lam - 0.8)^2 / lam."""

    def __init__(self, lam):
        self.lam, self.bound = lam, 1.0 + (lam - 0.8) ** 2 / lam

    def annotated(self, **changes):
        vars(self).update(changes)
        return self


def test_search_lambda_stop_against_full_search(restore_stop):
    # bound convex on lam > 0 (a + b lam + c / lam), minimum 1 at 0.8;
    # feasible below 3
    def run(stop):
        cp.defaults[STOP] = stop
        return search_lambda(lambda lam: _Stand(lam) if lam < 3 else None,
                             {}, (0.0, 4.0), 1e-4, None)
    full, short = run(0.0), run(1e-3)
    assert len(short.search) < len(full.search)
    assert short.bound <= 1.0 * (1 + 1e-3)
    assert short.bound >= full.bound
    assert short.lam_max == full.lam_max


def _case2_joints():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    return [asim.joint(*p) for p in asim.pairs]


def test_certify_stop_against_full_search(restore_stop):
    """Case 2 by constraint generation: the stop saves a solve there
    (measured, benchmarks/bench_small_models.py) and its certificate is
    the full search's, proven."""
    joints = _case2_joints()
    cp.defaults[STOP] = 0.0
    full = cp.certify(joints, method="constraint_generation")
    cp.defaults[STOP] = 1e-3
    short = cp.certify(joints, method="constraint_generation")
    assert short.prove().ok and full.prove().ok
    assert len(short.search) < len(full.search)
    # the stopped search's samples are the full search's first ones
    assert full.search[:len(short.search)] == short.search
    assert short.bound <= full.bound * (1 + 1e-3)
    # the bound is the best proven sample's
    assert short.bound == min(b for _, b in short.search if b is not None)


def test_bisection_stops_once_the_bound_is_bracketed(restore_stop):
    # bound 1 + (lam - 0.8)^2 / lam is smallest at 0.8, far below the
    # feasibility limit 3.7: with the stop the bisection ends at the first
    # certified sample with certified worse ones on both sides
    def run(stop):
        cp.defaults[STOP] = stop
        return search_lambda(lambda lam: _Stand(lam) if lam < 3.7 else None,
                             {}, (0.0, 8.0), 1e-3, None)
    full, short = run(0.0), run(1e-3)
    assert len(short.search) < len(full.search)
    assert full.lam_max == pytest.approx(3.7, rel=2e-3)
    # still a certified lambda, below the limit
    assert short.lam_max < 3.7 and dict(short.search)[short.lam_max]
    assert short.bound <= 1.0 * (1 + 1e-3)
