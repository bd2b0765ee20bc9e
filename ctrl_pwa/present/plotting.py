"""Figures of the paper's Section IV (Figs. 2-7) from a simulation response.

* `plot_outputs`: the partition with both outputs y_1, y_2 and the start and
  target discs (Figs. 2 and 5);
* `plot_simulation_function`: ||e(t)|| with the simulation function
  (Figs. 3 and 6);
* `plot_bounds`: the error bounds of every kind on one axis (Figs. 4 and 7,
  with the paper's bound and ours side by side).

Switching instants of the concrete system are drawn as green dashed lines,
as in the paper.  `plot_hybrid_response` (behind `HybridResponse.plot`)
draws the outputs of a PWA system's run with the active mode shaded.

Like python-control's plot functions, every function draws on the given
``ax`` (default: the current axes) and returns a `control.ControlPlot`
(``.lines``, ``.axes``, ``.figure``, ``.legend``).  Regions and modes are
labelled 1-based, as in the paper; ``index_base=0`` gives the code's
0-based indices.
"""

import logging

import numpy as np
import control as ct
from matplotlib.path import Path

from ..errors import ModelError, reject_unknown_keywords, warn_deprecated

__all__ = ["plot_outputs", "plot_simulation_function", "plot_bounds",
           "plot_hybrid_response", "switch_times", "mode_colors"]

#: Where `place_legend` tries the legend, in this order, before it puts it
#: outside the axes on the right.
LEGEND_PLACES = ("upper right", "upper left", "lower left", "lower right",
                 "center right", "center left", "upper center",
                 "lower center", "center")

#: A patch counts as plotted data (for `place_legend`) when its drawing
#: covers less than this share of the axes: discs, obstacles and markers,
#: not the regions of a partition or the shaded mode spans.
DATA_PATCH_SHARE = 0.25

#: The gid of the background patches (the regions of a partition, the
#: shaded mode spans), which `place_legend` may cover whatever their size.
BACKGROUND_GID = "ctrl_pwa.background"

_log = logging.getLogger(__name__)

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


class _ControlPlot(ct.ControlPlot):
    """`control.ControlPlot` of one axes that, for one release, still
    answers the Axes methods earlier ctrl_pwa versions returned (with a
    DeprecationWarning)."""

    def __getattr__(self, name):
        if name.startswith("__") or name in ("lines", "axes", "figure",
                                             "legend"):
            raise AttributeError(name)
        ax = self.__dict__["axes"][0, 0]
        if not hasattr(ax, name):
            raise AttributeError(
                f"'ControlPlot' object has no attribute {name!r}")
        warn_deprecated(
            f"Using the control.ControlPlot that ctrl_pwa plot functions "
            f"return as a matplotlib Axes ('.{name}')",
            "cplt.axes[0, 0]." + name)
        return getattr(ax, name)


def data_points(ax, step=4.0):
    """The plotted data of ``ax`` as points in display coordinates: the
    vertices of every visible line, with points added along each segment
    at most ``step`` pixels apart, and the outline of every small patch
    (`DATA_PATCH_SHARE`), inside the axes (the rest is clipped away).  Used by `place_legend`; an extension beyond the
    paper.

    Parameters
    ----------
    ax : matplotlib Axes
        Drawn at least once (its transforms are final).
    step : float
        Largest gap, in pixels, between points along a line.

    Returns
    -------
    ndarray (k, 2)
    """
    pts = [np.zeros((0, 2))]
    box = ax.get_window_extent()
    for line in ax.get_lines():
        # vertical/horizontal reference lines (axvline: a blended
        # transform) span the axes; they are guides, not data
        if not line.get_visible() or line.get_transform() is not ax.transData:
            continue
        xy = np.column_stack(line.get_data()).astype(float)
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if not xy.size:
            continue
        d = line.get_transform().transform(xy)
        seg = np.linalg.norm(np.diff(d, axis=0), axis=1)
        parts = [d[:1]]
        for k, L in enumerate(seg):
            nk = max(1, int(np.ceil(L / step)))
            s_ = np.linspace(0.0, 1.0, nk + 1)[1:, None]
            parts.append(d[k] + s_ * (d[k + 1] - d[k]))
        pts.append(np.vstack(parts))
    for patch in ax.patches:
        # axvspan (a blended transform) shades a time interval: a
        # background, like the regions of a partition
        if not patch.get_visible() or patch.get_gid() == BACKGROUND_GID \
                or not _data_transform(patch, ax):
            continue
        ext = patch.get_window_extent()
        if ext.width * ext.height >= DATA_PATCH_SHARE * box.width * box.height:
            continue
        path = patch.get_path()
        if len(path.vertices) < 200:      # a disc or a polygon: its outline
            path = path.interpolated(16)
        pts.append(patch.get_transform().transform(path.vertices))
    pts = np.vstack(pts)
    # what the axes clip away is not drawn
    inside = ((pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1)
              & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1))
    return pts[inside]


