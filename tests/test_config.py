"""Settable defaults: read at call time, validated, restorable."""

import dataclasses

import pytest

import ctrl_pwa as cp
from ctrl_pwa import tolerances


@pytest.fixture(autouse=True)
def _restore():
    yield
    cp.reset_defaults()


def test_every_tolerance_has_a_key():
    values = sorted(getattr(tolerances, name) for name in tolerances.__all__)
    assert sorted(cp.defaults.values()) == values
    assert all("." in key for key in cp.defaults)


def test_setting_contains_rtol_flips_a_borderline_point():
    region = cp.Polyhedron([[1.0, 0.0]], [0.0])          # x0 >= 0
    x = [-5e-8, 0.0]
    assert not region.contains(x)
    cp.set_defaults("polyhedron", contains_rtol=1e-7)
    assert region.contains(x)
    cp.reset_defaults()
    assert not region.contains(x)
    # a per-call value wins over the default
    assert region.contains(x, tol=1e-6)


def test_interior_rtol_is_read_at_call_time():
    thin = cp.Polyhedron.box([0.0, 0.0], [1.0, 1e-6])
    assert thin.has_interior()
    cp.set_defaults("polyhedron", interior_rtol=1e-5)
    assert not thin.has_interior()


@pytest.mark.parametrize("module, kw", [
    ("polyhedron", {"no_such_tol": 1.0}),
    ("nomodule", {"rtol": 1.0}),
    ("polyhedron", {"contains_rtol": -1.0}),
    ("polyhedron", {"contains_rtol": float("nan")}),
    ("polyhedron", {"contains_rtol": "small"}),
    ("polyhedron", {"contains_rtol": True}),
])
def test_bad_defaults_are_refused_and_change_nothing(module, kw):
    before = dict(cp.defaults)
    with pytest.raises(cp.DefaultsError) as err:
        cp.set_defaults(module, **kw)
    assert isinstance(err.value, cp.PWAError)
    assert module in str(err.value) or "must be" in str(err.value)
    assert cp.defaults == before


def test_get_default_unknown_key():
    with pytest.raises(cp.DefaultsError, match="unknown default"):
        cp.get_default("polyhedron.nope")


def test_matching_rtol_is_read_at_call_time():
    """A given P off by 5e-8 (relative residual of H = C P, eq. (10))
    fails at the factory rtol 1e-8 and passes once rtol is 1e-6."""
    import control as ct

    conc = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    absys = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    P = [[1.0 + 1e-7]]
    with pytest.raises(cp.MatchingError) as err:
        cp.solve_matching(conc, absys, P=P)
    assert err.value.pair == (0, 0)
    assert 1e-8 < err.value.residual < 1e-6
    cp.set_defaults("matching", rtol=1e-6)
    sol = cp.solve_matching(conc, absys, P=P)
    assert sol.max_residual == pytest.approx(err.value.residual)


def test_hurwitz_margin_is_read_at_call_time():
    A = [[-1e-10]]                       # stable, but inside the margin
    assert not cp.is_hurwitz(A)
    cp.set_defaults("interface", hurwitz_margin=1e-11)
    assert cp.is_hurwitz(A)
    assert not cp.is_hurwitz(A, margin=1e-9)     # per call wins


def test_verify_rtol_is_read_at_call_time():
    """Raise W until (L3) is violated by about 1e-8 (relative): the
    verification fails at the factory rtol 1e-9 and passes at 1e-6."""
    import numpy as np

    from ctrl_pwa.relation.joint import JointSystem

    J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
                    np.array([[1.0], [0.0]]), np.array([[-1.0], [1.0]]),
                    np.array([[1.0, 0.0]]), np.array([[1.0, 1, 0]]),
                    np.zeros((1, 1)), 0.1)
    cert = cp.certify([J], lam=1.0)
    M, W0 = cert.M[(0, 0)], cert.W[(0, 0)].copy()
    E = np.array([[1.0, 1.0]])
    A = np.diag([-2.0, -1.0])
    X = A.T @ M + M @ A + E.T @ W0 @ E + 1.0 * M      # (L3), lam = 1
    # lambda_max(X + delta E'E) is increasing in delta: bisect for +1e-8
    target = 1e-8 * np.linalg.norm(A.T @ M + M @ A, 2)   # ~1e-8 relative
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if np.linalg.eigvalsh(X + mid * E.T @ E).max() < target:
            lo = mid
        else:
            hi = mid
    cert = dataclasses.replace(cert, W={(0, 0): W0 + hi})
    assert not cert.verify(raise_on_failure=False).ok
    assert cert.verify(rtol=1e-6, raise_on_failure=False).ok
    cp.set_defaults("certificate", verify_rtol=1e-6)
    assert cert.verify(raise_on_failure=False).ok
