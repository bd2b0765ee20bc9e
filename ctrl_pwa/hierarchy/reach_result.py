"""Results of `reach_bound`: `ReachBound` and its `ReachWindow` (an
extension beyond the paper; docs page "Reachable tubes").  Re-exported by
`ctrl_pwa.hierarchy.reach`.
"""

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ReachWindow", "ReachBound"]


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
class ReachWindow(tuple):
    """A window ``(t0, t1, pairs)`` of `ReachBound`: where the tube reaches
    pairs with other dynamics than the nominal pair's (an extension beyond
    the paper; docs page "Reachable tubes").

    Attributes
    ----------
    t0, t1 : float
    pairs : tuple of tuple
        Every pair some admissible run may be in during the window.
    cover : str or None
        The cover that gives the bound at the window's largest value
        ("mismatch", "trajectory", "trajectory_t0", "polytope"), or None
        when no sound cover applied.
    max_bound : dict
        Largest value of each cover in the window (``nan`` if it did not
        apply).
    reason : str
        Why a cover stopped applying, if one did.
    segments : list of (t_a, t_b, cover)
        The cover that gives the bound on each stretch of the window's
        steps (the smallest sound one there; None where none is sound).

    Examples
    --------
    >>> from ctrl_pwa.hierarchy.reach import ReachWindow
    >>> w = ReachWindow(1.0, 2.0, [(0, 0), (1, 0)], cover="trajectory")
    >>> t0, t1, pairs = w
    >>> t0, pairs, w.cover
    (1.0, ((0, 0), (1, 0)), 'trajectory')
    """

    def __new__(cls, t0, t1, pairs, cover=None, max_bound=None, reason="",
                *, segments=()):
        self = super().__new__(cls, (float(t0), float(t1),
                                     tuple(tuple(p) for p in pairs)))
        self.cover = cover
        self.segments = [(float(a), float(b), c) for a, b, c in segments]
        self.max_bound = dict(max_bound or {})
        self.reason = reason
        return self

    t0 = property(lambda self: self[0])
    t1 = property(lambda self: self[1])
    pairs = property(lambda self: self[2])

    def __repr__(self):
        return (f"ReachWindow(t0={self[0]:.4g}, t1={self[1]:.4g}, pairs="
                f"{list(self[2])}, cover={self.cover!r})")


