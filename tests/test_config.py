"""Settable defaults: read at call time, validated, restorable."""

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