def _data_transform(patch, ax):
    """Whether a patch is drawn in data coordinates (a Circle's transform
    is its own shape transform followed by ax.transData)."""
    tr = patch.get_data_transform()
    return tr is ax.transData or tr == ax.transData


def legend_overlap(ax, legend, points=None):
    """How many plotted data points (`data_points`) the legend's box
    covers; 0 when it covers none (an extension beyond the paper).

    Parameters
    ----------
    ax : matplotlib Axes
    legend : matplotlib Legend
    points : ndarray (k, 2), optional
        Precomputed `data_points` of ``ax``.

    Returns
    -------
    int
    """
    fig = ax.figure
    box = legend.get_window_extent(fig.canvas.get_renderer())
    pts = data_points(ax) if points is None else points
    inside = ((pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1)
              & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1))
    return int(np.count_nonzero(inside))


def place_legend(ax, handles=None, fontsize="small", **kwargs):
    """A legend where it covers no plotted data: the first place of
    `LEGEND_PLACES` whose box holds no data point (`legend_overlap`),
    else outside the axes on the right.  An extension beyond the paper
    (figures a reviewer accepts).

    Parameters
    ----------
    ax : matplotlib Axes
    handles : list of Artist, optional
        The entries (default: every labelled artist).
    fontsize : str or float
    **kwargs
        Passed to `matplotlib.axes.Axes.legend` (``title``, ``ncols``, ...).

    Returns
    -------
    matplotlib Legend

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from ctrl_pwa.present.plotting import place_legend, legend_overlap
    >>> fig, ax = plt.subplots()
    >>> _ = ax.plot([0, 1], [0, 1], label="rising")  # fills the upper right
    >>> leg = place_legend(ax)
    >>> leg.get_loc() if hasattr(leg, "get_loc") else leg._loc
    2
    >>> legend_overlap(ax, leg)
    0
    >>> plt.close(fig)
    """
    fig = ax.figure
    fig.canvas.draw()                 # final limits, aspect and transforms
    pts = data_points(ax)
    opts = dict(fontsize=fontsize, **kwargs)
    if handles is not None:
        opts["handles"] = handles
    for loc in LEGEND_PLACES:
        leg = ax.legend(loc=loc, **opts)
        if legend_overlap(ax, leg, pts) == 0:
            return leg
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0),
                     borderaxespad=0.0, **opts)


