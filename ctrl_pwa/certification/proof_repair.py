"""The repair of a certificate whose raw proof fails by rounding: M, m
scaled up and the multipliers down by tiny factors until the proof passes
(`repair_certificate`; an extension beyond the paper, issue 19).
Trusted: part of the proof kernel (the repaired certificate is proven like
any other).
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import CertificateError
from .proof_rounding import up_float

__all__ = ["repair_certificate", "RepairInfo", "REPAIR_LADDER"]


#: The (eps, eta) tried in turn by `repair_certificate`.
REPAIR_LADDER = ((1e-12, 1e-12), (1e-11, 1e-11), (1e-10, 1e-10),
                 (1e-9, 1e-9), (1e-8, 1e-8), (1e-7, 1e-7), (1e-6, 1e-6))


@dataclass(frozen=True)
class RepairInfo:
    """What `repair_certificate` did (an extension beyond the paper: the
    LMIs of paper eqs. (14), (15) made provable by a small scaling).

    Attributes
    ----------
    eps, eta : float
        M, m, W scaled by (1 + eps), lambda by (1 - eta); 0 when the raw
        certificate was proven.
    growth_limit : float
        sqrt(1 + eps) / (1 - eta), the largest possible growth of the
        precision.
    precision_before, precision_after : float
        The float `Certificate.precision_estimate` before and after.
    tried : int
        How many rungs of the ladder were tried.
    report : ProofReport
        The proof of the returned certificate.

    Examples
    --------
    >>> from ctrl_pwa.certification.proof_repair import RepairInfo
    >>> RepairInfo(0.0, 0.0, 1.0, 1.0, 1.0, 0, None).growth_limit
    1.0
    """

    eps: float
    eta: float
    growth_limit: float
    precision_before: float
    precision_after: float
    tried: int
    report: object


def _repaired(cert, eps, eta):
    Ms, Us, Ws, ms = {}, {}, {}, {}
    cache = {}
    for p in cert.pairs:
        J = cert.joints[p]
        N = J.N
        key = id(cert.M[p])
        if key not in cache:
            M = np.array(cert.M[p], dtype=float)
            cache[key] = (1.0 + eps) * (0.5 * (M + M.T))
        Ms[p] = cache[key]
        ms[p] = (1.0 + eps) * float(cert.m[p])
        U = np.array(cert.U[p], dtype=float)
        W = np.array(cert.W[p], dtype=float)
        U = np.clip(0.5 * (U + U.T), 0.0, None)
        W = np.clip(0.5 * (W + W.T), 0.0, None)
        g = np.asarray(J.Ebar, float)[:, N]
        aff = g != 0
        if not cert.lifted[p]:
            U[aff, :] = 0.0
            U[:, aff] = 0.0
            W[aff, :] = 0.0
            W[:, aff] = 0.0
        elif np.any(aff) and not (np.any(g > 0) and np.any(g < 0)):
            # same-sign affine rows: (L3)'s last diagonal -f'Wf <= 0
            # forces W to vanish there (docs/scale.md)
            W[aff, :] = 0.0
            W[:, aff] = 0.0
        Us[p] = U
        Ws[p] = (1.0 + eps) * W
    lam = (1.0 - eta) * float(cert.lam)
    pl = None if cert.pair_lam is None else {
        p: (1.0 - eta) * float(v) for p, v in cert.pair_lam.items()}
    if pl is not None:
        lam = min(lam, min(pl.values()))
    new = dataclasses.replace(cert, M=Ms, m=ms, U=Us, W=Ws, lam=lam,
                              pair_lam=pl,
                              status=f"{cert.status}; repaired "
                                     f"(eps={eps:g}, eta={eta:g})")
    try:
        new = dataclasses.replace(new, bound=new.precision_estimate())
    except Exception:                      # noqa: BLE001 - informative only
        pass
    return new


def repair_certificate(cert, *, ladder=REPAIR_LADDER, return_info=False,
                       prove=None):
    """A certificate that is proven: ``cert`` itself when its raw proof
    passes, else a NEW one with M, m, W scaled by (1 + eps), U and W
    symmetrised and clipped at 0, W (and U on reduced pairs) zeroed on the
    affine rows the LMIs require (reduced pairs; lifted cells whose affine
    rows have one sign) and lambda (and every lambda_p) scaled by
    (1 - eta), for the first (eps, eta) of ``ladder`` that proves (an
    extension beyond the paper, issue 19).

    Why it works: (L1) and (L2) gain eps Mbar; (L3) becomes (1 + eps)
    times itself plus (1 + eps) eta lambar Mbar, a margin on the state
    block; the precision grows by at most sqrt(1 + eps) / (1 - eta).

    Parameters
    ----------
    cert : Certificate
    ladder : sequence of (eps, eta)
        Default `REPAIR_LADDER`, 1e-12 ... 1e-6.
    return_info : bool
        Also return a `RepairInfo`.
    prove : callable, optional
        ``prove(cert) -> ProofReport``, the proof of each candidate;
        default ``prove_certificate(cert, raise_on_failure=False,
        bounds=False)``.  ``certify(client=...)`` passes the same proof
        run in parts on a Dask cluster (`proof_parts`), row for row the
        same report.

    Returns
    -------
    Certificate or (Certificate, RepairInfo)

    Raises
    ------
    CertificateError
        When no rung proves; names the pair and the LMI.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> from ctrl_pwa.certification.proof_repair import repair_certificate
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert, info = repair_certificate(certify([J], lam=1.0),
    ...                                 return_info=True)
    >>> info.eps, info.growth_limit
    (0.0, 1.0)
    """
    if prove is None:
        # Certificate.prove caches a passed proof in the (immutable)
        # certificate; a client's proof (cluster_proof) is not cached, so
        # the first bound proves once more in process
        def prove(c):
            return c.prove(raise_on_failure=False, bounds=False)
    rep = prove(cert)
    try:
        before = float(cert.precision_estimate())
    except Exception:                      # noqa: BLE001 - informative only
        before = float("nan")
    if rep.ok:
        info = RepairInfo(0.0, 0.0, 1.0, before, before, 0, rep)
        return (cert, info) if return_info else cert
    last = rep
    for k, (eps, eta) in enumerate(ladder, start=1):
        new = _repaired(cert, float(eps), float(eta))
        last = prove(new)
        if last.ok:
            info = RepairInfo(float(eps), float(eta),
                              up_float(math.sqrt(1.0 + eps) / (1.0 - eta)),
                              before, float(new.bound), k, last)
            return (new, info) if return_info else new
    bad = last.failures[0]
    raise CertificateError(
        f"certificate not proven and not repairable: pair {bad.pair}, "
        f"{bad.lmi} still fails after scaling M, m, W by 1 + {ladder[-1][0]:g}"
        f" and lambda by 1 - {ladder[-1][1]:g} ({bad.detail}); certify again "
        "with a larger margin or a smaller lam.", pair=bad.pair)
