"""Figures a reviewer accepts (issue 24, item 5): every figure the plot
helpers and the main job's PWA example make has labelled axes, and no
legend covers plotted data.  The check of the legend is independent of
`place_legend`: it samples every data line every pixel and every small
patch's outline in display coordinates, and tests them against the
legend's box.  Small runs keep it cheap; the main job's case figures use
the same helpers (examples/reproduce_paper.py)."""

import importlib.util
import pathlib

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def covered_points(ax, legend):
    """Data points (display coordinates) inside the legend's box."""
    fig = ax.figure
    fig.canvas.draw()
    box = legend.get_window_extent(fig.canvas.get_renderer())
    axbox = ax.get_window_extent()
    pts = []
    for line in ax.get_lines():
        if line.get_transform() != ax.transData:      # axvline: a guide
            continue
        xy = np.column_stack(line.get_data()).astype(float)
        d = ax.transData.transform(xy[np.isfinite(xy).all(axis=1)])
        for a, b in zip(d[:-1], d[1:]):
            n = int(np.linalg.norm(b - a)) + 2
            pts.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
        pts.append(d)
    for patch in ax.patches:
        ext = patch.get_window_extent()
        if patch.get_data_transform() != ax.transData or \
                patch.get_gid() == "ctrl_pwa.background" or \
                ext.width * ext.height >= 0.25 * axbox.width * axbox.height:
            continue                  # regions, mode spans: the background
        v = patch.get_path().vertices
        if len(v) < 200:
            v = patch.get_path().interpolated(32).vertices
        pts.append(patch.get_transform().transform(v))
    pts = np.vstack(pts) if pts else np.zeros((0, 2))
    shown = ((pts[:, 0] >= axbox.x0) & (pts[:, 0] <= axbox.x1)
             & (pts[:, 1] >= axbox.y0) & (pts[:, 1] <= axbox.y1))
    pts = pts[shown]                  # the axes clip the rest away
    inside = ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1)
              & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1))
    return pts[inside]


def check_figure(fig, name):
    for ax in fig.axes:
        assert ax.get_xlabel().strip(), f"{name}: no x label"
        assert ax.get_ylabel().strip(), f"{name}: no y label"
        leg = ax.get_legend()
        if leg is not None:
            bad = covered_points(ax, leg)
            assert bad.size == 0, (f"{name}: the legend covers {len(bad)} "
                                   f"data points, e.g. {bad[:3].tolist()}")


@pytest.fixture(scope="module")
def planar():
    """Two planar modes split at y[0] = 0, an integrator abstraction, a
    run across the switch and a plan around a disc obstacle."""
    Z, I = np.zeros((2, 2)), np.eye(2)
    conc = cp.PWASystem([ct.ss(Z, I, I, 0), ct.ss(Z, 2 * I, I, 0)],
                        [([[-1.0, 0.0]], [0.0]), ([[1.0, 0.0]], [0.0])],
                        offsets=[[0.05, 0.0], [0.0, 0.05]],
                        disturbance_bound=0.05, name="planar")
    asim = cp.ApproximateSimulation(conc, ct.ss(Z, I, I, 0), L=-I)
    asim.certify(lam=1.0, ubar_sup=2.0, x2_sup=2.0)
    resp = asim.simulate(np.linspace(0, 6, 121), [-1.6, 0.1], [-1.5, 0.0],
                         [1.5, 0.5],
                         disturbance=lambda t: [0.03 * np.sin(t), 0.02])
    return conc, asim, resp


def test_helper_figures(planar):
    conc, asim, resp = planar
    drawers = {
        "plot_outputs": lambda ax: cp.plot_outputs(
            resp, ax=ax, start=([-1.5, 0.0], 0.3), target=([1.5, 0.5], 0.6)),
        "plot_simulation_function": lambda ax: cp.plot_simulation_function(
            resp, kappa=8.0, ax=ax),
        "plot_bounds": lambda ax: cp.plot_bounds(resp, kappa=8.0, ax=ax),
        "plot_hybrid_response": lambda ax: conc.simulate(
            3.0, [-1.0, 0.2], inputs=[1.0, 0.0]).plot(ax=ax),
        "plot_partition": lambda ax: conc.plot_partition(
            ax=ax, bounds=((-2, 2), (-1, 1))),
    }
    for name, draw in drawers.items():
        fig, ax = plt.subplots(figsize=(7, 5))
        draw(ax)
        check_figure(fig, name)
        plt.close(fig)


def test_outputs_marks_start_and_end(planar):
    _, _, resp = planar
    fig, ax = plt.subplots()
    cp.plot_outputs(resp, ax=ax)
    labels = [ln.get_label() for ln in ax.lines]
    assert {"start of $y_2$", "start of $y_1$", "end of $y_1$"} <= set(labels)
    assert ax.get_xlabel() == "output y[0]"
    plt.close(fig)


def test_kappa_slip_is_captioned(planar):
    _, _, resp = planar
    fig, ax = plt.subplots()
    leg = cp.plot_simulation_function(resp, kappa=8.0, ax=ax).legend
    assert "kappa slip" in leg.get_title().get_text()
    plt.close(fig)
    fig, ax = plt.subplots()
    leg = cp.plot_simulation_function(resp, kappa=1.0, ax=ax).legend
    assert leg.get_title().get_text() == ""     # V = S: nothing slips
    plt.close(fig)


def test_plan_figure_draws_the_margin_along_the_plan(planar):
    _, asim, _ = planar
    plan = asim.plan([-1.5, 0.0], ([1.5, 0.5], 0.6), 6.0,
                     obstacles=[([0.0, 0.3], 0.3)], x1_0=[-1.6, 0.1])
    run = asim.simulate(6.0, plan.x1_0, [-1.5, 0.0], plan.ubar)
    fig, ax = plt.subplots(figsize=(7, 5))
    plan.plot(ax=ax, response=run, partition=asim.concrete)
    check_figure(fig, "Plan.plot")
    band = [p for p in ax.patches
            if str(p.get_label()).startswith("obstacle margin along")]
    assert len(band) == 1
    # the band follows the plan: its half-width is the margin of each
    # interval, so it is as long as the plan and never crosses the obstacle
    v = band[0].get_path().vertices
    assert np.min(np.linalg.norm(v - [0.0, 0.3], axis=1)) >= 0.3 - 1e-9
    y0 = plan.response.outputs[:, 0]          # the band starts at the start
    assert np.min(np.linalg.norm(v - y0, axis=1)) <= \
        1.5 * plan.obstacle_margin[0]
    labels = [ln.get_label() for ln in ax.lines]
    assert "start" in labels and "abstraction $y_2$ (closed loop)" in labels
    # the closed-loop y_2 is drawn over the planned one, not under it
    assert labels.index("abstraction $y_2$ (closed loop)") > \
        labels.index("planned $y_2$")
    plt.close(fig)


def test_main_job_pwa_figure(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location(
        "reproduce_paper", ROOT / "examples" / "reproduce_paper.py")
    job = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(job)
    kept = []
    monkeypatch.setattr(job.plt, "close", kept.append)
    job.pwa_figure(str(tmp_path))
    assert (tmp_path / "pwa_sliding.png").exists()
    (fig,) = kept
    check_figure(fig, "pwa_sliding.png")
    plt.close(fig)