def tube_path(x, y, radius, samples=80):
    """The band of half-width ``radius[k]`` around the path (x[k], y[k]),
    as one compound path of discs centred on the path (at most
    ``samples`` of them): filled with the nonzero rule it is their union,
    shaded once (an extension beyond the paper; `Plan.plot` draws the
    obstacle margin in force along a plan with it).

    Parameters
    ----------
    x, y : array_like (k,)
        The path.
    radius : float or array_like (k,)
        Half-width at each point.
    samples : int
        Largest number of discs.

    Returns
    -------
    matplotlib.path.Path or None
        None when every radius is 0.

    Examples
    --------
    >>> from ctrl_pwa.present.plotting import tube_path
    >>> p = tube_path([0.0, 1.0], [0.0, 0.0], 0.5)   # 4 discs, 0.33 apart
    >>> float(p.vertices[:, 1].max()), float(p.vertices[:, 0].min())
    (0.5, -0.5)
    """
    pts = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    r = np.broadcast_to(np.asarray(radius, float), (pts.shape[0],))
    # discs along the path: dense enough that neighbours overlap
    lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(
        np.diff(pts, axis=0), axis=1))])
    rmin = float(np.min(r[r > 0])) if np.any(r > 0) else 0.0
    if rmin == 0.0:
        return None
    count = int(min(samples, max(2, np.ceil(lengths[-1] / (0.5 * rmin)))))
    where = np.linspace(0.0, lengths[-1], count)
    idx = np.searchsorted(lengths, where, side="right") - 1
    idx = np.clip(idx, 0, len(pts) - 1)
    discs = [Path.circle(pts[k], float(r[k])) for k in np.unique(idx)
             if r[k] > 0]
    return Path.make_compound_path(*discs)


def signal_label(system, kind, index):
    """The name of signal ``index`` of ``system`` (python-control's
    ``output_labels`` / ``state_labels``), or ``kind[index]``; an
    extension beyond the paper."""
    names = getattr(system, f"{kind}_labels", None) if system is not None \
        else None
    short = {"output": "y", "state": "x", "input": "u"}[kind]
    try:
        return str(names[index])
    except (TypeError, IndexError, KeyError):
        return f"{short}[{index}]"


def control_plot(ax, lines=None, legend=None):
    """Wrap one drawn axes in a `control.ControlPlot` (internal helper)."""
    arr = np.empty((1, 1), dtype=object)
    arr[0, 0] = list(lines) if lines is not None else list(ax.get_lines())
    axes = np.empty((1, 1), dtype=object)
    axes[0, 0] = ax
    return _ControlPlot(arr, axes=axes, figure=ax.figure,
                        legend=ax.get_legend() if legend is None else legend)


def mode_colors(count):
    """The colours of regions / modes 0..count-1 (as `plot_partition` uses).

    The regions X_i of paper eq. (1) get the same colour in the
    partition plot and in the shading of a response (an extension beyond
    the paper, whose figures are not coloured by mode).

    Parameters
    ----------
    count : int
        Number of modes.

    Returns
    -------
    list of tuple
        One RGB colour per mode; the palette repeats after 17 colours.

    Examples
    --------
    >>> len(mode_colors(3)), mode_colors(20)[0] == mode_colors(20)[17]
    (3, True)
    """
    import matplotlib.pyplot as plt
    colors = plt.get_cmap("Pastel1").colors + plt.get_cmap("Pastel2").colors
    return [colors[k % len(colors)] for k in range(int(count))]


