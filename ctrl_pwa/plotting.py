"""Figures of the paper's Section IV (Figs. 2-7) from a simulation response.

* `plot_outputs`: the partition with both outputs y_1, y_2 and the start and
  target discs (Figs. 2 and 5);
* `plot_simulation_function`: ||e(t)|| with the simulation function
  (Figs. 3 and 6);
* `plot_bounds`: the error bounds of every kind on one axis (Figs. 4 and 7,
  with the paper's bound and ours side by side).

Switching instants of the concrete system are drawn as green dashed lines,
as in the paper.
"""

import numpy as np

__all__ = ["plot_outputs", "plot_simulation_function", "plot_bounds",
           "switch_times"]

_BOUND_STYLE = {
    "paper": dict(color="tab:red", ls="-", label="paper (Thm. 1/2), kappa={k:g}"),
    "corrected": dict(color="tab:purple", ls="--", label="corrected (D9)"),
    "trajectory": dict(color="tab:blue", ls="-", label="trajectory (D9)"),
}


def _axis(ax):
    if ax is None:
        import matplotlib.pyplot as plt
        ax = plt.gca()
    return ax


def switch_times(resp):
    """Times at which the concrete mode i changes along ``resp``: the green
    dashed lines of the paper's Figs. 3, 4, 6 and 7.

    Parameters
    ----------
    resp : ApproximateSimulationResponse or HybridResponse
        A response with a concrete mode per sample.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> r = SimpleNamespace(time=np.array([0., 1., 1., 2.]),
    ...                     modes=np.array([[0, 0], [0, 0], [1, 0], [1, 0]]))
    >>> switch_times(r).tolist()
    [1.0]
    """
    modes = np.asarray(resp.modes)
    i = modes[:, 0] if modes.ndim == 2 else modes
    change = np.nonzero(i[1:] != i[:-1])[0]
    return np.asarray(resp.time)[change + 1]


def _mark_switches(ax, resp):
    for k, ts in enumerate(switch_times(resp)):
        ax.axvline(ts, color="tab:green", ls="--", lw=0.8,
                   label="concrete mode switch" if k == 0 else None)


def plot_outputs(resp, ax=None, bounds=None, start=None, target=None,
                 dims=(0, 1)):
    """Partition, concrete output y_1 and abstraction output y_2
    (paper Figs. 2 and 5).

    Parameters
    ----------
    resp : ApproximateSimulationResponse
    ax : matplotlib axis, optional
    bounds : ((xlo, xhi), (ylo, yhi)), optional
        Window; unbounded regions are clipped to it.
    start, target : (centre, radius), optional
        Discs drawn in green and yellow.
    dims : tuple of int
        Output coordinates to draw (the regions must live on the same
        state coordinates, as in the paper's cases).

    Returns
    -------
    matplotlib axis

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
    ...                      disturbance=case.disturbance)
    >>> fig, ax = plt.subplots()
    >>> ax = cp.plot_outputs(resp, ax=ax, bounds=case.bounds,
    ...                      start=case.start, target=case.target)
    >>> [line.get_label() for line in ax.lines]
    ['abstraction $y_2$', 'concrete $y_1$']
    >>> plt.close(fig)
    """
    import matplotlib.patches as mpatches
    ax = _axis(ax)
    asim = resp.asim
    if bounds is None:
        y = np.hstack([resp.y1[list(dims)], resp.y2[list(dims)]])
        pad = 0.5
        bounds = ((y[0].min() - pad, y[0].max() + pad),
                  (y[1].min() - pad, y[1].max() + pad))
    asim.concrete.plot_partition(ax=ax, dims=dims, bounds=bounds)
    for disc, colour, label in ((start, "tab:green", "start"),
                                (target, "gold", "target")):
        if disc is not None:
            ax.add_patch(mpatches.Circle(np.asarray(disc[0])[list(dims)],
                                         disc[1], color=colour, alpha=0.5,
                                         label=label))
    ax.plot(resp.y2[dims[0]], resp.y2[dims[1]], color="tab:orange", lw=2,
            label="abstraction $y_2$")
    ax.plot(resp.y1[dims[0]], resp.y1[dims[1]], color="tab:blue", lw=1.2,
            ls="--", label="concrete $y_1$")
    ax.set_xlim(bounds[0])
    ax.set_ylim(bounds[1])
    ax.set_xlabel(f"$y_{{{dims[0] + 1}}}$")
    ax.set_ylabel(f"$y_{{{dims[1] + 1}}}$")
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_simulation_function(resp, kappa=1.0, ax=None):
    """||e(t)|| with the simulation function (paper Figs. 3 and 6).

    Draws ||y_1 - y_2||, kappa V = sqrt(w_bar' M_bar w_bar) (which bounds
    ||e|| for any kappa) and V itself for the given kappa (the paper's
    curve).

    Parameters
    ----------
    resp : ApproximateSimulationResponse
        The response to draw.
    kappa : float
        The kappa of V = S / kappa.
    ax : matplotlib axis, optional
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib axis

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
    ...                      disturbance=case.disturbance)
    >>> fig, ax = plt.subplots()
    >>> ax = cp.plot_simulation_function(resp, kappa=case.kappa, ax=ax)
    >>> len(ax.lines) >= 3
    True
    >>> plt.close(fig)
    """
    ax = _axis(ax)
    ax.plot(resp.time, resp.error_norm, color="k", lw=1.2,
            label=r"$\|e\| = \|y_1 - y_2\|$")
    ax.plot(resp.time, resp.S, color="tab:blue",
            label=r"$\kappa V$ ($= \sqrt{\bar\omega^T \bar M \bar\omega}$)")
    ax.plot(resp.time, resp.S / kappa, color="tab:orange", ls=":",
            label=rf"$V$ with $\kappa = {kappa:g}$")
    _mark_switches(ax, resp)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("norm")
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_bounds(resp, kappa=1.0, ax=None,
                kinds=("paper", "corrected", "trajectory"), log=True):
    """Error bounds of several kinds with ||e(t)|| (paper Figs. 4 and 7).

    Parameters
    ----------
    resp : ApproximateSimulationResponse
        The response to draw.
    kappa : float
        The kappa of the paper's formula.
    ax : matplotlib axis, optional
        Where to draw (default: a new figure).
    kinds : tuple of str
        Bound kinds to draw ('paper', 'corrected', 'trajectory').
    log : bool
        Logarithmic y axis.

    Returns
    -------
    matplotlib axis

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
    ...                      disturbance=case.disturbance)
    >>> fig, ax = plt.subplots()
    >>> ax = cp.plot_bounds(resp, kappa=case.kappa, ax=ax)
    >>> len(ax.lines) >= 4
    True
    >>> plt.close(fig)
    """
    ax = _axis(ax)
    for kind in kinds:
        style = dict(_BOUND_STYLE[kind])
        style["label"] = style["label"].format(k=kappa)
        ax.plot(resp.time, resp.bound(kind, kappa=kappa), **style)
    ax.plot(resp.time, resp.error_norm, color="k", lw=1.2,
            label=r"$\|e\|$ (simulated)")
    _mark_switches(ax, resp)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bound on $\\|e\\|$")
    ax.legend(loc="best", fontsize="small")
    return ax
