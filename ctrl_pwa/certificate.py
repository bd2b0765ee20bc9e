"""The simulation-function certificate: LMIs stated in picos (default) or
cvxpy, solved, and verified in numpy.

Paper eqs. (LMI_M), (LMI_stable) (linear abstraction, Theorem 1) and
(LMI_Mij), (LMI_stable_ij) (PWA abstraction, Theorem 2), in the form fixed
by SPEC section 5 and decisions D7 and D9.  For every admissible pair
p = (i, j) with joint system `~ctrl_pwa.joint.JointSystem` ``J_p`` and
N = n + m:

    (L1)  Mbar - Cbar' Cbar                          >= 0
    (L2)  Mbar - Ebar' U_p Ebar                      >  0
    (L3)  Abar' Mbar + Mbar Abar + Ebar' W_p Ebar + lambar Mbar <= 0

with U_p, W_p symmetric and elementwise nonnegative, Mbar = blkdiag(M, m)
and lambar = blkdiag(lam I_N, 0).  On cone cells (the paper's I_0,
``J.is_cone``) the affine row and column are dropped (D7): the LMIs use M,
``Ebar[:, :N]``, ``C_prime`` and ``A_prime``.

Why the LMIs give a simulation function (stated here, proved in the docs):
for omega_bar in the cell, Ebar omega_bar >= 0 and U_p, W_p >= 0 give
omega_bar' Ebar' U_p Ebar omega_bar >= 0 (S-procedure), so (L1) gives
S(omega_bar) = sqrt(omega_bar' Mbar omega_bar) >= ||C' omega|| = ||e||,
(L2) gives S > 0 on the cell, and (L3) gives the decay used in D9.

Backends
--------
``backend="picos"`` (default; solver "cvxopt") and ``backend="cvxpy"``
(solver "CLARABEL", or "SCS" if Clarabel is missing) state the same
problem: the constant matrices, margins and objective scale are computed
once in numpy (``_ProblemData``), and only the modelling calls differ.
Either way the returned numbers go through the same `Certificate.verify`.
`cross_check` (or `Certificate.cross_check`) solves a certificate's
problem with the other backend and compares the results.

Structures
----------
``structure="common"`` (default) uses ONE M (and one m) for every pair.
This keeps S continuous across switches, which the error bounds of
`ctrl_pwa.bounds` need along switching trajectories.  If at least one cell
is affine, m is a variable and *every* pair uses the lifted
Mbar = blkdiag(M, m) (cone pairs included): on a cone cell the last column
of Ebar is zero, so the lifted LMIs are exactly the reduced ones plus
m > 0, and nothing is lost, while S stays continuous across cone/affine
switches.  With only cone cells m = 0 and every pair uses the reduced form.

``structure="per_pair"`` is the paper's M_ij (eqs. (LMI_Mij),
(LMI_stable_ij)): one (M_p, m_p) per pair, m_p = 0 on cone cells.  S then
jumps at switches and the error bounds of D9 are not guaranteed along
switching trajectories, so `ctrl_pwa.bounds` refuses such a certificate
(CertificateError) for every bound except the paper's formula.
"""

import math
import numbers
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import CertificateError, DimensionError, ModelError
from .tolerances import (CROSS_CHECK_RTOL, LAM_SEARCH_RTOL, LMI_MARGIN,
                         LMI_VERIFY_RTOL)

__all__ = ["Certificate", "VerificationReport", "LMICheck", "LMIMatrices",
           "CrossCheckReport", "certify", "cross_check", "STRUCTURES",
           "BACKENDS"]

#: Allowed values of ``structure``.
STRUCTURES = ("common", "per_pair")

#: Allowed values of ``backend``: the modelling layer that states the LMIs
#: (picos, default solver "cvxopt"; cvxpy, default solver "CLARABEL" if
#: installed, else "SCS").
BACKENDS = ("picos", "cvxpy")


#: Weight of the trace regulariser trace(M)/N in the objective, relative to
#: the largest weighted D9 gain term w_k^2 ||B_k||^2 (a dimensionless ratio,
#: small enough not to move the optimum of the bound; it only fixes the
#: directions of M that the bound does not see).
OBJECTIVE_TRACE_WEIGHT = 1e-6


#: Iteration cap of one interior-point solve (a count).  Interior-point
#: methods converge in tens of iterations; a problem that needs hundreds
#: is infeasible or ill-posed, and without a cap cvxopt was seen to spend
#: ~40 s on one infeasible random system before failing.
SOLVER_MAX_ITERATIONS = 300

#: The relaxed diagnosis problem (run only after a failure) bounds
#: trace(M) by this multiple of N * max(1, ||C'||^2).
_DIAGNOSIS_TRACE_CAP = 1e3

_HINT = ("try a smaller lam, faster gains K (place poles further left), or "
         "check that the cells are correct")

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


# ---------------------------------------------------------------------------
# result types
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class LMIMatrices:
    """The constant matrices of one pair's LMIs, in the dimension the
    certificate uses for that pair (N on reduced cone pairs, N + 1 when
    lifted).  Paper eqs. (LMI_M), (LMI_stable).

    Attributes
    ----------
    A : ndarray (D, D)
        A' or Abar.
    C : ndarray (k, D)
        C' or Cbar.
    E : ndarray (b, D)
        Ebar[:, :N] or Ebar.
    Lam : ndarray (D, D)
        lambar = blkdiag(lam I_N, 0) (just lam I_N when reduced).
    lifted : bool
        True when the affine row and column are kept.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certificate import LMIMatrices
    >>> LMIMatrices(np.eye(2), np.eye(2), np.eye(2), np.eye(2), False).lifted
    False
    """

    A: np.ndarray
    C: np.ndarray
    E: np.ndarray
    Lam: np.ndarray
    lifted: bool


@dataclass(frozen=True)
class LMICheck:
    """One row of a `VerificationReport`: one check of paper eqs.
    (LMI_M)/(LMI_Mij) or (LMI_stable)/(LMI_stable_ij) for one pair.

    Attributes
    ----------
    pair : tuple or None
        The pair, or None for a global check (lambda).
    lmi : str
        "L1", "L2", "L3" (the eigenvalue checks), "U>=0", "W>=0",
        "U sym", "W sym", "M sym", "m", "common", "finite", "shape", "lam".
    value : float
        The raw number checked: lambda_min for L1/L2, -lambda_max for L3,
        the smallest entry for U>=0/W>=0, minus the largest asymmetry for
        the symmetry checks, m for "m".
    scale : float
        What ``value`` is divided by to give ``margin``.
    margin : float
        ``value / scale``; positive is good.
    ok : bool
        Whether the check passed.

    Examples
    --------
    >>> from ctrl_pwa.certificate import LMICheck
    >>> LMICheck((0, 0), "L1", 0.5, 1.0, 0.5, True).ok
    True
    """

    pair: object
    lmi: str
    value: float
    scale: float
    margin: float
    ok: bool


_EIG_CHECKS = ("L1", "L2", "L3")


@dataclass
class VerificationReport:
    """Outcome of `Certificate.verify`: every LMI of every pair recomputed
    in numpy (paper eqs. (LMI_M), (LMI_stable), (LMI_Mij),
    (LMI_stable_ij)).

    Attributes
    ----------
    rows : list of LMICheck
    ok : bool
        True when every check passed.
    worst : tuple
        ``(pair, lmi, margin)``: the failed check with the smallest margin,
        or, when all pass, the eigenvalue check (L1-L3) with the smallest
        margin.
    rtol : float
        The tolerance used.

    Examples
    --------
    >>> from ctrl_pwa.certificate import LMICheck, VerificationReport
    >>> rep = VerificationReport([LMICheck((0, 0), "L3", 0.1, 1.0, 0.1,
    ...                                    True)], 1e-9)
    >>> rep.ok, rep.worst
    (True, ((0, 0), 'L3', 0.1))
    """

    rows: list
    rtol: float
    ok: bool = field(init=False)
    worst: tuple = field(init=False)

    def __post_init__(self):
        self.ok = all(r.ok for r in self.rows)
        bad = [r for r in self.rows if not r.ok]
        pool = bad or [r for r in self.rows if r.lmi in _EIG_CHECKS] \
            or self.rows
        if pool:
            r = min(pool, key=lambda r: (r.margin if np.isfinite(r.margin)
                                         else -np.inf))
            self.worst = (r.pair, r.lmi, r.margin)
        else:
            self.worst = (None, None, np.nan)

    @property
    def failures(self):
        """The rows that failed."""
        return [r for r in self.rows if not r.ok]

    def margins(self, lmi):
        """Dict pair -> margin of one check, e.g. ``margins("L3")``."""
        return {r.pair: r.margin for r in self.rows if r.lmi == lmi}

    def __bool__(self):
        return self.ok

    def __str__(self):
        head = (f"{'pair':<10} {'check':<7} {'value':>12} {'scale':>10} "
                f"{'margin':>11}  ok")
        lines = [head, "-" * len(head)]
        for r in self.rows:
            lines.append(f"{str(r.pair):<10} {r.lmi:<7} {r.value:>12.4e} "
                         f"{r.scale:>10.3e} {r.margin:>11.3e}  "
                         f"{'yes' if r.ok else 'NO'}")
        p, lmi, mg = self.worst
        lines.append(f"{'verified' if self.ok else 'FAILED'} "
                     f"(rtol={self.rtol:g}); worst: pair {p}, {lmi}, "
                     f"margin {mg:.3e}")
        return "\n".join(lines)


