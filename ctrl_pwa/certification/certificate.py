"""The certificate and its verifier: the TRUSTED part of ctrl_pwa's LMI code.

This module and its trusted neighbours are the only LMI code a soundness
reviewer has to read.  It holds `Certificate` and `Certificate.verify`,
which recomputes every LMI in numpy from the stored numbers (through
`ctrl_pwa.certification.certificate_verify`); the constant matrices of
every pair's LMIs are `ctrl_pwa.certification.certificate_lmis`
(`lmi_matrices`), the proven gains and precision of a certificate
`ctrl_pwa.certification.certificate_bounds`, its read-only containers
`ctrl_pwa.frozen`, and the floating-point proof
`ctrl_pwa.certification.proof` and its ``proof_*`` modules.  Nothing here
calls a solver.

Trusted / untrusted:

======================================= ==================================
module                                  role
======================================= ==================================
``certificate`` (here) and its          trusted: the certificate, its LMI
``certificate_*`` and ``proof*``        data, the numpy check, the proof
neighbours                              and the proven bounds
`ctrl_pwa.certification.lmi`            untrusted: states the LMIs once,
                                        through a picos or cvxpy backend
                                        adapter, and solves
`ctrl_pwa.certification.solve`          untrusted: `certify`, the lambda
                                        search and the failure diagnosis
`ctrl_pwa.certification.backend_check`  untrusted: `cross_check`
======================================= ==================================

Whatever the untrusted modules return becomes a `Certificate` only after
`Certificate.verify` passed, so a wrong solver answer or a wrongly stated
LMI can cost a certificate, never soundness.

Structures
----------
``structure="common"`` (default) uses ONE M (and one m) for every pair.
This keeps S continuous across switches, which the error bounds of
`ctrl_pwa.certification.bounds` need along switching trajectories.  If at least one cell
is affine, m is a variable and *every* pair uses the lifted
Mbar = blkdiag(M, m) (cone pairs included): on a cone cell the last column
of Ebar is zero, so the lifted LMIs are exactly the reduced ones plus
m > 0, and nothing is lost, while S stays continuous across cone/affine
switches.  With only cone cells m = 0 and every pair uses the reduced form.

``structure="per_pair"`` is the paper's M_ij (paper eqs. (25),
(26)): one (M_p, m_p) per pair, m_p = 0 on cone cells.  S then
jumps at switches and the error bounds of D9 are not guaranteed along
switching trajectories, so `ctrl_pwa.certification.bounds` refuses such a certificate
(CertificateError) for every bound except the paper's formula.

The LMIs themselves are stated in
`ctrl_pwa.certification.certificate_verify`.
"""

import dataclasses
import numbers
from dataclasses import dataclass, field, fields

import numpy as np

from ..config import get_default
from ..errors import CertificateError
from . import certificate_bounds
from ..frozen import FrozenDict, frozen_value
from .certificate_lmis import lmi_matrices, scale_spread, sym_sqrt
from .certificate_verify import (LMICheck, verification_report,
                                 verify_pairs)
from .proof import prove_certificate  # trusted: the floating-point proof

__all__ = ["Certificate", "STRUCTURES"]

#: Allowed values of ``structure``.
STRUCTURES = ("common", "per_pair")


#: The fields `Certificate.annotated` may change (they enter no LMI).
ANNOTATIONS = ("bound", "search", "lam_max", "status", "solve_time",
               "repair", "meta_groups")


