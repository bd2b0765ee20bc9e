"""The figure of a falsification search: ||e(t)|| under the worst
disturbance found, the random runs as a band, and the bounds along the
worst run (an extension beyond the paper).
"""

import numpy as np

from ...present.plotting import place_legend

__all__ = ["plot_falsification"]


# ---------------------------------------------------------------------------
# figure
# ---------------------------------------------------------------------------
def plot_falsification(result, random=None, *, ax=None,
                       kinds=("trajectory", "corrected")):
    """||e(t)|| under the worst disturbance found, the random runs as a
    band, and the bounds along the worst run (an extension beyond the
    paper; docs page "Tightness of the bounds").

    Parameters
    ----------
    result : FalsificationResult
        Usually ``method="adjoint"``.
    random : FalsificationResult, optional
        A ``method="random"`` result; its runs are drawn as a min-max band.
    ax : matplotlib Axes, optional
    kinds : sequence of str
        Bound kinds to draw.

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.falsification import plot_falsification
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> res = asim.falsify(1.0, case.x1_0, case.x2_0, case.ubar,
    ...                    n_starts=1, max_iter=1)
    >>> ax = plot_falsification(res)
    >>> len(ax.lines) >= 3
    True
    """
    import matplotlib.pyplot as plt
    if ax is None:
        _, ax = plt.subplots()
    resp = result.response
    if random is not None and random.error_norms is not None:
        en = np.asarray(random.error_norms)
        ax.fill_between(random.grid, en.min(axis=0), en.max(axis=0),
                        color="0.8", label=f"random disturbances "
                        f"({en.shape[0]} runs)")
    ax.plot(resp.time, resp.error_norm, "k-", lw=2,
            label=f"||e(t)||, worst found ({result.method})")
    styles = {"trajectory": "C0-", "corrected": "C1--", "paper": "C3:"}
    for kind in kinds:
        ax.plot(resp.time, resp.bound(kind, kappa=result.kappa),
                styles.get(kind, "-"), label=f"bound: {kind}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$\|e(t)\|$")
    place_legend(ax)
    ax.set_title(f"tightness {result.tightness:.2f} "
                 f"(trajectory bound / worst max ||e||)")
    return ax
