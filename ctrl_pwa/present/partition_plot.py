"""The figure of a partition: the regions X^i of paper eq. (1) of a PWA
system, projected on two coordinates, filled and numbered.

`partition_figure` is `PWASystem.plot_partition` (which documents it).
Like the rest of ``present`` it reads attributes only (``regions``,
``nstates``, the state labels) and draws each region by its own ``plot``;
it imports no ctrl_pwa class.
"""

import numpy as np

from .plotting import (BACKGROUND_GID, check_index_base, control_plot,
                       signal_label)

__all__ = []

#: A polygon is degenerate (its label goes to the vertex mean) when its
#: area is below this fraction of max(1, max |vertex|)^2 (plotting only).
_DEGENERATE_AREA_RTOL = 1e-12


def _centroid(xy):
    """Area centroid of a polygon (vertex mean when degenerate)."""
    x, y = xy[:, 0], xy[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    scale = max(1.0, float(np.max(np.abs(xy)))) ** 2
    if abs(area) <= _DEGENERATE_AREA_RTOL * scale:
        return xy.mean(axis=0)
    return (np.sum((x + xn) * cross) / (6 * area),
            np.sum((y + yn) * cross) / (6 * area))


def partition_figure(system, *, ax=None, dims=(0, 1), bounds=None,
                     labels=True, index_base=1, **kwargs):
    """Draw the regions of ``system`` (`PWASystem.plot_partition`)."""
    import matplotlib.pyplot as plt
    base = check_index_base(index_base)
    if ax is None:
        ax = plt.gca()
    n = system.nstates
    box = None
    if bounds is not None:
        b = [np.asarray(v, dtype=float) for v in bounds] \
            if np.ndim(bounds) >= 1 and len(bounds) == 2 else None
        if b is not None and all(v.shape == (2,) for v in b) and \
                not (n != 2 and all(v.shape == (n,) for v in b)):
            # a window ((xlo, xhi), (ylo, yhi)) for dims
            wide = 1e3 * max(10.0, float(np.max(np.abs(b))))
            lo, hi = np.full(n, -wide), np.full(n, wide)
            ds = tuple(dims)[:1] if n == 1 else tuple(dims)
            for d, v in zip(ds, b):
                lo[d], hi[d] = v[0], v[1]
            box = (lo, hi)
            if n == 1:
                ax.set_ylim(*b[1])
        else:
            box = bounds
    colors = plt.get_cmap("Pastel1").colors + \
        plt.get_cmap("Pastel2").colors
    for k, R in enumerate(system.regions):
        opts = dict(facecolor=colors[k % len(colors)], alpha=0.8,
                    edgecolor="0.3", linestyle="--", linewidth=1.0,
                    gid=BACKGROUND_GID)
        opts.update(kwargs)
        artist = R.plot(ax=ax, dims=dims, box=box, **opts)
        if labels and artist is not None:
            xy = np.asarray(artist.get_xy(), dtype=float)
            if len(xy) > 1 and np.allclose(xy[0], xy[-1]):
                xy = xy[:-1]
            cx, cy = _centroid(xy)
            ax.text(cx, cy, str(k + base), ha="center", va="center",
                    transform=artist.get_transform())
    # axes without labels get the state names (python-control's
    # signal names) of the coordinates drawn
    d = tuple(dims)
    if not ax.get_xlabel():
        ax.set_xlabel(f"state {signal_label(system, 'state', d[0])}")
    if n > 1 and len(d) > 1 and not ax.get_ylabel():
        ax.set_ylabel(f"state {signal_label(system, 'state', d[1])}")
    return control_plot(ax, [])