def _sym_sqrt(X):
    """Symmetric PSD square root (negative eigenvalues clipped to 0)."""
    X = 0.5 * (X + X.T)
    w, V = np.linalg.eigh(X)
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def _norm2(X):
    return float(np.linalg.norm(X, 2)) if X.size else 0.0


def _maxabs(X):
    return float(np.max(np.abs(X))) if X.size else 0.0


@dataclass(eq=False)
class Certificate:
    """A verified simulation-function certificate (SPEC section 5).

    Holds Mbar = blkdiag(M, m), U_p, W_p and lambda satisfying paper eqs.
    (LMI_M)/(LMI_Mij) and (LMI_stable)/(LMI_stable_ij) for every pair;
    returned by `certify` only after `verify` passed.  The simulation
    function is S = sqrt(omega_bar' Mbar omega_bar) and V = S / kappa
    (paper eqs. (SF_0), (SF_1), (SF_ij_0), (SF_ij_1)); see
    `ctrl_pwa.bounds`.

    Attributes
    ----------
    lam : float
        The decay parameter lambda of eq. (LMI_stable).
    pairs : list of tuple
        The certified pairs (i, j).
    M : dict
        pair -> (N, N) array; the same array for every pair when
        ``structure == "common"``.
    m : dict
        pair -> float; 0.0 on pairs that use the reduced (cone) form.
    U, W : dict
        pair -> (b, b) symmetric, elementwise nonnegative arrays.
    lifted : dict
        pair -> bool, True when the pair keeps the affine row/column.
    structure : str
        "common" or "per_pair".
    solver : str
        The solver's name, as the backend spells it ("cvxopt" for picos,
        "CLARABEL" for cvxpy).
    status : str
        The solver's claimed status (informative only; never trusted).
    solve_time : float
        Wall time of the successful solve, seconds.
    search : list of tuple
        The lambda search log, ``(lam, bound or None)``; one entry when
        lambda was given.
    lam_max : float or None
        Largest feasible lambda found by the search (None if not searched).
    joints : dict
        pair -> JointSystem.
    ubar_sup, x2_sup : float
        The weights the objective used.
    margin : float
        The margin imposed in the solver.
    bound : float
        The corrected bound sqrt(m) + 2 dbar / lam at (ubar_sup, x2_sup)
        with S(0) = 0, the quantity the objective and the search minimise.
    backend : str
        The modelling layer that stated the LMIs ("picos" or "cvxpy", see
        `BACKENDS`); the numbers were verified in numpy either way.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.joint import JointSystem
    >>> from ctrl_pwa.certificate import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> cert.verify().ok, cert.Mbar((0, 0)).shape
    (True, (2, 2))
    >>> g1, g2, g3 = cert.gains((0, 0))
    >>> bool(g2 >= 1.0)          # M >= C'C and C_c = [1; 0]
    True
    """

    lam: float
    pairs: list
    M: dict
    m: dict
    U: dict
    W: dict
    lifted: dict
    structure: str
    solver: str
    status: str
    solve_time: float
    joints: dict
    ubar_sup: float = 1.0
    x2_sup: float = 1.0
    margin: float = LMI_MARGIN
    search: list = field(default_factory=list)
    lam_max: object = None
    bound: float = float("nan")
    backend: str = "picos"

    # -- matrices -----------------------------------------------------------
    def _check_pair(self, pair):
        pair = tuple(int(k) for k in pair)
        if pair not in self.joints:
            raise CertificateError(
                f"pair {pair} is not certified (certified pairs: "
                f"{self.pairs}); certify it or check the mode indices "
                "(0-based).", pair=pair)
        return pair

    def Mbar(self, pair):
        """Mbar = blkdiag(M, m), (N+1, N+1), or M (N, N) on a reduced cone
        pair (D7; paper eqs. (SF_0), (SF_1)).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certificate import Certificate
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.eye(2)},
        ...                 {(0, 0): 0.5}, {}, {}, {(0, 0): True}, "common",
        ...                 "cvxopt", "optimal", 0.0, {(0, 0): None})
        >>> c.Mbar((0, 0)).tolist()
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.5]]
        """
        pair = self._check_pair(pair)
        M = np.asarray(self.M[pair], dtype=float)
        if not self.lifted[pair]:
            return M.copy()
        N = M.shape[0]
        out = np.zeros((N + 1, N + 1))
        out[:N, :N] = M
        out[N, N] = float(self.m[pair])
        return out

    def matrices(self, pair):
        """The constant data of the pair's LMIs in the dimension the
        certificate uses (`LMIMatrices`), for independent checks of
        eqs. (LMI_M), (LMI_stable).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.joint import JointSystem
        >>> from ctrl_pwa.certificate import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> mats = certify([J], lam=1.0).matrices((0, 0))
        >>> mats.A.shape, mats.lifted
        ((2, 2), False)
        """
        pair = self._check_pair(pair)
        return _lmi_matrices(self.joints[pair], self.lam, self.lifted[pair])

    def Mhalf(self, pair):
        """Symmetric square root of M (N, N), the Mbar^(1/2) of the proof
        of Theorem 1 (D9).  Because the last rows of B1bar, B2bar, C_c_bar
        are zero, Mbar^(1/2) times any of them is [M^(1/2) B; 0], so m
        never enters the gains.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certificate import Certificate
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 9.0])},
        ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0,
        ...                 {(0, 0): None})
        >>> np.diag(c.Mhalf((0, 0))).tolist()
        [2.0, 3.0]
        """
        pair = self._check_pair(pair)
        return _sym_sqrt(np.asarray(self.M[pair], dtype=float))

    def gains(self, pair):
        """(g1, g2, g3) = (||Mbar^½ B2bar||, ||Mbar^½ C_c_bar||,
        ||Mbar^½ B1bar||), spectral norms (D9; the paper's gamma_1..3
        times lambda/2, proof of Theorem 1).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certificate import Certificate
        >>> from ctrl_pwa.joint import JointSystem
        >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [2.0]], [[1.0, 0.0]],
        ...                 np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
        ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> [round(g, 6) for g in c.gains((0, 0))]
        [2.0, 2.0, 2.0]
        """
        pair = self._check_pair(pair)
        J = self.joints[pair]
        R = self.Mhalf(pair)
        return (_norm2(R @ np.asarray(J.B2, float)),
                _norm2(R @ J.C_c),
                _norm2(R @ np.asarray(J.B1, float)))

    @property
    def m_max(self):
        """Largest m over the pairs (the m of the common structure)."""
        return max([float(v) for v in self.m.values()] + [0.0])

    def d_bar(self, ubar_sup, x2_sup, pair=None):
        """dbar = max over pairs of g1 ubar_sup + g2 c_sup_p + g3 x2_sup
        (D9; the sup of the disturbance term in the proof of Theorem 1),
        with c_sup_p = ``J_p.c_bound``; only ``pair`` if given.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certificate import Certificate
        >>> from ctrl_pwa.joint import JointSystem
        >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [1.0]], [[1.0, 0.0]], np.zeros((0, 3)),
        ...                 np.zeros((1, 1)), 0.5)
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.eye(2)},
        ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> c.d_bar(2.0, 1.0)                    # 1*2 + 1*0.5 + 1*1
        3.5
        """
        pairs = self.pairs if pair is None else [self._check_pair(pair)]
        out = 0.0
        for p in pairs:
            g1, g2, g3 = self.gains(p)
            out = max(out, g1 * float(ubar_sup)
                      + g2 * float(self.joints[p].c_bound)
                      + g3 * float(x2_sup))
        return out

    def corrected_bound(self, S0=0.0, ubar_sup=None, x2_sup=None):
        """The corrected a-priori precision of D9 (replacing eq.
        (error_bound) of Theorem 1),
        max(S0, sqrt(m) + 2 dbar / lam) (defaults: the certify weights).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.joint import JointSystem
        >>> from ctrl_pwa.certificate import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> bool(np.isclose(cert.corrected_bound(), cert.bound))
        True
        """
        u = self.ubar_sup if ubar_sup is None else ubar_sup
        x = self.x2_sup if x2_sup is None else x2_sup
        return max(float(S0), math.sqrt(self.m_max)
                   + 2.0 * self.d_bar(u, x) / self.lam)

    # -- verification -------------------------------------------------------
    def verify(self, rtol=LMI_VERIFY_RTOL, raise_on_failure=True):
        """Recompute every LMI's eigenvalues in numpy from the stored
        numbers (SPEC section 5; paper eqs. (LMI_M), (LMI_stable),
        (LMI_Mij), (LMI_stable_ij)).

        Checks per pair: M symmetric; (L1) lambda_min(Mbar - Cbar'Cbar) >=
        -rtol*scale; (L2) lambda_min(Mbar - Ebar'U Ebar) > 0 (strict);
        (L3) lambda_max(Abar'Mbar + Mbar Abar + Ebar'W Ebar + lambar Mbar)
        <= rtol*scale; U, W symmetric and entries >= -rtol*max(1, max|.|);
        m > 0 on lifted pairs and m == 0 otherwise; with
        ``structure="common"`` all pairs share M and m.  ``scale`` is
        max(1, the norms of the terms).

        Parameters
        ----------
        rtol : float
            Relative tolerance (`~ctrl_pwa.tolerances.LMI_VERIFY_RTOL`).
        raise_on_failure : bool
            Raise `CertificateError` (with the worst pair and margin) when
            a check fails; otherwise just return the report.

        Returns
        -------
        VerificationReport

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.joint import JointSystem
        >>> from ctrl_pwa.certificate import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> cert.M[(0, 0)] = 0.5 * cert.M[(0, 0)]      # tamper
        >>> rep = cert.verify(raise_on_failure=False)
        >>> rep.ok, rep.worst[1]
        (False, 'L1')
        """
        rows = []
        lam_ok = (isinstance(self.lam, numbers.Real) and np.isfinite(self.lam)
                  and self.lam > 0)
        rows.append(LMICheck(None, "lam", float(self.lam), 1.0,
                             float(self.lam), bool(lam_ok)))
        ref = None
        for p in self.pairs:
            rows.extend(self._verify_pair(p, rtol))
            if self.structure == "common":
                cur = (np.asarray(self.M[p], dtype=float), float(self.m[p]),
                       self.lifted[p])
                if ref is None:
                    ref = cur
                else:
                    same = (cur[0].shape == ref[0].shape
                            and np.array_equal(cur[0], ref[0])
                            and cur[2] == ref[2]
                            and (cur[1] == ref[1] or not cur[2]))
                    rows.append(LMICheck(p, "common", 0.0 if same else -1.0,
                                         1.0, 0.0 if same else -1.0, same))
        report = VerificationReport(rows, rtol)
        if raise_on_failure and not report.ok:
            p, lmi, mg = report.worst
            raise CertificateError(
                f"certificate verification failed: pair {p}, check {lmi}, "
                f"margin {mg:.3e} (rtol {rtol:g}). The solver's numbers do "
                f"not satisfy the LMIs; {_HINT}, or certify with a larger "
                "margin.", pair=p, margin=mg)
        return report

    def _verify_pair(self, p, rtol):
        rows = []
        J = self.joints[p]
        lifted = bool(self.lifted[p])
        try:
            M = np.array(self.M[p], dtype=float)
            m = float(self.m[p])
            U = np.array(self.U[p], dtype=float)
            W = np.array(self.W[p], dtype=float)
        except (TypeError, ValueError, KeyError):
            return [LMICheck(p, "shape", np.nan, 1.0, -np.inf, False)]
        N = J.N
        b = np.asarray(J.Ebar).shape[0]
        shapes_ok = (M.shape == (N, N) and U.shape == (b, b)
                     and W.shape == (b, b))
        if not shapes_ok:
            return [LMICheck(p, "shape", np.nan, 1.0, -np.inf, False)]
        finite = bool(np.all(np.isfinite(M)) and np.isfinite(m)
                      and np.all(np.isfinite(U)) and np.all(np.isfinite(W)))
        if not finite:
            return [LMICheck(p, "finite", np.nan, 1.0, -np.inf, False)]
        # symmetry of M (eigvalsh would silently use one triangle)
        for name, X in (("M sym", M), ("U sym", U), ("W sym", W)):
            asym = _maxabs(X - X.T)
            sc = max(1.0, _maxabs(X))
            rows.append(LMICheck(p, name, -asym, sc, -asym / sc,
                                 asym <= rtol * sc))
        # nonnegativity of the S-procedure multipliers
        for name, X in (("U>=0", U), ("W>=0", W)):
            lo = float(X.min()) if X.size else 0.0
            sc = max(1.0, _maxabs(X))
            rows.append(LMICheck(p, name, lo, sc, lo / sc,
                                 lo >= -rtol * sc))
        # m
        sc_m = max(1.0, _maxabs(M))
        rows.append(LMICheck(p, "m", m, sc_m, m / sc_m,
                             (m > 0) if lifted else (m == 0.0)))
        mats = _lmi_matrices(J, float(self.lam), lifted)
        Mb = self.Mbar(p)
        Mb = 0.5 * (Mb + Mb.T)
        U = 0.5 * (U + U.T)
        W = 0.5 * (W + W.T)
        # (L1)
        CtC = mats.C.T @ mats.C
        X = Mb - CtC
        e = float(np.linalg.eigvalsh(X).min())
        sc = max(1.0, _norm2(Mb), _norm2(CtC))
        rows.append(LMICheck(p, "L1", e, sc, e / sc, e >= -rtol * sc))
        # (L2), strict
        EUE = mats.E.T @ U @ mats.E
        X = Mb - EUE
        e = float(np.linalg.eigvalsh(X).min())
        sc = max(1.0, _norm2(Mb), _norm2(EUE))
        rows.append(LMICheck(p, "L2", e, sc, e / sc, e > 0))
        # (L3)
        AM = mats.A.T @ Mb + Mb @ mats.A
        EWE = mats.E.T @ W @ mats.E
        LM = mats.Lam @ Mb
        X = AM + EWE + LM
        X = 0.5 * (X + X.T)
        e = -float(np.linalg.eigvalsh(X).max())
        sc = max(1.0, _norm2(AM), _norm2(EWE), _norm2(LM))
        rows.append(LMICheck(p, "L3", e, sc, e / sc, e >= -rtol * sc))
        return rows

    def cross_check(self, backend=None, solver=None, rtol=CROSS_CHECK_RTOL):
        """Re-solve this certificate's problem (paper eqs. (LMI_M),
        (LMI_stable) or (LMI_Mij), (LMI_stable_ij) at ``self.lam``) with
        another modelling backend and compare; ``cross_check(self, ...)``.

        Parameters
        ----------
        backend : {"picos", "cvxpy"}, optional
            Default: the backend this certificate did not use.
        solver : str, optional
            The checking backend's solver (default: its default).
        rtol : float
            Agreement tolerance (`CROSS_CHECK_RTOL`).

        Returns
        -------
        CrossCheckReport

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.joint import JointSystem
        >>> from ctrl_pwa.certificate import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0, backend="cvxpy")
        >>> rep = cert.cross_check()
        >>> rep.backends, rep.solvers, bool(rep)
        (('cvxpy', 'picos'), ('CLARABEL', 'cvxopt'), True)
        """
        return cross_check(self, backend=backend, solver=solver, rtol=rtol)

    def __repr__(self):
        return (f"Certificate(lam={self.lam:.4g}, pairs={len(self.pairs)}, "
                f"structure={self.structure!r}, m={self.m_max:.3g}, "
                f"bound={self.bound:.4g}, solver={self.solver!r}, "
                f"backend={self.backend!r})")


