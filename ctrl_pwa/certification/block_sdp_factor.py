"""The factorisation of the Schur complement of
`ctrl_pwa.certification.block_sdp` near the optimum (an extension beyond
the paper; see ``docs/scale.md``, "The master problem").

The Schur complement H of the interior-point method is positive definite
in exact arithmetic, but its condition number grows like 1/mu^2 on
degenerate masters: on the 200x12 grid instance of the benchmark family
(seed 17, cond 1) it reached 1e16 at mu = 1e-7 (relative gap 2e-5), its
smallest eigenvectors being directions of M that no active constraint
pins down (only the trace regulariser does).  There Cholesky failed
(rounding made H indefinite), the LU factor of the indefinite matrix gave
a direction along which no step was possible (step lengths 0.000), the
method stopped as "stalled" just above ``accept`` and every round of that
certify ran on Clarabel.

`regularised_factor` factors H + delta diag(H) for the smallest delta of
`_SHIFTS` for which Cholesky succeeds.  The caller's iterative refinement
goes through the true operator, so the shift only preconditions: the
direction solves the unshifted system to the refinement's accuracy.
Measured on that master: 31 iterations to a relative gap of 9e-7
("inaccurate", below ``accept``) with delta = 1e-14 at the last six
iterations, instead of the stall at 25.

Examples
--------
A matrix made indefinite by rounding (one eigenvalue -1e-17 of a unit
matrix) is factored with the first shift:

>>> import numpy as np
>>> from ctrl_pwa.certification.block_sdp_factor import regularised_factor
>>> H = np.array([[1.0, 1.0], [1.0, 1.0 - 1e-16]])
>>> f = regularised_factor(H, (np.arange(2), []))
>>> f.shift > 0 and f.kind == "cho"
True
"""

import logging

import numpy as np
import scipy.linalg as sla

from .sdp_linalg import (ARROW_MIN_LOCALS, ArrowFactor, ScaledFactor,
                         dense_factor, unit_scale)

# Internal to block_sdp (reached by module path, as sdp_linalg).
__all__ = []

#: Relative diagonal shifts tried when H itself is not positive definite
#: to rounding (ratios of diag(H); the smallest that factors is used).
#: 1e-14 sufficed on every master measured (the grid instance above);
#: beyond 1e-10 the refinement no longer recovers the direction (measured:
#: a constant shift of 1e-10 stalled at 56-76 iterations), and LU on the
#: unshifted H is the last resort, as before.
_SHIFTS = (1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10)

logger = logging.getLogger(__name__)


def _cholesky(H, structure):
    """The Cholesky factor of `sdp_linalg.factor_schur` (by block
    elimination when there are many local variables, else dense) without
    its fallbacks: LinAlgError when H is not positive definite to
    rounding.  (Measured on the grid master: falling back from a failed
    block elimination to the dense Cholesky of the unshifted H, as
    factor_schur does, stalled the second round at 26 iterations; the
    shifted block elimination solved it.)"""
    glob, comps = structure
    if sum(c.size for c in comps) >= ARROW_MIN_LOCALS:
        return ArrowFactor(H, glob, comps)
    d = unit_scale(H)
    return ScaledFactor(sla.cho_factor(H / d[:, None] / d[None, :],
                                       check_finite=False), d, "cho")


def regularised_factor(H, structure):
    """A factor that solves (approximately) H x = b: Cholesky of H, else
    of H + delta diag(H) for the smallest delta of `_SHIFTS` that
    factors, else `sdp_linalg.dense_factor` (LU).  The returned object
    has ``solve`` and ``shift`` (the delta used, 0 for none).

    Parameters
    ----------
    H : ndarray (n, n)
        The Schur complement.
    structure : tuple
        ``(global indices, components)`` of `CongruenceSDP._components`.

    Returns
    -------
    ScaledFactor or ArrowFactor

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.block_sdp_factor import \\
    ...     regularised_factor
    >>> f = regularised_factor(np.eye(2) * 4.0, (np.arange(2), []))
    >>> f.shift, f.solve(np.array([4.0, 8.0])).tolist()
    (0.0, [1.0, 2.0])
    """
    if not np.all(np.isfinite(H)):
        raise np.linalg.LinAlgError("Schur complement not finite")
    dg = np.diag(np.diag(H))
    for delta in (0.0,) + _SHIFTS:
        try:
            f = _cholesky(H if delta == 0.0 else H + delta * dg, structure)
        except np.linalg.LinAlgError:
            continue
        if delta:
            logger.debug("block_sdp: Schur complement shifted by %.0e diag",
                         delta)
        f.shift = delta
        return f
    f = dense_factor(H)
    f.shift = 0.0
    return f