@dataclass
class ReachBound:
    """The reach bound of `reach_bound` (an extension beyond the paper;
    docs page "Reachable tubes").

    Attributes
    ----------
    time : ndarray (K+1,)
        Uniform grid.
    bound : ndarray (K+1,)
        ``bound[k] >= ||e(t)||`` for every admissible disturbance, at
        ``t = time[k]`` and on both neighbouring steps (so its linear
        interpolation, and ``min(bound[k], bound[k+1])``, bound ||e|| between
        the nodes).
    step_bound : ndarray (K,)
        The bound on each step ``[time[k], time[k+1]]``.
    node_bound : ndarray (K+1,)
        The bound at the nodes alone.  Where the exact tube or the mismatch
        cover holds it is the support bound ``max_l h(zeta_l) / c`` of
        Lemma R2 (no between-sample margin); at the nodes of a window
        covered by the restarted comparison bound (no support exists there)
        it is the smaller of the two neighbouring step bounds, which hold at
        the node too.
    sound : ndarray of bool (K+1,)
        True where the bound holds for every admissible disturbance; False
        only inside `windows` that no sound cover reached.
    windows : list of ReachWindow
    covers : dict
        Per cover (``"tube"``, ``"mismatch"``, ``"trajectory"``,
        ``"trajectory_t0"``, ``"polytope"``), its bound on each step (nan
        where it was not computed).
    directions : ndarray (D, k)
        Output directions; `worst_direction` returns one of them.
    factor : float
        Covering factor of the directions (`covering_directions`).
    nominal : ApproximateSimulationResponse
        The run with w = 0 on the grid.
    cost : dict
        Seconds spent: ``"nominal_run"``, ``"tube"`` (stretches),
        ``"windows"``, ``"polytope"`` (the polytope cover), ``"total"``.
    step_cover : ndarray of str (K,)
        Per step, the cover whose value `step_bound` is (``"tube"``,
        ``"mismatch"``, ``"trajectory"``, ``"trajectory_t0"``,
        ``"polytope"``): the smallest sound one there.
    reach_pairs : ndarray of bool (K, npairs)
        Per step, the pairs (in ``asim.pairs`` order) some admissible run
        may be in, as the tube and the window covers proved.
    worst_index : ndarray of int (K+1,)
        Per node, the row of `directions` with the largest support; at the
        nodes of a window covered by the restarted comparison bound, the
        row closest to the undisturbed error e_0 (largest ``zeta' e_0``),
        since no adjoint direction is known there.
    kind : str
        ``"reach"``.
    """

    time: np.ndarray
    bound: np.ndarray
    step_bound: np.ndarray
    node_bound: np.ndarray
    sound: np.ndarray
    windows: list
    covers: dict
    directions: np.ndarray
    factor: float
    nominal: object
    cost: dict
    worst_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    step_cover: np.ndarray = field(default_factory=lambda: np.zeros(0, object))
    reach_pairs: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 0), bool))
    kind: str = "reach"

    @property
    def sound_everywhere(self):
        """True when the bound holds for every admissible disturbance at
        every time of the grid."""
        return bool(np.all(self.sound))

    @property
    def max_bound(self):
        """Largest value of `bound`."""
        return float(np.max(self.bound))

    def at(self, t):
        """The bound at the times ``t`` (any times in [0, T]): the step
        bound of the step holding t (at a node, the larger neighbour);
        Lemma R3 of the docs page "Reachable tubes" (an extension beyond
        the paper).

        Parameters
        ----------
        t : float or array_like

        Returns
        -------
        ndarray

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.hierarchy.reach import ReachBound
        >>> rb = ReachBound(np.array([0.0, 1.0, 2.0]), np.array([2., 3, 3]),
        ...                 np.array([2.0, 3.0]), np.array([1., 2, 3]),
        ...                 np.ones(3, bool), [], {}, np.eye(2), 1.0, None,
        ...                 {})
        >>> rb.at([0.5, 1.0, 1.5]).tolist()
        [2.0, 3.0, 3.0]
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        K = self.step_bound.size
        h = (self.time[-1] - self.time[0]) / K
        s = (t - self.time[0]) / h
        k = np.clip(np.floor(s).astype(int), 0, K - 1)
        out = self.step_bound[k].copy()
        node = np.isclose(s, np.round(s), rtol=0, atol=1e-9)
        kn = np.clip(np.round(s).astype(int), 0, K)
        out[node] = self.bound[kn[node]]
        return out

    def worst_direction(self, t):
        """The output direction zeta whose support is largest at the node
        nearest ``t`` (the adjoint's start lambda(t) = C' zeta of
        Proposition F1, to seed `falsify`; an extension beyond the paper).
        Inside a window covered by the restarted comparison bound there is
        no support: the direction of the undisturbed error (`worst_index`).

        Parameters
        ----------
        t : float

        Returns
        -------
        ndarray (k,)
            A unit vector.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.hierarchy.reach import ReachBound
        >>> rb = ReachBound(np.array([0.0, 1.0]), np.ones(2), np.ones(1),
        ...                 np.ones(2), np.ones(2, bool), [], {}, np.eye(2),
        ...                 1.0, None, {}, worst_index=np.array([0, 1]))
        >>> rb.worst_direction(0.9).tolist()
        [0.0, 1.0]
        """
        k = int(np.argmin(np.abs(self.time - float(t))))
        return self.directions[int(self.worst_index[k])].copy()

    def __repr__(self):
        return (f"ReachBound(max={self.max_bound:.6g}, sound="
                f"{self.sound_everywhere}, windows={len(self.windows)}, "
                f"K={self.step_bound.size})")