# ---------------------------------------------------------------------------
# building the LMIs
# ---------------------------------------------------------------------------
def _lmi_matrices(J, lam, lifted):
    N = J.N
    if lifted:
        A, C, E = J.Abar, J.Cbar, np.asarray(J.Ebar, dtype=float)
        Lam = np.zeros((N + 1, N + 1))
        Lam[:N, :N] = lam * np.eye(N)
    else:
        A = np.asarray(J.A_prime, dtype=float)
        C = np.asarray(J.C_prime, dtype=float)
        E = np.asarray(J.Ebar, dtype=float)[:, :N]
        Lam = lam * np.eye(N)
    return LMIMatrices(A, C, E, Lam, bool(lifted))


def _check_joints(joints, structure):
    if isinstance(joints, dict):
        joints = list(joints.values())
    try:
        joints = list(joints)
    except TypeError:
        raise ModelError("certify: joints must be a list of JointSystem "
                         f"objects, got {type(joints).__name__}.") from None
    if not joints:
        raise ModelError("certify: no joint systems given (no admissible "
                         "pairs?); check the cells of the pairs.")
    out = {}
    for J in joints:
        try:
            p = tuple(int(k) for k in J.pair)
            N = int(J.N)
        except (AttributeError, TypeError, ValueError):
            raise ModelError("certify: every element of joints must be a "
                             "JointSystem (with .pair, .A_prime, .B1, .B2, "
                             f".C_prime, .Ebar, .c_bound); got "
                             f"{type(J).__name__}.") from None
        if p in out:
            raise ModelError(f"certify: pair {p} appears twice in joints.")
        shapes = {"A_prime": ((N, N), J.A_prime), "B1": ((N, None), J.B1),
                  "B2": ((N, None), J.B2), "C_prime": ((None, N), J.C_prime),
                  "Ebar": ((None, N + 1), J.Ebar)}
        for name, (shape, val) in shapes.items():
            arr = np.asarray(val, dtype=float)
            if arr.ndim != 2 or any(s is not None and s != a
                                    for s, a in zip(shape, arr.shape)):
                raise DimensionError(
                    f"certify: pair {p}: {name} has shape {arr.shape}, "
                    f"expected {tuple('*' if s is None else s for s in shape)}"
                    f" (N = n + m = {N}).")
            if not np.all(np.isfinite(arr)):
                raise ModelError(f"certify: pair {p}: {name} contains NaN "
                                 "or inf.")
        cb = float(J.c_bound)
        if not (np.isfinite(cb) and cb >= 0):
            raise ModelError(f"certify: pair {p}: c_bound must be a finite "
                             f"number >= 0, got {J.c_bound!r}.")
        out[p] = J
    Ns = {J.N for J in out.values()}
    if len(Ns) > 1:
        raise DimensionError(f"certify: the pairs have different joint "
                             f"dimensions N = n + m: {sorted(Ns)}.")
    if structure not in STRUCTURES:
        raise ModelError(f"certify: structure must be one of {STRUCTURES}, "
                         f"got {structure!r}.")
    return out


