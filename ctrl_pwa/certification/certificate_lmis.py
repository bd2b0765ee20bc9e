"""The constant data of a certificate's LMIs (L1)-(L3) (paper eqs. (14),
(15), reduced on cone cells by decision D7): `lmi_matrices` and
`LMIMatrices`, the balancing congruence of these matrices, how well scaled
a pair's data are (the verifier judges a balancing by it), and the norms
the checks use.  Trusted: part of the kernel of
`ctrl_pwa.certification.certificate`.
"""

from dataclasses import dataclass

import numpy as np

from ..config import get_default

__all__ = ["LMIMatrices", "lmi_matrices"]


@dataclass(frozen=True)
class LMIMatrices:
    """The constant matrices of one pair's LMIs, in the dimension the
    certificate uses for that pair (N on reduced cone pairs, N + 1 when
    lifted).  Paper eqs. (14), (15).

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
    >>> from ctrl_pwa.certification.certificate_lmis import LMIMatrices
    >>> LMIMatrices(np.eye(2), np.eye(2), np.eye(2), np.eye(2), False).lifted
    False
    """

    A: np.ndarray
    C: np.ndarray
    E: np.ndarray
    Lam: np.ndarray
    lifted: bool


def sym_sqrt(X):
    """Symmetric PSD square root (negative eigenvalues clipped to 0)."""
    X = 0.5 * (X + X.T)
    w, V = np.linalg.eigh(X)
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def norm2(X):
    """The spectral norm of ``X`` (0 for an empty matrix)."""
    return float(np.linalg.norm(X, 2)) if np.size(X) else 0.0


def maxabs(X):
    return float(np.max(np.abs(X))) if X.size else 0.0


def lmi_matrices(J, lam, lifted):
    """The constant matrices of one pair's LMIs (L1)-(L3) (paper eqs.
    (14), (15); reduced on cone cells by decision D7).

    Parameters
    ----------
    J : JointSystem
        The pair's joint system.
    lam : float
        The decay parameter lambda.
    lifted : bool
        Keep the affine row and column (Abar, Cbar, Ebar, N + 1) or drop
        them (A', C', Ebar[:, :N], N).

    Returns
    -------
    LMIMatrices

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.certificate_lmis import lmi_matrices
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
    ...                 np.array([[1.0], [0.0]]), np.array([[-1.0], [1.0]]),
    ...                 np.array([[1.0, 0.0]]), np.array([[1.0, 1, -1]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> lmi_matrices(J, 1.0, True).Lam.tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
    """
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


def pair_scale(J):
    """Largest |entry| of a pair's joint data A'_p, B1_p, B2_p, C'_p: the
    reference against which `significant_entries` recognises rounding noise."""
    return max(maxabs(np.asarray(X, dtype=float))
               for X in (J.A_prime, J.B1, J.B2, J.C_prime))


def significant_entries(X, scale=None):
    """Indices of the entries of X that are not rounding noise: larger
    than ``defaults["certificate.balance_zero_rtol"]`` times ``scale``,
    the largest entry of the pair's joint data (`pair_scale`; default:
    max |X|).

    The reference is the pair, not X alone: a matrix that is nothing but
    rounding noise (B1 = B R - P G ~ 1e-15 when the abstraction's input
    matches the concrete one exactly) must count as zero, not as data
    whose "scale" the balancing should equalise (that dragged the joint
    state of the two-link arm to factors ~1e-13 and the solver failed).
    """
    X = np.abs(np.asarray(X, dtype=float))
    if not X.size:
        return tuple(() for _ in range(X.ndim))
    ref = X.max() if scale is None else max(float(scale), X.max())
    return np.nonzero(X > get_default("certificate.balance_zero_rtol")
                      * ref)


def scale_spread(joints, balance):
    """How badly scaled the (balanced) data are: the ratio of the largest
    to the smallest significant |entry| (not rounding noise, see
    `significant_entries`) of A'_p, B_p and C'_p over all pairs,
    after the balancing omega = T omega_s when there is one."""
    T = np.ones(next(iter(joints.values())).N) if balance is None \
        else np.asarray(balance, dtype=float)
    stacked = _scale_spread_stacked(joints, T)
    if stacked is not None:
        return stacked
    vals = []
    for J in joints.values():
        scale = pair_scale(J)          # noise is judged on the user's data
        for X, Xs in ((J.A_prime, lambda X: X / T[:, None] * T[None, :]),
                      (J.C_prime, lambda X: X * T[None, :]),
                      (J.B1, lambda X: X / T[:, None]),
                      (J.B2, lambda X: X / T[:, None])):
            X = np.asarray(X, float)
            a = np.abs(Xs(X)[significant_entries(X, scale)])
            if a.size:
                vals += [a.min(), a.max()]
    return max(vals) / min(vals) if vals else 1.0


def _scale_spread_stacked(joints, T):
    """`scale_spread` of joints whose A'_p, C'_p, B1_p, B2_p have one
    shape each, from stacks: the largest and smallest significant |entry|
    over all pairs are the max and min of the per-matrix extremes the
    loop collects, and every entry is formed by the same elementwise
    operations, so the ratio is the loop's, bit for bit (None when the
    shapes differ: the loop then runs)."""
    Js = list(joints.values())
    try:
        stacks = [np.array([np.asarray(getattr(J, name), dtype=float)
                            for J in Js]) for name in
                  ("A_prime", "C_prime", "B1", "B2")]
    except ValueError:                      # ragged: shapes differ
        return None
    if any(X.dtype == object or X.ndim != 3 for X in stacks):
        return None
    absx = [np.abs(X) for X in stacks]
    # pair_scale: the largest |entry| of the pair's four matrices
    scale = np.max([a.max(axis=(1, 2)) if a[0].size else
                    np.zeros(len(Js)) for a in absx], axis=0)
    cut = get_default("certificate.balance_zero_rtol") * scale
    lo, hi = np.inf, -np.inf
    scaled = (lambda X: X / T[:, None] * T[None, :], lambda X: X * T[None, :],
              lambda X: X / T[:, None], lambda X: X / T[:, None])
    for X, a, Xs in zip(stacks, absx, scaled):
        if not a[0].size:
            continue
        # significant_entries: |X| > rtol * max(scale, max|X|) = rtol * scale
        sel = np.abs(Xs(X))[a > cut[:, None, None]]
        if sel.size:
            lo, hi = min(lo, sel.min()), max(hi, sel.max())
    return float(hi / lo) if np.isfinite(hi) else 1.0


def balanced_matrices(mats, T):
    """The LMI matrices of the balanced problem: Tb^-1 A Tb, C Tb, E Tb
    with Tb = T (reduced) or blkdiag(T, 1) (lifted); Lam is diagonal and
    unchanged.  (L1)-(L3) of the balanced problem are the congruences by
    Tb of the original ones."""
    tb = np.append(T, 1.0) if mats.lifted else T
    return LMIMatrices(mats.A / tb[:, None] * tb[None, :],
                       mats.C * tb[None, :], mats.E * tb[None, :],
                       mats.Lam, mats.lifted)