@dataclass(eq=False)
class Certificate:
    """A verified simulation-function certificate (docs: "The certificate:
    LMIs (L1)-(L3)"; decisions D7, D9).

    Holds Mbar = blkdiag(M, m), U_p, W_p and lambda satisfying paper eqs.
    (14)/(25) and (15)/(26) for every pair;
    returned by `certify` only after `verify` passed.  The simulation
    function is S = sqrt(omega_bar' Mbar omega_bar) and V = S / kappa
    (paper eqs. (12), (13), (23), (24)); see
    `ctrl_pwa.certification.bounds`.

    Attributes
    ----------
    lam : float
        The decay parameter lambda of paper eq. (15).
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
        The solver that solved the last problem, as the backend spells it
        ("cvxopt" for picos, "CLARABEL" for cvxpy), or "block_sdp" when
        constraint generation's own interior-point master did (certify's
        default path; ``backend`` then names the layer of its Clarabel
        fallback, "cvxpy").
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
    balance : ndarray (N,) or None
        The diagonal balancing T of the joint state (omega = T omega_s)
        in which the LMIs were solved, or None (solved as stated).  M is
        stored in the original coordinates; `verify` checks the original
        LMIs after the congruence by T (see there).  An extension beyond
        the paper (issue 8: badly scaled coordinates).
    pair_lam : dict or None
        pair -> lambda_p when every pair's (L3) was certified at its own
        decay rate with the one common M (`certify` with a dict ``lam``;
        an extension beyond the paper, docs page "Tightness of the
        bounds", section "Per-pair decay rates chosen with M").  Then
        ``lam`` is min_p lambda_p, which the constant bound `precision`
        uses; `verify` checks each pair's (L3) at its lambda_p.  None: one
        lambda for all pairs (the paper).
    repair : RepairInfo or None
        What `prove_or_repair` did when `certify` made the certificate
        (eps = eta = 0: the raw proof passed); None when built otherwise.
    meta_groups : int or None
        ``certify(s_procedure=False)``: the number of groups of identical
        joint systems that were solved (None otherwise).

    A certificate is immutable (issue 19): its attributes refuse
    assignment, its mappings are read-only dicts and its arrays read-only
    copies, so the proof cached by `require_proof` stays valid.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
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
    margin: float = field(
        default_factory=lambda: get_default("certificate.lmi_margin"))
    search: list = field(default_factory=list)
    lam_max: object = None
    bound: float = float("nan")
    backend: str = "picos"
    balance: object = None
    pair_lam: object = None
    repair: object = None
    meta_groups: object = None
    #: the cached ProofReport of a passed proof (never one that failed)
    proof_cache: object = field(default=None, init=False, repr=False,
                                compare=False)
    #: the cached proven norms ||Mbar^1/2 B|| (`proven_norms`), by key
    norm_cache: object = field(default=None, init=False, repr=False,
                               compare=False)

    def __post_init__(self):
        # a certificate cannot change once made (issue 19, item 3): every
        # array is copied into read-only memory that cannot be made
        # writeable again, every mapping is a FrozenDict, every list a tuple;
        # an M shared by the pairs (structure "common") stays shared
        memo = {}
        put = object.__setattr__
        for name in ("M", "m", "U", "W", "lifted", "joints", "pair_lam"):
            val = getattr(self, name)
            if isinstance(val, dict):
                put(self, name, FrozenDict(
                    {k: frozen_value(v, memo) for k, v in val.items()}))
        if isinstance(self.pairs, (list, tuple)):
            put(self, "pairs", tuple(tuple(p) if isinstance(p, list) else p
                                     for p in self.pairs))
        if isinstance(self.search, (list, tuple)):
            put(self, "search", tuple(tuple(s) if isinstance(s, list) else s
                                      for s in self.search))
        if self.balance is not None:
            put(self, "balance", frozen_value(self.balance, memo))
        put(self, "norm_cache", {})
        put(self, "_sealed", True)

    def __setattr__(self, name, value):
        if not self.__dict__.get("_sealed", False):      # in __init__
            object.__setattr__(self, name, value)
            return
        raise CertificateError(
            f"Certificate.{name} cannot be set: a certificate is immutable "
            "once made, so that what was proven stays proven.  Build a new "
            f"one instead, e.g. dataclasses.replace(cert, {name}=...); it is "
            "proven again on first use.")

    def __delattr__(self, name):
        self.__setattr__(name, None)

    def __reduce__(self):
        # pickling and copying go through the constructor (read-only
        # arrays again); the caches are not carried
        return (type(self), tuple(getattr(self, f.name)
                                  for f in fields(self) if f.init))

    def annotated(self, **changes):
        """A copy with informative fields changed (``bound``, ``search``,
        ``lam_max``, ``status``, ``solve_time``, ``repair``,
        ``meta_groups``) that keeps this certificate's proof: none of these
        fields enters the LMIs (paper eqs. (14), (15)) or the
        gains, so the cached `ProofReport` and proven gains stay valid.
        Any other field needs ``dataclasses.replace`` and a new proof (an
        extension beyond the paper, issue 19).

        Parameters
        ----------
        **changes
            The new values.

        Returns
        -------
        Certificate

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> new = cert.annotated(status="checked")
        >>> new.status, new.proof_cache is cert.proof_cache
        ('checked', True)
        """
        bad = sorted(set(changes) - set(ANNOTATIONS))
        if bad:
            raise CertificateError(
                f"Certificate.annotated: {bad} enter the LMIs or the gains; "
                f"only {ANNOTATIONS} can be changed this way.  Use "
                "dataclasses.replace and prove the new certificate.")
        new = dataclasses.replace(self, **changes)
        object.__setattr__(new, "proof_cache", self.proof_cache)
        object.__setattr__(new, "norm_cache", self.norm_cache)
        return new

    def lam_of(self, pair):
        """The decay rate of ``pair``'s (L3): its lambda_p if the
        certificate has per-pair rates (``pair_lam``), else ``lam``
        (paper eq. (15); per-pair rates are an extension beyond
        the paper, docs page "Tightness of the bounds").

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair.

        Returns
        -------
        float

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> certify([J], lam={(0, 0): 1.5}).lam_of((0, 0))
        1.5
        """
        pair = self.check_pair(pair)
        if self.pair_lam is None:
            return float(self.lam)
        return float(self.pair_lam[pair])

    # -- matrices -----------------------------------------------------------
    def check_pair(self, pair):
        """``pair`` as a tuple of ints, refused with `CertificateError`
        when this certificate has no LMIs for it (paper Theorems 1 and 2
        hold only on certified pairs).

        Parameters
        ----------
        pair : tuple (i, j)
            A pair of mode indices (0-based).

        Returns
        -------
        tuple (i, j)
        """
        pair = tuple(int(k) for k in pair)
        if pair not in self.joints:
            raise CertificateError(
                f"pair {pair} is not certified (certified pairs: "
                f"{self.pairs}); certify it or check the mode indices "
                "(0-based).", pair=pair)
        return pair

    def Mbar(self, pair):
        """Mbar = blkdiag(M, m), (N+1, N+1), or M (N, N) on a reduced cone
        pair (D7; paper eqs. (12), (13)).

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.eye(2)},
        ...                 {(0, 0): 0.5}, {}, {}, {(0, 0): True}, "common",
        ...                 "cvxopt", "optimal", 0.0, {(0, 0): None})
        >>> c.Mbar((0, 0)).tolist()
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.5]]
        """
        pair = self.check_pair(pair)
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
        paper eqs. (14), (15).

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> mats = certify([J], lam=1.0).matrices((0, 0))
        >>> mats.A.shape, mats.lifted
        ((2, 2), False)
        """
        pair = self.check_pair(pair)
        return lmi_matrices(self.joints[pair], self.lam_of(pair),
                            self.lifted[pair])

    def Mhalf(self, pair):
        """Symmetric square root of M (N, N), the Mbar^(1/2) of the proof
        of Theorem 1 (D9).  Because the last rows of B1bar, B2bar, C_c_bar
        are zero, Mbar^(1/2) times any of them is [M^(1/2) B; 0], so m
        never enters the gains.

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 9.0])},
        ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0,
        ...                 {(0, 0): None})
        >>> np.diag(c.Mhalf((0, 0))).tolist()
        [2.0, 3.0]
        """
        pair = self.check_pair(pair)
        return sym_sqrt(np.asarray(self.M[pair], dtype=float))

    def factor(self, pair):
        """A factor R with R' R = M: `Mhalf` when the certificate was
        solved as stated, Mhalf(T M T) T^-1 when it was balanced (the
        symmetric root of the badly scaled M itself is inaccurate; any
        factor gives the same norms ||R v|| = sqrt(v' M v), the paper's
        simulation function of paper eq. (12)).

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).

        Returns
        -------
        ndarray (N, N)
        """
        if self.balance is None:
            return self.Mhalf(pair)
        pair = self.check_pair(pair)
        T = np.asarray(self.balance, dtype=float)
        Ms = np.asarray(self.M[pair], dtype=float) * T[:, None] * T[None, :]
        return sym_sqrt(Ms) / T[None, :]

    # -- gains and precision: proven upper bounds (issue 19); methods
    # defined in ctrl_pwa.certification.certificate_bounds ----------------
    require_proof = certificate_bounds.require_proof
    gains = certificate_bounds.gains
    plan_gains = certificate_bounds.plan_gains
    disturbance_term = certificate_bounds.disturbance_term
    m_max = property(certificate_bounds.m_max)
    d_bar = certificate_bounds.d_bar
    corrected_bound = certificate_bounds.corrected_bound
    precision = certificate_bounds.precision
    precision_estimate = certificate_bounds.precision_estimate
    proven_precision = certificate_bounds.proven_precision

    # -- proof ---------------------------------------------------------------
    def prove(self, *, raise_on_failure=True, bounds=True):
        """Prove in floating point that the stored numbers satisfy paper
        eqs. (14), (15) / (25), (26) exactly:
        (L1), (L2) strictly, (L3), and the exact side conditions (an
        extension beyond the paper; theorem and error bounds in
        `ctrl_pwa.certification.proof`).  `verify` stays the float diagnostic.
        A passed proof is cached (`require_proof`).

        Parameters
        ----------
        raise_on_failure : bool
            Raise `CertificateError` naming the pair and the LMI when
            something is not proven.
        bounds : bool
            Also prove a positive lower bound of each lambda_min (one more
            Cholesky per LMI).

        Returns
        -------
        ProofReport

        Examples
        --------
        >>> import dataclasses
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> cert.prove().ok
        True
        >>> bad = dataclasses.replace(cert, M={(0, 0): 0.5 * cert.M[(0, 0)]})
        >>> rep = bad.prove(raise_on_failure=False)
        >>> rep.ok, rep.worst[:2]
        (False, ((0, 0), 'L1'))
        """
        rep = prove_certificate(self, raise_on_failure=raise_on_failure,
                                bounds=bounds)
        if rep.ok and self.proof_cache is None:
            object.__setattr__(self, "proof_cache", rep)
        return rep

    # -- verification -------------------------------------------------------
    def verify(self, *, rtol=None, raise_on_failure=True):
        """Recompute every LMI's eigenvalues in numpy from the stored
        numbers (paper eqs. (14), (15),
        (25), (26)).

        Checks per pair: M symmetric; (L1) lambda_min(Mbar - Cbar'Cbar) >=
        -rtol*scale; (L2) lambda_min(Mbar - Ebar'U Ebar) > 0 (strict);
        (L3) lambda_max(Abar'Mbar + Mbar Abar + Ebar'W Ebar + lambar Mbar)
        <= rtol*scale; U, W symmetric and entries >= -rtol*max(1, max|.|);
        m > 0 on lifted pairs and m == 0 otherwise; with
        ``structure="common"`` all pairs share M and m.  ``scale`` is
        max(1, the norms of the terms).

        With a ``balance`` T (positive, finite, checked) every matrix X of
        (L1)-(L3) is checked as Tb X Tb, Tb = T or blkdiag(T, 1): a
        congruence by a nonsingular diagonal matrix keeps the signs of the
        eigenvalues (Sylvester's law of inertia), so this is the same
        inequality, evaluated where the eigenvalues are well conditioned
        whatever the units of the states.  The entries of T are powers of
        two, so Tb X Tb is formed without rounding.  T itself is not
        trusted: it must leave the entries of A', B and C' no more spread
        than they were (row ``"balance spread"``), and the unit floor of
        the scales becomes min(Tb)^2, so that no choice of T can make the
        checks laxer by shrinking coordinates.

        Parameters
        ----------
        rtol : float, optional
            Relative tolerance; default ``defaults["certificate.verify_rtol"]``
            (`~ctrl_pwa.tolerances.LMI_VERIFY_RTOL`), read at call time.
        raise_on_failure : bool
            Raise `CertificateError` (with the worst pair and margin) when
            a check fails; otherwise just return the report.

        Returns
        -------
        VerificationReport

        Examples
        --------
        >>> import dataclasses
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> bad = dataclasses.replace(cert, M={(0, 0): 0.5 * cert.M[(0, 0)]})
        >>> rep = bad.verify(raise_on_failure=False)
        >>> rep.ok, rep.worst[1]
        (False, 'L1')
        """
        rtol = get_default("certificate.verify_rtol", rtol)
        rows = []
        lam_ok = bool(isinstance(self.lam, numbers.Real)
                      and not isinstance(self.lam, bool)
                      and np.isfinite(self.lam) and self.lam > 0)
        lam_val = float(self.lam) if lam_ok else np.nan
        rows.append(LMICheck(None, "lam", lam_val, 1.0,
                             lam_val if lam_ok else -np.inf, lam_ok))
        if not lam_ok:
            # no LMI is formed with a NaN, inf, negative or non-numeric
            # lambda (eigvalsh of a NaN matrix raises a raw LinAlgError)
            if raise_on_failure:
                raise CertificateError(
                    f"certificate verification failed: lam must be a finite "
                    f"real number > 0, got {self.lam!r} (the file or the "
                    "object was changed); certify again.", margin=-np.inf)
            return verification_report(rows, rtol, raise_on_failure)
        if self.pair_lam is not None:
            # per-pair rates: one finite positive lambda_p per certified
            # pair, and lam (used by the constant bound) no larger than
            # any of them; each (L3) is then checked at its own lambda_p
            try:
                vals = [float(self.pair_lam[p]) for p in self.pairs]
                keys_ok = set(self.pair_lam) == set(self.pairs)
            except (TypeError, KeyError, ValueError):
                vals, keys_ok = [], False
            pl_ok = bool(keys_ok and vals and lam_ok
                         and all(np.isfinite(v) and v > 0 for v in vals)
                         and float(self.lam) <= min(vals))
            rows.append(LMICheck(None, "pair lam", min(vals) if vals
                                 else np.nan, 1.0, 0.0 if pl_ok else -np.inf,
                                 pl_ok))
            if not pl_ok:
                return verification_report(rows, rtol, raise_on_failure)
        if self.balance is not None:
            T = np.asarray(self.balance, dtype=float)
            N = next(iter(self.joints.values())).N if self.joints else 0
            bal_ok = bool(T.shape == (N,) and np.all(np.isfinite(T))
                          and np.all(T > 0))
            rows.append(LMICheck(None, "balance", float(np.min(T)) if T.size
                                 else np.nan, 1.0, 0.0 if bal_ok else -np.inf,
                                 bal_ok))
            if not bal_ok:
                return verification_report(rows, rtol, raise_on_failure)
            # the balancing is not trusted: it must really balance, i.e.
            # leave the data no more spread than it found them (a T that
            # shrinks some coordinates would make the relative checks
            # below blind in those directions)
            s0 = scale_spread(self.joints, None)
            s1 = scale_spread(self.joints, T)
            spread_ok = bool(s1 <= s0 * (1.0 + rtol))
            rows.append(LMICheck(None, "balance spread", s1, s0,
                                 (s0 - s1) / s0, spread_ok))
            if not spread_ok:
                return verification_report(rows, rtol, raise_on_failure)
        ref = None
        for p, pair_rows in zip(self.pairs,
                                verify_pairs(self, self.pairs, rtol)):
            rows.extend(pair_rows)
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
        return verification_report(rows, rtol, raise_on_failure)
    def __repr__(self):
        return (f"Certificate(lam={self.lam:.4g}, pairs={len(self.pairs)}, "
                f"structure={self.structure!r}, m={self.m_max:.3g}, "
                f"bound={self.bound:.4g}, solver={self.solver!r}, "
                f"backend={self.backend!r})")