def _lifted_flags(joints, structure):
    if structure == "common":
        anyaff = any(not J.is_cone for J in joints.values())
        return {p: anyaff for p in joints}
    return {p: not J.is_cone for p, J in joints.items()}


def _scale(J):
    """Problem scale of a pair for the strictness margins."""
    return max(1.0, _norm2(np.asarray(J.A_prime, float)),
               _norm2(np.asarray(J.C_prime, float)) ** 2)


def _terms(J, ubar_sup, x2_sup):
    """(B, weight) of the three D9 gain terms with nonzero weight."""
    out = []
    for B, w in ((np.asarray(J.B2, float), ubar_sup), (J.C_c, J.c_bound),
                 (np.asarray(J.B1, float), x2_sup)):
        w = float(w)
        if w > 0 and B.size and _maxabs(B) > 0:
            out.append((B, w))
    return out


class _PairLMI:
    """Backend-independent data of one pair's LMIs: every constant matrix
    and margin the modelling layer needs, computed once in numpy so that
    the picos and cvxpy problems are built from the same numbers."""

    __slots__ = ("pair", "tag", "mats", "lifted", "D", "b", "mg", "ID",
                 "blk", "CtC", "JN", "ee", "terms")

    def __init__(self, J, lam, lifted, margin, ubar_sup, x2_sup, tag):
        N = J.N
        self.pair = J.pair
        self.tag = tag
        self.mats = _lmi_matrices(J, lam, lifted)
        self.lifted = bool(lifted)
        self.D = self.mats.A.shape[0]
        self.b = self.mats.E.shape[0]
        if lifted:
            self.JN = np.hstack([np.eye(N), np.zeros((N, 1))])
            self.ee = np.zeros((N + 1, N + 1))
            self.ee[N, N] = 1.0
            self.blk = np.diag([1.0] * N + [0.0])
        else:
            self.JN = self.ee = None
            self.blk = np.eye(N)
        self.mg = margin * _scale(J)
        self.ID = np.eye(self.D)
        self.CtC = self.mats.C.T @ self.mats.C
        self.terms = _terms(J, ubar_sup, x2_sup)


class _ProblemData:
    """Everything both backends need to state the LMIs (L1)-(L3) at one
    lambda (SPEC section 5): the pairs in order, which pairs share M and
    m, the per-pair constants (`_PairLMI`), the objective scale and, for
    the relaxed diagnosis problem, the trace cap."""

    def __init__(self, joints, lifted, lam, structure, ubar_sup, x2_sup,
                 margin, relax):
        self.pairs = list(joints)
        self.N = next(iter(joints.values())).N
        self.lam = lam
        self.structure = structure
        self.relax = relax
        self.common = structure == "common"
        self.any_lifted = any(lifted.values())
        self.data = []
        wscale = 0.0
        for p in self.pairs:
            pd = _PairLMI(joints[p], lam, lifted[p], margin, ubar_sup,
                          x2_sup, f"_{p[0]}_{p[1]}")
            if not relax:
                for B, w in pd.terms:
                    wscale = max(wscale, w ** 2 * _norm2(B) ** 2)
            self.data.append(pd)
        self.wscale = wscale if wscale > 0 else 1.0
        self.nM = 1 if self.common else len(self.pairs)
        self.cap = _DIAGNOSIS_TRACE_CAP * self.N * max(
            [1.0] + [_norm2(np.asarray(J.C_prime, float)) ** 2
                     for J in joints.values()]) * self.nM


def _model_picos(d, solver, verbose):
    """State the problem `d` in picos and solve it.  Returns (handles,
    status, seconds); handles hold the picos variables."""
    import picos

    prob = picos.Problem()
    pairs = d.pairs
    N = d.N
    Z = picos.Constant

    Mvars, mvars = {}, {}
    if d.common:
        Mc = picos.SymmetricVariable("M", N)
        mc = picos.RealVariable("m") if d.any_lifted else None
        for p in pairs:
            Mvars[p], mvars[p] = Mc, mc
    else:
        for pd in d.data:
            Mvars[pd.pair] = picos.SymmetricVariable(f"M{pd.tag}", N)
            mvars[pd.pair] = (picos.RealVariable(f"m{pd.tag}") if pd.lifted
                              else None)
    s = picos.RealVariable("s") if d.relax else None
    tau = None if d.relax else picos.RealVariable("tau")
    UW = {}
    for pd in d.data:
        p, mats, lam = pd.pair, pd.mats, d.lam
        M, m = Mvars[p], mvars[p]
        if pd.lifted:
            JN = Z(pd.JN)
            Mb = JN.T * M * JN + m * Z(pd.ee)
            lamM = lam * (JN.T * M * JN)
        else:
            Mb = M
            lamM = lam * M
        mg, ID, blk = pd.mg, pd.ID, pd.blk
        if pd.b:
            U = picos.SymmetricVariable(f"U{pd.tag}", pd.b)
            W = picos.SymmetricVariable(f"W{pd.tag}", pd.b)
            prob.add_constraint(U >= 0)
            prob.add_constraint(W >= 0)
            E = Z(mats.E)
            EUE = E.T * U * E
            EWE = E.T * W * E
        else:
            U = W = None
            EUE = EWE = Z(np.zeros((pd.D, pd.D)))
        UW[p] = (U, W)
        A = Z(mats.A)
        L3 = A.T * Mb + Mb * A + EWE + lamM
        # (L1), eqs. (LMI_M)/(LMI_Mij), with a margin
        prob.add_constraint(Mb - Z(pd.CtC) >> mg * ID)
        if d.relax:
            prob.add_constraint(Mb - EUE + s * Z(ID) >> mg * ID)
            prob.add_constraint(-L3 + s * Z(blk) >> mg * blk)
        else:
            # (L2) strict via the margin; (L3) margin on the omega block
            prob.add_constraint(Mb - EUE >> mg * ID)
            prob.add_constraint(-L3 >> mg * blk)
            # D9 objective terms: w^2 B' M B <= t I  (Mbar^½ Bbar = [M^½B;0])
            ts = []
            for k, (B, w) in enumerate(pd.terms):
                t = picos.RealVariable(f"t{pd.tag}_{k}")
                Bc = Z(B)
                prob.add_constraint(
                    t * Z(np.eye(B.shape[1])) - (w ** 2) * (Bc.T * M * Bc)
                    >> 0)
                ts.append(t)
            rhs = sum(ts) if ts else 0
            if m is not None:
                rhs = rhs + (lam / 2.0) ** 2 * m
            prob.add_constraint(tau >= rhs)
    Mlist = [Mvars[pairs[0]]] if d.common else [Mvars[p] for p in pairs]
    trM = sum(picos.trace(Mv) for Mv in Mlist)
    if d.relax:
        prob.add_constraint(trM <= d.cap)
        prob.set_objective("min", s)
    else:
        prob.set_objective(
            "min", (tau + OBJECTIVE_TRACE_WEIGHT * d.wscale * trM / N)
            * (1.0 / d.wscale))
    t0 = time.perf_counter()
    status = "failed"
    try:
        sol = prob.solve(solver=solver, verbosity=1 if verbose else 0,
                         primals=None, duals=False,
                         max_iterations=SOLVER_MAX_ITERATIONS)
        status = str(sol.claimedStatus)
    except Exception as exc:  # noqa: BLE001 - any solver failure
        status = f"error: {type(exc).__name__}: {exc}"
    elapsed = time.perf_counter() - t0
    return (Mvars, mvars, UW, s), status, elapsed


