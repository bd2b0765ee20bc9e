"""Log lines and the progress bar of the lambda search."""

import io
import logging
import sys

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa import progress
from ctrl_pwa.certification.solve import certify
from ctrl_pwa.relation.joint import JointSystem


def joint():
    return JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
                       [[-1.0], [1.0]], [[1.0, 0.0]],
                       np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)


@pytest.fixture(autouse=True)
def _restore():
    yield
    cp.set_progress(None)


def test_search_logs_every_solve(caplog):
    with caplog.at_level(logging.INFO, logger="ctrl_pwa.certification.solve"):
        cert = certify([joint()])
    lines = [r for r in caplog.records if r.name == "ctrl_pwa.certification.solve"
             and "lambda search" in r.getMessage()]
    assert len(lines) == len(cert.search) >= 3     # one per LMI solve
    assert f"lam={cert.search[0][0]:.6g}" in lines[0].getMessage()


def test_no_bar_when_nobody_watches(monkeypatch):
    err = io.StringIO()                      # not a terminal
    monkeypatch.setattr(sys, "stderr", err)
    assert not cp.progress_enabled()
    certify([joint()])
    assert err.getvalue() == ""


def test_bar_when_forced(monkeypatch):
    tqdm_std = pytest.importorskip("tqdm")         # in the test extra
    ticks = []

    class Recorder(tqdm_std.tqdm):
        def close(self):
            if not self.disable:          # close() runs again from __del__
                ticks.append((self.n, dict(self.postfix and
                                       [kv.split("=") for kv in
                                        self.postfix.split(", ")] or [])))
            super().close()

    monkeypatch.setattr(tqdm_std, "tqdm", Recorder)
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    cp.set_progress(True)
    cert = certify([joint()])
    assert "lambda search:" in err.getvalue()      # drawn on stderr
    (n, post), = ticks                             # one bar, closed
    assert n == len(cert.search)                   # one tick per solve
    last_lam, last_bound = cert.search[-1]
    assert post["lam"] == f"{last_lam:.4g}"
    assert post["bound"] == f"{last_bound:.4g}"


def test_verbose_shows_log_lines_without_logging_setup(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    cert = certify([joint()], verbose=True)
    shown = [ln for ln in err.getvalue().splitlines()
             if ln.startswith("ctrl_pwa.certification.solve: lambda search")]
    assert len(shown) == len(cert.search)
    # the temporary handler is gone afterwards
    err.truncate(0)
    certify([joint()])
    assert "lambda search" not in err.getvalue()


def test_set_progress_checks_its_argument():
    with pytest.raises(cp.ModelError, match="True, False or None"):
        cp.set_progress("yes")
    assert progress.progress_enabled() in (True, False)


# -- issue 24, item 9: bars for simulations, falsify and constraint
# generation; nothing imported or printed when they are off ---------------

class FakeTerminal(io.StringIO):
    """Standard error as a terminal."""

    def isatty(self):
        return True


@pytest.fixture(scope="module")
def tiny():
    import control as ct
    m0 = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    m1 = ct.ss([[1.0]], [[2.0]], [[1.0]], [[0.0]])
    sys_ = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])],
                        disturbance_bound=0.1)
    asim = cp.ApproximateSimulation(
        sys_, ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]]), L=[[-1.0]])
    asim.certify(lam=1.0)
    return asim


def _long_work(asim):
    """One of each: a simulation, a falsification, constraint generation."""
    asim.simulate(2.0, [-1.2], [-1.0], 0.8)
    cp.falsify(asim, 1.0, [-1.2], [-1.0], 0.8, n_starts=1, max_iter=1,
               seed=0)
    asim.certify(lam=1.0, method="constraint_generation")


def test_off_imports_and_prints_nothing(tiny, monkeypatch):
    import builtins
    real_import = builtins.__import__
    asked = []

    def spy(name, *args, **kwargs):
        if name.split(".")[0] == "tqdm":
            asked.append(name)
        return real_import(name, *args, **kwargs)

    from ctrl_pwa.simulation import run as hybrid_run
    monkeypatch.setattr(hybrid_run, "SIMULATION_BAR_DELAY", 0.0)
    err = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(builtins, "__import__", spy)
    cp.set_progress(False)            # off, even at a terminal
    _long_work(tiny)
    assert asked == [] and err.getvalue() == ""


def test_bars_at_a_terminal(tiny, monkeypatch):
    pytest.importorskip("tqdm")
    from ctrl_pwa.simulation import run as hybrid_run
    monkeypatch.setattr(hybrid_run, "SIMULATION_BAR_DELAY", 0.0)
    err = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", err)
    assert cp.progress_enabled()      # the default: a person watches
    _long_work(tiny)
    text = err.getvalue()
    for desc in ("simulate:", "falsify (", "working set:"):
        assert desc in text, desc
    # the simulation bar counts simulated seconds up to the horizon
    assert "0/2.0" in text


def test_short_simulation_shows_no_bar(tiny, monkeypatch):
    pytest.importorskip("tqdm")
    err = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", err)
    tiny.simulate(0.5, [-1.2], [-1.0], 0.8)      # faster than the delay
    assert err.getvalue() == ""
