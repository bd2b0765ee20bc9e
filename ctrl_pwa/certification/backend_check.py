"""`cross_check`: one certificate problem solved by two backends, UNTRUSTED.

`cross_check` states the LMIs of a certificate again with the other
modelling backend of `ctrl_pwa.certification.lmi` (picos / cvxpy) and solver, and
compares the two answers.  It is a test of the solver side, not part of
soundness: both certificates are verified by the trusted numpy check
`~ctrl_pwa.certification.certificate.Certificate.verify` either way.
"""

from dataclasses import dataclass, field

import numpy as np

from .certificate import Certificate
from .certificate_lmis import norm2
from ..config import get_default
from ..errors import CertificateError, ModelError, reject_unknown_keywords
from .solve import certify
from .lmi import BACKENDS, OBJECTIVE_TRACE_WEIGHT, backend_solver, lmi_terms

__all__ = ["CrossCheckReport", "cross_check"]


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
        # per-pair rates: the gain terms weighted (lam / lam_p)^2 as in
        # ctrl_pwa.certification.lmi._state
        wp = (1.0 if cert.pair_lam is None
              else (cert.lam / float(cert.pair_lam[p])) ** 2)
        for B, w in lmi_terms(J, cert.ubar_sup, cert.x2_sup):
            tp += wp * w ** 2 * float(np.linalg.eigvalsh(B.T @ M @ B).max())
            wscale = max(wscale, w ** 2 * norm2(B) ** 2)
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
    (14)/(25), (15)/(26) at one lambda) solved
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
        The agreement tolerance (`~ctrl_pwa.tolerances.CROSS_CHECK_RTOL`).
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
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> rep = cross_check(certify([J], lam=1.0, backend="picos"))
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


@reject_unknown_keywords
def cross_check(joints_or_cert, lam=None, *, backend=None, solver=None,
                rtol=None, **certify_options):
    """Solve one certificate problem with a second modelling backend and
    solver, and compare (paper eqs. (14)/(25),
    (15)/(26); an extension beyond the paper, see the
    docs page "Solvers and accuracy").

    The reference certificate is re-verified in numpy, the same LMIs are
    stated again with ``backend`` at the reference's lambda, structure,
    weights and margin, solved, and verified in numpy too.  Agreement means
    both certificates verify and their certify objectives (the optimal
    value of the convex problem, recomputed in numpy) agree within
    ``rtol``.  The relative difference of the corrected bounds is reported
    too, but not judged; see `CrossCheckReport`.  A failure of the
    checking backend is reported (``error``), not raised.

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
    rtol : float, optional
        Relative agreement tolerance; default
        ``defaults["certificate.cross_check_rtol"]``
        (`~ctrl_pwa.tolerances.CROSS_CHECK_RTOL`), read at call time.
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
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.backend_check import cross_check
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> rep = cross_check([J], lam=1.0)
    >>> rep.agree, rep.backends, bool(rep.objective_rdiff <= rep.rtol)
    (True, ('picos', 'cvxpy'), True)
    """
    rtol = get_default("certificate.cross_check_rtol", rtol)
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
    backend, solver = backend_solver(backend, solver)
    ref_report = ref.verify(raise_on_failure=False)
    try:
        chk = certify(ref.joints, lam=(ref.lam if ref.pair_lam is None
                                       else dict(ref.pair_lam)),
                      solver=solver,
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