def _model_cvxpy(d, solver, verbose):
    """State the problem `d` in cvxpy and solve it: the same variables,
    constraints (in the same order) and objective as `_model_picos`, only
    the modelling calls differ.  A cvxpy PSD constraint ``X >> Y``
    constrains the symmetric part of X - Y; every matrix stated here is
    symmetric by construction, so this is the picos constraint."""
    import cvxpy as cvx

    pairs = d.pairs
    N = d.N
    cons = []
    Mvars, mvars = {}, {}
    if d.common:
        Mc = cvx.Variable((N, N), symmetric=True, name="M")
        mc = cvx.Variable(name="m") if d.any_lifted else None
        for p in pairs:
            Mvars[p], mvars[p] = Mc, mc
    else:
        for pd in d.data:
            Mvars[pd.pair] = cvx.Variable((N, N), symmetric=True,
                                          name=f"M{pd.tag}")
            mvars[pd.pair] = (cvx.Variable(name=f"m{pd.tag}") if pd.lifted
                              else None)
    s = cvx.Variable(name="s") if d.relax else None
    tau = None if d.relax else cvx.Variable(name="tau")
    UW = {}
    for pd in d.data:
        p, mats, lam = pd.pair, pd.mats, d.lam
        M, m = Mvars[p], mvars[p]
        if pd.lifted:
            JMJ = pd.JN.T @ M @ pd.JN
            Mb = JMJ + m * pd.ee
            lamM = lam * JMJ
        else:
            Mb = M
            lamM = lam * M
        mg, ID, blk = pd.mg, pd.ID, pd.blk
        if pd.b:
            U = cvx.Variable((pd.b, pd.b), symmetric=True, name=f"U{pd.tag}")
            W = cvx.Variable((pd.b, pd.b), symmetric=True, name=f"W{pd.tag}")
            cons.append(U >= 0)
            cons.append(W >= 0)
            E = mats.E
            EUE = E.T @ U @ E
            EWE = E.T @ W @ E
        else:
            U = W = None
            EUE = EWE = np.zeros((pd.D, pd.D))
        UW[p] = (U, W)
        A = mats.A
        L3 = A.T @ Mb + Mb @ A + EWE + lamM
        # (L1), eqs. (LMI_M)/(LMI_Mij), with a margin
        cons.append(Mb - pd.CtC >> mg * ID)
        if d.relax:
            cons.append(Mb - EUE + s * ID >> mg * ID)
            cons.append(-L3 + s * blk >> mg * blk)
        else:
            # (L2) strict via the margin; (L3) margin on the omega block
            cons.append(Mb - EUE >> mg * ID)
            cons.append(-L3 >> mg * blk)
            # D9 objective terms: w^2 B' M B <= t I
            ts = []
            for k, (B, w) in enumerate(pd.terms):
                t = cvx.Variable(name=f"t{pd.tag}_{k}")
                cons.append(t * np.eye(B.shape[1])
                            - (w ** 2) * (B.T @ M @ B) >> 0)
                ts.append(t)
            rhs = cvx.sum(cvx.hstack(ts)) if ts else 0.0
            if m is not None:
                rhs = rhs + (lam / 2.0) ** 2 * m
            cons.append(tau >= rhs)
    Mlist = [Mvars[pairs[0]]] if d.common else [Mvars[p] for p in pairs]
    trM = sum(cvx.trace(Mv) for Mv in Mlist)
    if d.relax:
        cons.append(trM <= d.cap)
        objective = cvx.Minimize(s)
    else:
        objective = cvx.Minimize(
            (tau + OBJECTIVE_TRACE_WEIGHT * d.wscale * trM / N)
            * (1.0 / d.wscale))
    prob = cvx.Problem(objective, cons)
    t0 = time.perf_counter()
    status = "failed"
    try:
        with warnings.catch_warnings():
            # "solution may be inaccurate": the numpy verification decides
            warnings.simplefilter("ignore", UserWarning)
            caps = {"CLARABEL": {"max_iter": SOLVER_MAX_ITERATIONS},
                    "SCS": {"max_iters": 100 * SOLVER_MAX_ITERATIONS}}
            prob.solve(solver=solver, verbose=bool(verbose),
                       **caps.get(str(solver).upper(), {}))
        status = str(prob.status)
    except Exception as exc:  # noqa: BLE001 - any solver failure
        status = f"error: {type(exc).__name__}: {exc}"
    elapsed = time.perf_counter() - t0
    return (Mvars, mvars, UW, s), status, elapsed


_MODELLERS = {"picos": _model_picos, "cvxpy": _model_cvxpy}


def _solve(joints, lifted, lam, structure, ubar_sup, x2_sup, margin, solver,
           verbose, relax=False, backend="picos"):
    """Build and solve the LMIs once with ``backend``.  Returns (values,
    status, seconds) with values = dict(M=, m=, U=, W=) of numpy numbers
    (or None when the solver returned no primal point)."""
    d = _ProblemData(joints, lifted, lam, structure, ubar_sup, x2_sup,
                     margin, relax)
    (Mvars, mvars, UW, s), status, elapsed = _MODELLERS[backend](
        d, solver, verbose)
    N = d.N

    def val(x, shape):
        v = getattr(x, "value", None) if x is not None else None
        if v is None:
            return None
        return np.array(v, dtype=float).reshape(shape)

    values = {"M": {}, "m": {}, "U": {}, "W": {}}
    for p in d.pairs:
        Mv = val(Mvars[p], (N, N))
        if Mv is None:
            return None, status, elapsed
        values["M"][p] = 0.5 * (Mv + Mv.T)
        if mvars[p] is not None:
            mv = val(mvars[p], ())
            if mv is None:
                return None, status, elapsed
            values["m"][p] = float(mv)
        else:
            values["m"][p] = 0.0
        b = np.asarray(joints[p].Ebar).shape[0]
        for key, X in zip("UW", UW[p]):
            if X is None:
                values[key][p] = np.zeros((0, 0))
                continue
            Xv = val(X, (b, b))
            if Xv is None:
                return None, status, elapsed
            # symmetrise and project onto the nonnegative orthant; the
            # verification then decides on exactly these numbers
            values[key][p] = np.clip(0.5 * (Xv + Xv.T), 0.0, None)
    if relax:
        sv = val(s, ())
        if sv is None:
            return None, status, elapsed
        values["s"] = float(sv)
    return values, status, elapsed


