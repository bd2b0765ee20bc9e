"""Directed rounding in round-to-nearest float64 arithmetic, and the
a-priori error bounds of float sums and products (Higham): Step 1 of the
floating-point proof of a certificate (`ctrl_pwa.certification.proof`,
which states the theorem).  Trusted: part of the proof kernel.

Every helper returns a float (or array) that is >= the exact real result
it bounds (``down_float``: <=), using only correctly rounded operations
and `numpy.nextafter` / `math.nextafter`; none switches the rounding mode.
"""

import math

import numpy as np

from ..errors import CertificateError

__all__ = []


#: Unit roundoff of float64 (round to nearest).
UNIT = 2.0 ** -53


#: Underflow unit: the smallest positive subnormal float64.
ETA = 2.0 ** -1074


_INF = np.inf


#: 1 + 4u, exactly representable.
_UPF = 1.0 + 4.0 * UNIT


def up_bound(x):
    """For x >= 0 the correctly rounded result of ONE operation (or any
    float standing for a nonnegative real y with y <= x (1 + 2u) +
    eta / 2): a float >= the exact value.  Computed as fl(fl(x (1 + 4u))
    + eta): for a normal x, fl(x (1 + 4u)) >= x (1 + 4u) / (1 + u) >=
    x (1 + 2u) >= y; for a subnormal x the exact value is <= x + eta / 2
    and fl(... + eta) >= x + eta (monotone rounding, x + eta exact).
    Cheaper than `numpy.nextafter` (which `down_float` uses for signed values).
    Only for NONNEGATIVE arrays."""
    return x * _UPF + ETA


def down_float(x):
    """The float just below a correctly rounded result: <= the exact one."""
    return np.nextafter(x, -_INF)


def up_float(x):
    """Python-float version of `up_bound`."""
    return math.nextafter(float(x), math.inf)


def next_up(x):
    """The float just above ``x`` (`math.nextafter` towards +inf): for the
    correctly rounded result x of ONE floating-point operation, a float
    >= the exact result.  How the bounds of a certificate are evaluated
    rounded up (an extension beyond the paper, issue 19).

    Parameters
    ----------
    x : float

    Returns
    -------
    float

    Examples
    --------
    >>> from ctrl_pwa.certification.proof_rounding import next_up
    >>> next_up(1.0) - 1.0 == 2.0 ** -52
    True
    """
    return up_float(x)


def gamma_bound(k):
    """An upper bound of gamma_k = k u / (1 - k u) (k u < 1/2)."""
    k = int(k)
    if k <= 0:
        return 0.0
    if k * UNIT >= 0.25:
        raise CertificateError(f"dimension {k} too large for the proof")
    # k*UNIT is exact; 1 - k*UNIT and the quotient round once each:
    # (1 + u)^2 <= 1 + 4u, and one nextafter for the product itself
    return up_float(up_float((k * UNIT) / (1.0 - k * UNIT)) * (1.0 + 4.0 * UNIT))


def inv1m_bound(g):
    """An upper bound of 1 / (1 - g) for 0 <= g < 1/2."""
    return up_float(up_float(1.0 / (1.0 - g)) * (1.0 + 4.0 * UNIT))


def up_bound_inplace(x):
    """`up_bound` in place on a temporary array x (returns x)."""
    np.multiply(x, _UPF, out=x)
    np.add(x, ETA, out=x)
    return x


def ub_matmul(A, B, k):
    """Upper bound of the exact product A @ B of NONNEGATIVE float
    arrays (inner dimension k): (fl(A B) + k eta) / (1 - gamma_k)."""
    P = np.matmul(A, B)
    P += k * ETA
    up_bound_inplace(P)
    P *= inv1m_bound(gamma_bound(k))
    return up_bound_inplace(P)


def ub_sum(X, axis, k):
    """Upper bound of the exact sum of k NONNEGATIVE floats along axis
    (additions do not underflow): fl(sum) / (1 - gamma_k)."""
    return up_bound_inplace(np.sum(X, axis=axis) * inv1m_bound(gamma_bound(k)))


def ub_lin(terms, const=0.0):
    """Upper bound of sum_i c_i t_i + const for nonnegative float
    constants c_i, nonnegative float arrays t_i and a float const >= 0.

    With m terms the float evaluation s_hat (each product rounded once,
    then m - 1 additions, which do not underflow) satisfies
    fl(c t) >= c t (1 - u) - eta / 2 and so
    sum c_i t_i <= s_hat / (1 - u)^m + m eta <= s_hat (1 + 2 m u) + m eta.
    Returned: up(fl(fl(s_hat F) + (m + 1) eta + const)) with
    F = (1 + 2 m u)(1 + 4 u) rounded up, so that fl(s_hat F) >=
    s_hat (1 + 2 m u) - eta / 2; the last addition is covered by `up_bound`."""
    m = len(terms)
    c0, t0 = terms[0]
    acc = np.multiply(t0, c0) if c0 != 1.0 else np.array(t0, dtype=float)
    for c, t in terms[1:]:
        if c == 1.0:
            acc += t
        else:
            acc += np.multiply(t, c)
    # (m + 4): a t_i may itself be a float sum of up to 4 nonnegative terms
    F = up_float(up_float(1.0 + 2.0 * (m + 4) * UNIT) * (1.0 + 4.0 * UNIT))
    acc *= F
    acc += up_float((m + 1) * ETA + const)
    return up_bound_inplace(acc)


def _radd(*terms):
    """Upper bound of the exact sum of nonnegative float arrays."""
    return ub_lin([(1.0, t) for t in terms])


def _rmul(a, b):
    """Upper bound of the exact product of nonnegative floats."""
    return up_bound(np.multiply(a, b))


def mirror_upper(X):
    """The exactly symmetric matrix with the upper triangle of X."""
    D = X.shape[-1]
    iu = np.triu(np.ones((D, D), dtype=bool))
    return np.where(iu, X, np.swapaxes(X, -1, -2))


def nonzero_mask(X):
    return (X != 0).astype(float)
