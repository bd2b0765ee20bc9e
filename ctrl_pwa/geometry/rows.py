"""The rows of a polyhedron {x : E x >= f} scaled to unit normals.

A row e' x >= f_k with ||e|| > 0 is the same half-space as
(e / ||e||)' x >= f_k / ||e||, whose left-hand side minus the right-hand
side is the signed distance to its facet (paper eq. (1) and (3) write
every region this way).  Used by the planner (cells, obstacles, targets,
the regions of the abstraction), by the error boxes of its hypotheses and
by the falsifier's nudge off a facet; one home for the normalisation.  No public name of the package.
"""

import numpy as np

__all__ = []


def unit_rows(E, f):
    """The rows (E, f) of {x : E x >= f} divided by their Euclidean norms,
    rows with a zero normal dropped (an extension beyond the paper: the
    same set, in a form whose slack E x - f is a distance).

    Parameters
    ----------
    E : array_like (r, n)
    f : array_like (r,)

    Returns
    -------
    E, f : ndarray (r', n), ndarray (r',)
        The rows with ||E_k|| > 0, each scaled by 1 / ||E_k||.

    Examples
    --------
    >>> from ctrl_pwa.geometry.rows import unit_rows
    >>> E, f = unit_rows([[3.0, 4.0], [0.0, 0.0], [0.0, -2.0]],
    ...                  [5.0, 1.0, 2.0])
    >>> E.tolist(), f.tolist()
    ([[0.6, 0.8], [0.0, -1.0]], [1.0, 1.0])
    """
    E = np.atleast_2d(np.asarray(E, dtype=float))
    f = np.asarray(f, dtype=float).reshape(-1)
    nrm = np.linalg.norm(E, axis=1)
    keep = nrm > 0
    return E[keep] / nrm[keep, None], f[keep] / nrm[keep]