def _make_cert(joints, lifted, lam, structure, values, status, elapsed,
               solver, ubar_sup, x2_sup, margin, backend="picos"):
    pairs = list(joints)
    if structure == "common":
        M0 = values["M"][pairs[0]]
        Ms = {p: M0 for p in pairs}
    else:
        Ms = dict(values["M"])
    cert = Certificate(
        lam=float(lam), pairs=pairs, M=Ms,
        m={p: (values["m"][p] if lifted[p] else 0.0) for p in pairs},
        U=dict(values["U"]), W=dict(values["W"]), lifted=dict(lifted),
        structure=structure, solver=solver, status=status,
        solve_time=elapsed, joints=dict(joints), ubar_sup=float(ubar_sup),
        x2_sup=float(x2_sup), margin=float(margin), backend=backend)
    return cert


def _attempt(joints, lifted, lam, structure, ubar_sup, x2_sup, margin,
             solver, verbose, backend="picos"):
    """Solve at one lambda with ``backend`` and verify.  Returns (cert or
    None, info) where info is the status / verification report of a
    failure.  The same verification decides for every backend."""
    values, status, elapsed = _solve(joints, lifted, lam, structure,
                                     ubar_sup, x2_sup, margin, solver,
                                     verbose, backend=backend)
    if values is None:
        return None, {"status": status, "report": None}
    cert = _make_cert(joints, lifted, lam, structure, values, status,
                      elapsed, solver, ubar_sup, x2_sup, margin, backend)
    report = cert.verify(raise_on_failure=False)
    if not report.ok:
        return None, {"status": status, "report": report}
    cert.bound = cert.corrected_bound(0.0, ubar_sup, x2_sup)
    return cert, {"status": status, "report": report}


def _diagnose(joints, lifted, lam, structure, margin, solver, info,
              backend="picos"):
    """Raise a CertificateError naming the tightest pair at ``lam``."""
    report = info.get("report")
    status = info.get("status")
    who = "the solver" if backend == "picos" else \
        f"the solver {solver} via {backend}"
    if report is not None:
        p, lmi, mg = report.worst
        raise CertificateError(
            f"certify: {who} (status {status!r}) returned numbers that "
            f"fail the numpy re-verification at lam={lam:.4g}: pair {p}, "
            f"check {lmi}, margin {mg:.3e}. {_HINT[0].upper()}{_HINT[1:]}, "
            "or use a larger margin.", pair=p, margin=mg)
    # relaxed problem: smallest common violation s of (L2), (L3)
    values, rstatus, _ = _solve(joints, lifted, lam, structure, 1.0, 1.0,
                                margin, solver, False, relax=True,
                                backend=backend)
    worst_pair, worst = None, None
    if values is not None:
        for p, J in joints.items():
            mats = _lmi_matrices(J, lam, lifted[p])
            M = values["M"][p]
            if lifted[p]:
                Mb = np.zeros((J.N + 1, J.N + 1))
                Mb[:J.N, :J.N] = M
                Mb[J.N, J.N] = values["m"][p]
            else:
                Mb = M
            X3 = mats.A.T @ Mb + Mb @ mats.A \
                + mats.E.T @ values["W"][p] @ mats.E + mats.Lam @ Mb
            X2 = Mb - mats.E.T @ values["U"][p] @ mats.E
            v3 = -float(np.linalg.eigvalsh(0.5 * (X3 + X3.T)).max()) \
                / max(1.0, _norm2(X3))
            v2 = float(np.linalg.eigvalsh(X2).min()) / max(1.0, _norm2(Mb))
            v = min(v2, v3)
            if worst is None or v < worst:
                worst_pair, worst = p, v
                worst_lmi = "L3 (LMI_stable)" if v3 <= v2 else "L2 (LMI_M)"
        where = (f"tightest pair {worst_pair}: {worst_lmi} relative margin "
                 f"{worst:.3e} at the least-violating point")
    else:
        # fall back: the pair with the slowest closed loop
        rates = {p: _decay(J) for p, J in joints.items()}
        worst_pair = min(rates, key=rates.get)
        where = (f"tightest pair {worst_pair} (slowest decay rate "
                 f"{rates[worst_pair]:.4g}; the relaxed problem also failed: "
                 f"{rstatus})")
    raise CertificateError(
        f"certify: the LMIs (LMI_M), (LMI_stable) are infeasible or "
        f"{who} failed at lam={lam:.4g} (status {status!r}); {where}. "
        f"{_HINT[0].upper()}{_HINT[1:]}.", pair=worst_pair, margin=worst)


def _decay(J):
    """Decay rate -max Re eig(A') of a pair."""
    return -float(np.max(np.linalg.eigvals(np.asarray(J.A_prime,
                                                      float)).real))


def _check_positive(name, value, allow_zero=True):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"certify: {name} must be a number, got "
                         f"{value!r}.") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ModelError(f"certify: {name} must be finite and "
                         f"{'>= 0' if allow_zero else '> 0'}, got {value!r}.")
    return v


def _cvxpy_default_solver():
    import cvxpy

    return "CLARABEL" if "CLARABEL" in cvxpy.installed_solvers() else "SCS"


def _backend_solver(backend, solver):
    """Check ``backend`` and ``solver``; return them with the backend's
    default solver filled in."""
    if backend not in BACKENDS:
        raise ModelError(f"certify: backend must be one of {BACKENDS}, got "
                         f"{backend!r}.")
    if backend == "picos":
        import picos

        solver = "cvxopt" if solver is None else str(solver)
        avail = picos.available_solvers()
    else:
        import cvxpy

        solver = _cvxpy_default_solver() if solver is None \
            else str(solver).upper()
        avail = cvxpy.installed_solvers()
    if solver not in avail:
        raise CertificateError(f"certify: solver {solver!r} is not available"
                               f" to {backend}; available: {avail}.")
    return backend, solver