def check_index_base(index_base):
    if index_base not in (0, 1):
            raise ModelError(f"index_base must be 1 (the paper's numbering) or "
                         f"0 (the code's), got {index_base!r}.")
    return int(index_base)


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
    ...                     active_pairs=np.array([[0, 0], [0, 0], [1, 0],
    ...                                            [1, 0]]))
    >>> switch_times(r).tolist()
    [1.0]
    """
    modes = getattr(resp, "active_pairs", None)
    if modes is None:
        modes = resp.active_modes
    modes = np.asarray(modes)
    i = modes[:, 0] if modes.ndim == 2 else modes
    change = np.nonzero(i[1:] != i[:-1])[0]
    return np.asarray(resp.time)[change + 1]


def _mark_switches(ax, resp):
    for k, ts in enumerate(switch_times(resp)):
        ax.axvline(ts, color="tab:green", ls="--", lw=0.8,
                   label="concrete mode switch" if k == 0 else None)


def plot_outputs(resp, ax=None, *, bounds=None, start=None, target=None,
                 dims=(0, 1), index_base=1):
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

    index_base : {1, 0}
        Region labels: 1-based as in the paper (default) or 0-based.

    Returns
    -------
    control.ControlPlot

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
    >>> cplt = cp.plot_outputs(resp, ax=ax, bounds=case.bounds,
    ...                        start=case.start, target=case.target)
    >>> [line.get_label() for line in cplt.lines[0, 0]]
    ['abstraction $y_2$', 'concrete $y_1$']
    >>> ax.get_xlabel(), ax.get_ylabel()      # python-control's signal names
    ('output y[0]', 'output y[1]')
    >>> [t.get_text() for t in ax.texts]        # the paper's region numbers
    ['1', '2', '3']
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
    asim.concrete.plot_partition(ax=ax, dims=dims, bounds=bounds,
                                 index_base=index_base)
    for disc, colour, label in ((start, "tab:green", "start"),
                                (target, "gold", "target")):
        if disc is not None:
            ax.add_patch(mpatches.Circle(np.asarray(disc[0])[list(dims)],
                                         disc[1], color=colour, alpha=0.5,
                                         label=label))
    lines = ax.plot(resp.y2[dims[0]], resp.y2[dims[1]], color="tab:orange",
                    lw=2, label="abstraction $y_2$")
    lines += ax.plot(resp.y1[dims[0]], resp.y1[dims[1]], color="tab:blue",
                     lw=1.2, ls="--", label="concrete $y_1$")
    # where both runs start, and where the concrete one ends
    ax.plot(resp.y2[dims[0], 0], resp.y2[dims[1], 0], "o",
            color="tab:orange", mec="k", label="start of $y_2$")
    ax.plot(resp.y1[dims[0], 0], resp.y1[dims[1], 0], "s",
            color="tab:blue", mec="k", ms=5, label="start of $y_1$")
    ax.plot(resp.y1[dims[0], -1], resp.y1[dims[1], -1], "X",
            color="tab:blue", mec="k", label="end of $y_1$")
    ax.set_xlim(bounds[0])
    ax.set_ylim(bounds[1])
    conc = asim.concrete
    ax.set_xlabel(f"output {signal_label(conc, 'output', dims[0])}")
    ax.set_ylabel(f"output {signal_label(conc, 'output', dims[1])}")
    ax.set_aspect("equal", adjustable="box")
    legend = place_legend(ax)
    return control_plot(ax, lines, legend)


def plot_simulation_function(resp, *, kappa=1.0, ax=None):
    """||e(t)|| with the simulation function (paper Figs. 3 and 6).

    Draws ||y_1 - y_2||, kappa V = sqrt(w_bar' M_bar w_bar) (which bounds
    ||e|| for any kappa) and V itself for the given kappa (the paper's
    curve).  For kappa > 1 the legend's title says that V may lie below
    ||e||: only kappa V >= ||e|| is proven (the kappa slip of D9).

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
    control.ControlPlot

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
    >>> cplt = cp.plot_simulation_function(resp, kappa=case.kappa, ax=ax)
    >>> len(cplt.lines[0, 0]), cplt.axes[0, 0] is ax
    (3, True)
    >>> plt.close(fig)
    """
    ax = _axis(ax)
    lines = ax.plot(resp.time, resp.error_norm, color="k", lw=1.2,
                    label=r"$\|e\| = \|y_1 - y_2\|$")
    lines += ax.plot(resp.time, resp.S, color="tab:blue",
                     label=r"$\kappa V$ ($= \sqrt{\bar\omega^T \bar M "
                           r"\bar\omega}$)")
    lines += ax.plot(resp.time, resp.S / kappa, color="tab:orange", ls=":",
                     label=rf"$V$ with $\kappa = {kappa:g}$")
    _mark_switches(ax, resp)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("norm of the output error")
    # the kappa slip of D9: only kappa V = S bounds ||e||; V itself may
    # lie below ||e|| when kappa > 1, which is the point of the figure
    title = None
    if kappa > 1.0:
        title = (r"$V$ may lie below $\|e\|$: only $\kappa V \geq \|e\|$"
                 "\nis proven (the kappa slip, D9)")
    legend = place_legend(ax, title=title, title_fontsize="small")
    return control_plot(ax, lines, legend)


def plot_bounds(resp, *, kappa=1.0, ax=None,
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
    control.ControlPlot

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
    >>> cplt = cp.plot_bounds(resp, kappa=case.kappa, ax=ax)
    >>> len(cplt.lines[0, 0])              # three bounds and ||e||
    4
    >>> plt.close(fig)
    """
    ax = _axis(ax)
    lines = []
    for kind in kinds:
        style = dict(_BOUND_STYLE[kind])
        style["label"] = style["label"].format(k=kappa)
        lines += ax.plot(resp.time, resp.bound(kind, kappa=kappa), **style)
    lines += ax.plot(resp.time, resp.error_norm, color="k", lw=1.2,
                     label=r"$\|e\|$ (simulated)")
    _mark_switches(ax, resp)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bound on $\\|e\\|$")
    legend = place_legend(ax)
    return control_plot(ax, lines, legend)


