"""The interface u_v that makes the concrete system track the abstraction.

Paper eqs. (10) and (21): for the pair (i, j) of the active concrete
mode i and abstraction mode j,

    u_v = R_ij u~_2 + (Q_ij + R_ij L_j) x_2 + K_i x~,     x~ = x_1 - P x_2,

with the abstraction input transformation u_2 = L_j x_2 + u~_2 (paper eq.
(4)).  K_i must make A_i + B_i K_i Hurwitz, L_j must make
F_j + G_j L_j Hurwitz; R_ij is free.

Design decision D1: the paper's R = B^T (B B^T)^-1 P G needs B B^T to be
invertible, which fails whenever B has fewer columns than rows (p < n, the
usual case: in both paper cases B B^T is singular).  We use the
least-squares choice R_ij = pinv(B_i) P G_j (Moore-Penrose), which
minimises ||B_i R_ij - P G_j||.  In both paper cases it gives R = 0, so
B_i R_ij - P G_j = -P G_j is not zero.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import DimensionError

__all__ = ["Interface"]


@dataclass(frozen=True, eq=False)
class Interface:
    """Interface gains of paper eqs. (10) and (21).

    ``u_v = R_ij u~_2 + (Q_ij + R_ij L_j) x_2 + K_i x~``.

    Attributes
    ----------
    P : ndarray (n, m)
        Common matching map (D3).
    Q : dict
        ``(i, j) -> (p, m)`` matching input matrices.
    R : dict
        ``(i, j) -> (p, q)`` feed-forward gains (D1 default
        ``pinv(B_i) P G_j``).
    K : list of ndarray (p, n)
        One feedback gain per concrete mode; A_i + B_i K_i is Hurwitz.
    L : list of ndarray (q, m)
        One gain per abstraction mode; F_j + G_j L_j is Hurwitz.
    pairs : list of tuple
        The pairs (i, j) the interface is defined on, 0-based.
    meta : dict
        How the gains were obtained (``K_method``, ...).

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import solve_matching, design_interface
    >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    >>> absys = ct.ss(0, 1, 1, 0)
    >>> itf = design_interface(conc, absys, solve_matching(conc, absys),
    ...                        K=[[-1, -2]], L=[[-1]])
    >>> float(itf.u((0, 0), [1.0, 0.0], [2.0], [0.5])[0])
    -1.0
    """

    P: np.ndarray
    Q: dict
    R: dict
    K: list
    L: list
    pairs: list
    meta: dict = field(default_factory=dict)

    def _check_pair(self, pair):
        pair = tuple(int(v) for v in pair)
        if pair not in self.Q:
            raise DimensionError(
                f"pair {pair} has no interface; known pairs (0-based): "
                f"{self.pairs}.")
        return pair

    def gains(self, pair):
        """``(K_i, L_j, R_ij, Q_ij)`` of ``pair = (i, j)`` (paper eq.
        (21)).

        Parameters
        ----------
        pair : tuple (i, j)
            Concrete mode i and abstraction mode j (0-based).

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> K, L, R, Q = asim.interface.gains((1, 0))
        >>> K.shape, L.tolist(), bool(abs(R).max() == 0)
        ((2, 6), [[-1.0, -0.0], [-0.0, -1.0]], True)
        """
        i, j = pair = self._check_pair(pair)
        return self.K[i], self.L[j], self.R[pair], self.Q[pair]

    def u(self, pair, x_tilde, x2, ubar):
        """Concrete input u_v of paper eq. (21) for the pair (i, j).

        Parameters
        ----------
        pair : tuple (i, j)
        x_tilde : array_like (n,)
            x~ = x_1 - P x_2.
        x2 : array_like (m,)
            Abstraction state.
        ubar : array_like (q,)
            Transformed abstraction input u~_2.

        Returns
        -------
        ndarray (p,)

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> xt = np.array([0.1, 0, 0, 0, 0, 0])      # position error only
        >>> asim.interface.u((0, 0), xt, [1.0, 2.0], [0.5, 0.5]).round(6)
        array([-5.2, -0. ])
        """
        K, L, R, Q = self.gains(pair)
        xt = np.asarray(x_tilde, dtype=float).reshape(-1)
        x2 = np.asarray(x2, dtype=float).reshape(-1)
        ub = np.asarray(ubar, dtype=float).reshape(-1)
        return R @ ub + (Q + R @ L) @ x2 + K @ xt