def certify(joints, lam=None, solver=None, structure="common", ubar_sup=1.0,
            x2_sup=1.0, lam_range=None, margin=LMI_MARGIN, verbose=False,
            lam_rtol=LAM_SEARCH_RTOL, backend="picos", method="auto"):
    """Certify a simulation function for all pairs (SPEC section 5).

    Solves paper eqs. (LMI_M) and (LMI_stable) (Theorem 1) or (LMI_Mij)
    and (LMI_stable_ij) (Theorem 2) with picos or cvxpy (``backend``) for
    every joint system, then rebuilds the certificate from the returned
    numbers and re-verifies it in numpy (`Certificate.verify`); the
    solver's status is never trusted.

    Strictness: (L1) and (L2) are imposed as ``>= margin*scale*I`` and
    (L3) as ``<= -margin*scale*blkdiag(I_N, 0)`` with
    scale = max(1, ||A'_p||, ||C'_p||^2).  The last diagonal entry of
    (L3) on a lifted pair is f' W f (f the affine column of Ebar), which
    can only be <= 0, so (L3) carries no margin there: W may use the
    affine rows only through products of slacks of opposite sign (e.g. the
    two faces of a strip away from the origin), which is exactly the
    S-procedure information the affine rows carry.

    Objective (D9, not trace(M)): the corrected bound is
    sqrt(m) + (2/lam) max_p sum_k w_k g_pk with g_pk = ||M^½ B_k||,
    (B_k, w_k) in {(B'_2, ubar_sup), (C_c, c_bound_p), (B'_1, x2_sup)}.
    The g_pk are square roots of convex functions, so the bound itself is
    not convex in M.  With epigraph variables w_k^2 B_k' M B_k <= t_pk I
    (so w_k g_pk <= sqrt(t_pk)) and Cauchy-Schwarz over the four terms,
    bound <= 2 sqrt(m + (4/lam^2) sum_k t_pk), so we minimise
    tau >= sum_k t_pk + (lam/2)^2 m over all pairs: a convex (SDP)
    surrogate of the bound in the same units as its square.  It is scaled
    by the largest w_k^2 ||B_k||^2, and a trace(M)/N term with relative
    weight `OBJECTIVE_TRACE_WEIGHT` fixes directions of M that no gain
    sees.  (On the paper's Case 1 a majorise-minimise refinement of the
    exact sum of square roots improved the bound by < 0.01 %, so it is not
    done.)  The reported ``cert.bound`` is recomputed in numpy from the
    verified M.

    Parameters
    ----------
    joints : list of JointSystem
        One per admissible pair (a dict pair -> JointSystem also works).
    lam : float, optional
        Decay parameter lambda > 0.  None searches it: the feasibility
        limit lam_max is found by bisection (upper bracket 2 min_p of the
        decay rate -max Re eig(A'_p), expanded if the S-procedure makes it
        feasible), then a golden-section search minimises the corrected
        bound sqrt(m) + 2 dbar/lam (with S(0) = 0) on (0, lam_max), started
        from the bracket around the best point the bisection sampled
        (valid for a unimodal bound); the best
        *verified* certificate is returned, the log is ``cert.search``.
    solver : str, optional
        Solver name as the backend spells it: for picos (default
        "cvxopt"), one of ``picos.available_solvers()``; for cvxpy
        (default "CLARABEL" if installed, else "SCS"; case-insensitive),
        one of ``cvxpy.installed_solvers()`` that handles semidefinite
        constraints.
    structure : {"common", "per_pair"}
        One M for all pairs (default; needed by the error bounds along
        switching trajectories) or the paper's M_ij (see module docs).
    ubar_sup, x2_sup : float
        Expected sup ||u~_2|| and sup ||x_2||, the weights of the
        objective (c_sup_p is ``J_p.c_bound``).
    lam_range : (float, float), optional
        Restrict the search to [lo, hi] (hi is then the upper bracket).
    margin : float
        Strictness margin (`~ctrl_pwa.tolerances.LMI_MARGIN`), relative to
        the scale above.
    verbose : bool
        Print the search and the solver output.
    lam_rtol : float
        Relative width at which the search stops (`LAM_SEARCH_RTOL`).
    backend : {"picos", "cvxpy"}
        The modelling layer (`BACKENDS`).  Both state the same LMIs,
        margins and objective; the search and the verification are the
        same.  Use `cross_check` to compare the two on one problem.
    method : {"auto", "monolithic", "constraint_generation"}
        "monolithic" states every pair in one problem; "constraint_generation"
        solves a working set of pairs and checks the others with M fixed
        (`ctrl_pwa.constraint_generation`, cvxpy; common structure only);
        "auto" uses constraint generation from
        `~ctrl_pwa.constraint_generation.AUTO_MIN_PAIRS` pairs on.

    Returns
    -------
    Certificate

    Raises
    ------
    CertificateError
        Infeasible LMIs, solver failure or a failed re-verification; names
        the tightest pair (``.pair``) and its margin (``.margin``).
    ModelError, DimensionError
        Bad arguments (including an unknown backend) or joint systems.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.joint import JointSystem
    >>> from ctrl_pwa.certificate import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> cert.lam, cert.verify().ok, cert.m[(0, 0)]
    (1.0, True, 0.0)
    >>> try:
    ...     certify([J], lam=2.5)         # faster than the x_2 decay allows
    ... except Exception as err:
    ...     print(type(err).__name__, err.pair)
    CertificateError (0, 0)
    >>> other = certify([J], lam=1.0, backend="cvxpy")
    >>> other.backend, other.solver, other.verify().ok
    ('cvxpy', 'CLARABEL', True)
    >>> bool(abs(other.bound - cert.bound) <= 1e-4 * cert.bound)
    True
    """
    joints = _check_joints(joints, structure)
    backend, solver = _backend_solver(backend, solver)
    ubar_sup = _check_positive("ubar_sup", ubar_sup)
    x2_sup = _check_positive("x2_sup", x2_sup)
    margin = _check_positive("margin", margin)
    from . import constraint_generation as _cg
    if _cg.use_constraint_generation(method, joints, structure):
        return _cg.certify_search(joints, lam, solver if backend == "cvxpy"
                                  else None, ubar_sup, x2_sup, margin,
                                  lam_range, lam_rtol, verbose)
    lifted = _lifted_flags(joints, structure)
    args = (joints, lifted)
    kw = dict(structure=structure, ubar_sup=ubar_sup, x2_sup=x2_sup,
              margin=margin, solver=solver, verbose=verbose, backend=backend)

    if lam is not None:
        lam = _check_positive("lam", lam, allow_zero=False)
        cert, info = _attempt(*args, lam, **kw)
        if cert is None:
            _diagnose(joints, lifted, lam, structure, margin, solver, info,
                      backend)
        cert.search = [(lam, cert.bound)]
        return cert

    return _search(joints, lifted, lam_range, lam_rtol, kw)


def _rdiff(a, b):
    """Symmetric relative difference |a - b| / max(|a|, |b|) (0 if both
    are 0, nan if either is missing)."""
    if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)):
        return float("nan")
    den = max(abs(a), abs(b))
    return 0.0 if den == 0 else abs(a - b) / den


def _objective_value(cert):
    """The certify objective (the convex D9 surrogate, see `certify`)
    evaluated in numpy at the certificate's numbers: (tau + w trace(M)/N)
    / wscale with tau = max_p sum_k w_k^2 ||M^½ B_k||^2 + (lam/2)^2 m_p,
    i.e. the optimal value of the SDP when the numbers are optimal."""
    wscale, tau = 0.0, 0.0
    N = None
    for p in cert.pairs:
        J = cert.joints[p]
        N = J.N
        M = np.asarray(cert.M[p], dtype=float)
        tp = 0.0
        for B, w in _terms(J, cert.ubar_sup, cert.x2_sup):
            tp += w ** 2 * float(np.linalg.eigvalsh(B.T @ M @ B).max())
            wscale = max(wscale, w ** 2 * _norm2(B) ** 2)
        if cert.lifted[p]:
            tp += (cert.lam / 2.0) ** 2 * float(cert.m[p])
        tau = max(tau, tp)
    wscale = wscale if wscale > 0 else 1.0
    Ms = [cert.M[cert.pairs[0]]] if cert.structure == "common" else \
        [cert.M[p] for p in cert.pairs]
    trM = sum(float(np.trace(np.asarray(X, dtype=float))) for X in Ms)
    return (tau + OBJECTIVE_TRACE_WEIGHT * wscale * trM / N) / wscale


@dataclass
class CrossCheckReport:
    """Outcome of `cross_check`: one certificate problem (paper eqs.
    (LMI_M)/(LMI_Mij), (LMI_stable)/(LMI_stable_ij) at one lambda) solved
    by two modelling backends / solvers, each result re-verified in numpy.

    Attributes
    ----------
    lam : float
        The lambda both problems were solved at (the reference's).
    backends, solvers : tuple of str
        ``(reference, check)``.
    certificates : tuple
        ``(reference Certificate, checking Certificate or None)``; None
        when the checking backend raised `CertificateError`.
    reports : tuple
        The two `VerificationReport` (the second None with the
        certificate).
    bounds : tuple of float
        ``cert.bound`` of each (the corrected D9 bound, nan if missing).
    objectives : tuple of float
        The certify objective recomputed in numpy from each certificate's
        numbers (the optimal value of the same convex SDP, so two correct
        solvers agree on it up to their tolerances).
    solve_times : tuple of float
        Seconds of each successful solve (informative only).
    rtol : float
        The agreement tolerance (`CROSS_CHECK_RTOL`).
    error : str or None
        The message of the checking backend's `CertificateError`, if any.
    bound_rdiff, objective_rdiff : float
        ``abs(a - b) / max(abs(a), abs(b))`` of the bounds and of the
        objectives (nan if a certificate is missing).
    verified : tuple of bool
        Whether each certificate passes `Certificate.verify`.
    agree : bool
        Both verified and ``objective_rdiff <= rtol``.  Also the truth
        value of the report.

    Notes
    -----
    Agreement is judged on the objective, not on the bound.  The objective
    is the optimal value of a convex problem, which is unique, so two
    correct solvers must agree on it.  The bound is a nonconvex function
    of the optimal M, and M need not be unique: with
    ``structure="per_pair"`` the pairs that do not attain the max in the
    objective are held only by the small trace term.  Both bounds are
    valid, because each certificate is verified, but they can differ by
    much more than the solver tolerance (on the paper's Case 2 at lam = 1,
    1.2e-2 with per-pair M against about 1e-5 with the common M).
    ``bound_rdiff`` is therefore reported but not judged.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.joint import JointSystem
    >>> from ctrl_pwa.certificate import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> rep = certify([J], lam=1.0).cross_check()
    >>> rep.backends, rep.verified, rep.agree
    (('picos', 'cvxpy'), (True, True), True)
    """

    lam: float
    backends: tuple
    solvers: tuple
    certificates: tuple
    reports: tuple
    bounds: tuple
    objectives: tuple
    solve_times: tuple
    rtol: float
    error: object = None
    bound_rdiff: float = field(init=False)
    objective_rdiff: float = field(init=False)
    verified: tuple = field(init=False)
    agree: bool = field(init=False)

    def __post_init__(self):
        self.bound_rdiff = _rdiff(*self.bounds)
        self.objective_rdiff = _rdiff(*self.objectives)
        self.verified = tuple(bool(r is not None and r.ok)
                              for r in self.reports)
        self.agree = bool(all(self.verified)
                          and self.objective_rdiff <= self.rtol)

    def __bool__(self):
        return self.agree

    def __str__(self):
        lines = [f"cross-check at lam={self.lam:.6g}"]
        for k in range(2):
            be, so = self.backends[k], self.solvers[k]
            if self.certificates[k] is None:
                lines.append(f"  {be:>6} ({so}): no certificate")
                continue
            lines.append(
                f"  {be:>6} ({so}): verified "
                f"{'yes' if self.verified[k] else 'NO'}, bound "
                f"{self.bounds[k]:.8g}, objective {self.objectives[k]:.8g}, "
                f"solve {self.solve_times[k]:.3g} s")
        if self.error is not None:
            lines.append(f"  error: {self.error}")
        lines.append(f"  relative difference: objective "
                     f"{self.objective_rdiff:.2e} (rtol {self.rtol:g}), "
                     f"bound {self.bound_rdiff:.2e} -> "
                     f"{'agree' if self.agree else 'DISAGREE'}")
        return "\n".join(lines)