@reject_unknown_keywords
def plot_hybrid_response(resp, ax=None, *, outputs=None, shade=True,
                         index_base=1, legend=True):
    """Outputs of a PWA system's run over time, the active mode shaded.

    Draws each output y(t) of a `~ctrl_pwa.simulation.results.HybridResponse`
    (paper eq. (1); y = C_i x in the active mode i) and shades every
    time interval by the mode active on it, in the colours of
    `PWASystem.plot_partition`, so the two figures read together.  Sliding
    intervals are hatched.  An extension beyond the paper.

    Parameters
    ----------
    resp : HybridResponse
    ax : matplotlib Axes, optional
        Defaults to the current axes.
    outputs : list of int, optional
        Output indices to draw (default all).
    shade : bool
        Shade the active mode.
    index_base : {1, 0}
        Mode numbers in the legend: 1-based as in the paper, or 0-based.
    legend : bool
        Draw a legend.

    Returns
    -------
    control.ControlPlot

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import control as ct, ctrl_pwa as cp
    >>> m = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
    >>> fig, ax = plt.subplots()
    >>> cplt = cp.plot_hybrid_response(sys.simulate(2.0, [-1.0], inputs=1.0),
    ...                                ax=ax)
    >>> [p.get_label() for p in ax.patches]     # one span per mode visit
    ['mode 1', 'mode 2']
    >>> len(cplt.lines[0, 0]), cplt.axes[0, 0] is ax
    (1, True)
    >>> plt.close(fig)
    """
    base = check_index_base(index_base)
    ax = _axis(ax)
    t = np.asarray(resp.time, dtype=float)
    y = np.atleast_2d(np.asarray(resp.outputs, dtype=float))
    if y.shape[-1] != t.size:
        y = y.reshape(-1, t.size)
    idx = range(y.shape[0]) if outputs is None else list(outputs)
    labels = list(getattr(resp, "output_labels", None) or
                  [f"y[{k}]" for k in range(y.shape[0])])
    lines = []
    for k in idx:
        lines += ax.plot(t, y[k], label=labels[k])
    spans, slide = {}, []
    if shade and t.size:
        q = np.asarray(resp.active_modes, dtype=int)
        colors = mode_colors(int(q.max()) + 1)
        start = 0
        for k in range(1, t.size + 1):
            if k == t.size or q[k] != q[start]:
                mode = int(q[start])
                span = ax.axvspan(t[start], t[k - 1] if k == t.size else t[k],
                                  color=colors[mode], alpha=0.5, lw=0,
                                  label=None if mode in spans
                                  else f"mode {mode + base}",
                                  gid=BACKGROUND_GID)
                spans.setdefault(mode, span)
                start = k
        for k, iv in enumerate(getattr(resp, "sliding_intervals", [])):
            slide.append(ax.axvspan(iv[0], iv[1], fill=False, hatch="//",
                                    lw=0, label="sliding" if k == 0
                                    else None))
    ax.set_xlabel("time [s]")
    ax.set_ylabel(labels[idx[0]] if len(idx) == 1 else "outputs")
    leg = None
    if legend:
        # outputs, then the modes in their numbering order
        handles = lines + [spans[m] for m in sorted(spans)] + slide[:1]
        leg = place_legend(ax, handles=handles)
    return control_plot(ax, lines, leg)