def cross_check(joints_or_cert, lam=None, backend=None, solver=None,
                rtol=CROSS_CHECK_RTOL, **certify_options):
    """Solve one certificate problem with a second modelling backend and
    solver, and compare (paper eqs. (LMI_M)/(LMI_Mij),
    (LMI_stable)/(LMI_stable_ij); SPEC section 5).

    The reference certificate is re-verified in numpy, the same LMIs are
    stated again with ``backend`` at the reference's lambda, structure,
    weights and margin, solved, and verified in numpy too.  Agreement means
    both certificates verify and their certify objectives (the optimal
    value of the convex problem, recomputed in numpy) agree within
    ``rtol``.  The relative difference of the corrected bounds is reported
    too, but not judged; see `CrossCheckReport`.  A failure of the
    checking backend is reported (``error``), not raised.
    ``cert.cross_check()`` is the same as ``cross_check(cert)``.

    Parameters
    ----------
    joints_or_cert : Certificate or list of JointSystem
        A certificate (its lambda and options are used), or joint systems,
        which are first certified at ``lam`` (None searches it) with the
        backend that is *not* ``backend`` (picos when ``backend`` is None),
        its default solver and ``certify_options``.
    lam : float, optional
        Only with joint systems; with a certificate it must be None or the
        certificate's lambda.
    backend : {"picos", "cvxpy"}, optional
        The checking backend; default the one the reference did not use.
    solver : str, optional
        The checking backend's solver (default: that backend's default).
    rtol : float
        Relative agreement tolerance (`CROSS_CHECK_RTOL`).
    **certify_options
        Only with joint systems: passed to `certify` for the reference
        (structure, ubar_sup, x2_sup, margin, lam_range, lam_rtol).

    Returns
    -------
    CrossCheckReport

    Raises
    ------
    ModelError
        Bad arguments (unknown backend, lam different from the
        certificate's, options given with a certificate).
    CertificateError
        Unavailable solver, or the reference cannot be certified (joint
        systems only).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.joint import JointSystem
    >>> from ctrl_pwa.certificate import cross_check
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> rep = cross_check([J], lam=1.0)
    >>> rep.agree, rep.backends, bool(rep.objective_rdiff <= rep.rtol)
    (True, ('picos', 'cvxpy'), True)
    """
    if backend is not None and backend not in BACKENDS:
        raise ModelError(f"cross_check: backend must be one of {BACKENDS}, "
                         f"got {backend!r}.")
    if isinstance(joints_or_cert, Certificate):
        ref = joints_or_cert
        if certify_options:
            raise ModelError(
                "cross_check: with a certificate the options are the "
                f"certificate's; got {sorted(certify_options)}. Pass the "
                "joint systems instead, or certify with those options first.")
        if lam is not None and float(lam) != float(ref.lam):
            raise ModelError(
                f"cross_check: lam={lam!r} differs from the certificate's "
                f"lam={ref.lam!r}; the check re-solves at the certificate's "
                "lam (pass lam=None).")
    else:
        ref_backend = "cvxpy" if backend == "picos" else "picos"
        ref = certify(joints_or_cert, lam=lam, backend=ref_backend,
                      **certify_options)
    if backend is None:
        backend = BACKENDS[1] if ref.backend == BACKENDS[0] else BACKENDS[0]
    backend, solver = _backend_solver(backend, solver)
    ref_report = ref.verify(raise_on_failure=False)
    try:
        chk = certify(ref.joints, lam=ref.lam, solver=solver,
                      structure=ref.structure, ubar_sup=ref.ubar_sup,
                      x2_sup=ref.x2_sup, margin=ref.margin, backend=backend)
        chk_report, error = chk.verify(raise_on_failure=False), None
    except CertificateError as err:
        chk, chk_report, error = None, None, str(err)
    certs = (ref, chk)
    return CrossCheckReport(
        lam=float(ref.lam), backends=(ref.backend, backend),
        solvers=(ref.solver, solver), certificates=certs,
        reports=(ref_report, chk_report),
        bounds=tuple(float("nan") if c is None else float(c.bound)
                     for c in certs),
        objectives=tuple(float("nan") if c is None else _objective_value(c)
                         for c in certs),
        solve_times=tuple(float("nan") if c is None else float(c.solve_time)
                          for c in certs),
        rtol=float(rtol), error=error)


def _search(joints, lifted, lam_range, lam_rtol, kw):
    verbose = kw["verbose"]
    log = []
    best = [None]
    last_fail = [None, None]

    def evaluate(lam):
        cert, info = _attempt(joints, lifted, lam, **kw)
        log.append((float(lam), None if cert is None else cert.bound))
        if verbose:
            print(f"certify: lam={lam:.6g} -> "
                  f"{'infeasible' if cert is None else cert.bound}")
        if cert is None:
            last_fail[0], last_fail[1] = lam, info
            return None
        if best[0] is None or cert.bound < best[0].bound:
            best[0] = cert
        return cert

    if lam_range is not None:
        try:
            lo_b, hi_b = (float(v) for v in lam_range)
        except (TypeError, ValueError):
            raise ModelError("certify: lam_range must be (lo, hi), got "
                             f"{lam_range!r}.") from None
        if not (np.isfinite(hi_b) and 0 <= lo_b < hi_b):
            raise ModelError("certify: lam_range must satisfy 0 <= lo < hi "
                             f"< inf, got {lam_range!r}.")
        expand = False
    else:
        rate = min(_decay(J) for J in joints.values())
        lo_b, hi_b = 0.0, (2.0 * rate if rate > 0 else 1.0)
        expand = True
    # 1. feasibility limit
    lo, hi = lo_b, hi_b
    top = evaluate(hi)
    if top is not None:
        lam_max = hi
        for _ in range(3 if expand else 0):   # S-procedure may allow more
            if evaluate(2.0 * lam_max) is None:
                break
            lam_max *= 2.0
        hi = lam_max
    else:
        found = False
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if evaluate(mid) is not None:
                lo, found = mid, True
            else:
                hi = mid
            if found and hi - lo <= lam_rtol * hi:
                break
            if not found and hi <= 1e-6 * hi_b:
                break
        if not found:
            lam_f, info = last_fail
            _diagnose(joints, lifted, lam_f, kw["structure"], kw["margin"],
                      kw["solver"], info, kw["backend"])
        lam_max = lo
    # 2. golden section on (lo_b, lam_max)
    cache = {float(lv): b for lv, b in log}

    def f(lam):
        if lam not in cache:
            c = evaluate(lam)
            cache[lam] = None if c is None else c.bound
        b = cache[lam]
        return np.inf if b is None else b

    # For a unimodal bound the minimiser lies between the neighbours of the
    # best point sampled so far, so the bisection's samples narrow the
    # bracket before the golden section starts.
    pts = sorted((lv, bv) for lv, bv in cache.items()
                 if bv is not None and lo_b < lv <= lam_max)
    a, b = lo_b, lam_max
    if pts:
        k = min(range(len(pts)), key=lambda q: pts[q][1])
        a = pts[k - 1][0] if k > 0 else lo_b
        b = pts[k + 1][0] if k + 1 < len(pts) else lam_max
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    while b - a > lam_rtol * lam_max:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
    cert = best[0]
    cert.search = log
    cert.lam_max = float(lam_max)
    return cert
