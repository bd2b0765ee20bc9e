"""The certificate and its verifier: the TRUSTED part of ctrl_pwa's LMI code.

This module is the only LMI code a soundness reviewer has to read.  It
holds the result types (`Certificate`, `VerificationReport`, `LMICheck`,
`LMIMatrices`), the constant matrices of every pair's LMIs
(`lmi_matrices`) and `Certificate.verify`, which recomputes every LMI in
numpy from the stored numbers.  Nothing here calls a solver.

Trusted / untrusted:

======================================= ==================================
module                                  role
======================================= ==================================
``certificate`` (here)                  trusted: result types, LMI data,
                                        numpy check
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

The LMIs (paper eqs. (14), (15) for a linear abstraction,
Theorem 1, and paper eqs. (25), (26) for a PWA abstraction,
Theorem 2), in the form fixed by decisions D7 and D9 (see
``docs/decisions.md`` and the theory page, "The certificate: LMIs
(L1)-(L3)").  For every admissible pair p = (i, j) with joint system
`~ctrl_pwa.relation.joint.JointSystem` ``J_p`` and N = n + m:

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
"""

import dataclasses
import math
import numbers
from dataclasses import dataclass, field, fields

import numpy as np

from ..config import get_default
from ..errors import CertificateError, ModelError, import_pandas, warn_deprecated
from .proof import prove_certificate  # trusted: the floating-point proof
from .proof_bounds import gain_matrices, proven_norms, proven_precision
from .proof_rounding import next_up

__all__ = ["Certificate", "VerificationReport", "LMICheck", "LMIMatrices",
           "lmi_matrices", "STRUCTURES"]

#: Allowed values of ``structure``.
STRUCTURES = ("common", "per_pair")

INFEASIBLE_HINT = ("try a smaller lam, faster gains K (place poles further "
                   "left), or check that the cells are correct")

#: The fields `Certificate.annotated` may change (they enter no LMI).
ANNOTATIONS = ("bound", "search", "lam_max", "status", "solve_time",
               "repair", "meta_groups")


# ---------------------------------------------------------------------------
# immutable containers (issue 19, item 3)
# ---------------------------------------------------------------------------
class _FrozenDict(dict):
    """A dict that refuses every change after construction: the mappings
    of a `Certificate` (M, m, U, W, lifted, joints, pair_lam).  A `dict`
    subclass, so reading, ``dict(d)``, ``{**d}`` and JSON encoding work as
    before.  An extension beyond the paper (issue 19).

    Examples
    --------
    >>> from ctrl_pwa.certification.certificate import _FrozenDict
    >>> d = _FrozenDict({"a": 1})
    >>> try:
    ...     d["a"] = 2
    ... except Exception as err:
    ...     print(type(err).__name__)
    CertificateError
    >>> {**d, "a": 2}["a"], d["a"]
    (2, 1)
    """

    __slots__ = ()

    def _refuse(self, *args, **kwargs):
        raise CertificateError(
            "a certificate's mappings (M, m, U, W, lifted, joints, pair_lam) "
            "cannot be changed: build a new dict and a new certificate, e.g. "
            "dataclasses.replace(cert, W={**cert.W, pair: W_new}); it is "
            "proven again on first use.")

    __setitem__ = __delitem__ = __ior__ = _refuse
    clear = pop = popitem = setdefault = update = _refuse

    def __reduce__(self):
        return (type(self), (dict(self),))

    def copy(self):
        """A plain (mutable) dict with the same items."""
        return dict(self)


def frozen_array(a):
    """A read-only copy of the array ``a``: its memory is an immutable
    bytes object, so not even ``setflags(write=True)`` makes it writeable
    (an extension beyond the paper, issue 19).

    Parameters
    ----------
    a : array_like

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import frozen_array
    >>> X = frozen_array(np.eye(2))
    >>> X.flags.writeable
    False
    >>> try:
    ...     X.setflags(write=True)
    ... except ValueError:
    ...     print("read-only")
    read-only
    """
    a = np.asarray(a)
    if not a.flags.writeable and isinstance(a.base, bytes):
        return a
    out = np.frombuffer(np.ascontiguousarray(a).tobytes(), dtype=a.dtype)
    return out.reshape(a.shape)


def _frozen_value(v, memo=None):
    """``v`` as stored in a `Certificate`: numeric arrays (and nested lists
    of numbers) become `frozen_array` copies, dicts `_FrozenDict`, anything
    else (numbers, joint systems, or malformed data that `verify` and
    `prove` then report) is kept.  ``memo`` maps id(v) to the frozen
    value, so an array shared by several pairs stays one array."""
    key = id(v)
    if memo is not None and key in memo:
        return memo[key][1]
    out = v
    if isinstance(v, np.ndarray) or (isinstance(v, (list, tuple))
                                     and not isinstance(v, str)):
        try:
            a = np.array(v)
        except (ValueError, TypeError):
            a = None
        if a is not None and a.dtype.kind in "biuf":
            out = frozen_array(a)
    elif isinstance(v, dict):
        out = _FrozenDict({k: _frozen_value(x, memo) for k, x in v.items()})
    if memo is not None:
        memo[key] = (v, out)                 # keep v alive: ids stay unique
    return out


# ---------------------------------------------------------------------------
# result types
# ---------------------------------------------------------------------------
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
    >>> from ctrl_pwa.certification.certificate import LMIMatrices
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
    (14)/(25) or (15)/(26) for one pair.

    Attributes
    ----------
    pair : tuple or None
        The pair, or None for a global check (lambda).
    lmi : str
        "L1", "L2", "L3" (the eigenvalue checks), "U>=0", "W>=0",
        "U sym", "W sym", "M sym", "m", "common", "finite", "shape", "lam",
        "pair lam" (per-pair rates: positive, one per pair, >= lam).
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
    >>> from ctrl_pwa.certification.certificate import LMICheck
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
    in numpy (paper eqs. (14), (15), (25),
    (26)).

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
    >>> from ctrl_pwa.certification.certificate import LMICheck, VerificationReport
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
        """Dict pair -> margin of one check, e.g. ``margins("L3")``.

        The margins of the LMIs of paper eqs. (14), (15).


        Parameters
        ----------
        lmi : str
            The check, e.g. 'L1', 'L2' or 'L3' (see `LMICheck`).
        """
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

    def to_pandas(self):
        """One row per check: ``pair``, ``check``, ``value``, ``scale``,
        ``margin``, ``ok`` (`ctrl_pwa.present.tables.to_pandas`).

        Returns
        -------
        pandas.DataFrame

        Notes
        -----
        The rows are the checks of (L1)-(L3) of Theorems 1 and 2.

        Examples
        --------
        >>> from ctrl_pwa.certification.certificate import LMICheck, VerificationReport
        >>> VerificationReport([LMICheck((0, 0), "L3", 0.1, 1.0, 0.1, True)],
        ...                    1e-9).to_pandas()["margin"].tolist()
        [0.1]
        """
        pd = import_pandas()
        rows = [(tuple(r.pair) if r.pair is not None else None, r.lmi,
                 float(r.value), float(r.scale), float(r.margin), bool(r.ok))
                for r in self.rows]
        return pd.DataFrame(rows, columns=["pair", "check", "value", "scale",
                                           "margin", "ok"])


def _sym_sqrt(X):
    """Symmetric PSD square root (negative eigenvalues clipped to 0)."""
    X = 0.5 * (X + X.T)
    w, V = np.linalg.eigh(X)
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def norm2(X):
    """The spectral norm of ``X`` (0 for an empty matrix)."""
    return float(np.linalg.norm(X, 2)) if np.size(X) else 0.0


def maxabs(X):
    return float(np.max(np.abs(X))) if X.size else 0.0


def _nonneg_real(name, value):
    """A bound's argument as a float, finite and >= 0 (else ModelError)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, (bool, np.bool_)) or not (math.isfinite(v)
                                                   and v >= 0):
        raise ModelError(f"{name} must be a finite real number >= 0, got "
                         f"{value!r}.")
    return v


def _bound_of(pair, name, value):
    """A joint system's disturbance bound, finite and >= 0."""
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise CertificateError(f"pair {pair}: the joint system's {name} is "
                               f"{v!r}, not finite and >= 0; rebuild the "
                               "joint system with a finite disturbance "
                               "bound.", pair=pair)
    return v


def _plan_blocks(J):
    """[B_iR - PG; 0], [Delta; 0], [0; G_j] of `Certificate.plan_gains`,
    or None when the pair has no u2_sup form."""
    L = (getattr(J, "meta", None) or {}).get("L")
    if L is None:
        return None
    n, m = int(J.n), int(J.m)
    B1 = np.asarray(J.B1, float)
    B2 = np.asarray(J.B2, float)
    Dm, G = B2[:n], B2[n:]
    Delta = np.asarray(J.Delta, float)
    L = np.asarray(L, float)
    if L.shape != (B2.shape[1], B1.shape[1]):
        return None
    expect = Dm @ L + Delta
    tol = 1e-12 * max(1.0, float(np.max(np.abs(expect), initial=0.0)))
    if np.any(B1[n:] != 0) or \
            float(np.max(np.abs(B1[:n] - expect), initial=0.0)) > tol:
        return None
    return (np.vstack([Dm, np.zeros((m, Dm.shape[1]))]),
            np.vstack([Delta, np.zeros((m, Delta.shape[1]))]),
            np.vstack([np.zeros((n, G.shape[1])), G]))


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
        # writeable again, every mapping is a _FrozenDict, every list a tuple;
        # an M shared by the pairs (structure "common") stays shared
        memo = {}
        put = object.__setattr__
        for name in ("M", "m", "U", "W", "lifted", "joints", "pair_lam"):
            val = getattr(self, name)
            if isinstance(val, dict):
                put(self, name, _FrozenDict(
                    {k: _frozen_value(v, memo) for k, v in val.items()}))
        if isinstance(self.pairs, (list, tuple)):
            put(self, "pairs", tuple(tuple(p) if isinstance(p, list) else p
                                     for p in self.pairs))
        if isinstance(self.search, (list, tuple)):
            put(self, "search", tuple(tuple(s) if isinstance(s, list) else s
                                      for s in self.search))
        if self.balance is not None:
            put(self, "balance", _frozen_value(self.balance, memo))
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
        return _sym_sqrt(np.asarray(self.M[pair], dtype=float))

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
        return _sym_sqrt(Ms) / T[None, :]

    # -- gains: proven upper bounds (issue 19) ------------------------------
    def require_proof(self):
        """The `ProofReport` of this certificate, proving it on first use
        and caching the proof (a certificate is immutable, so a proof once
        passed stays valid).  Every bound computed from a certificate
        (`gains`, `precision`, `d_bar`, the three bound kinds of D9) calls
        it first.  An extension beyond the paper (issue 19).

        Returns
        -------
        ProofReport

        Raises
        ------
        CertificateError
            When the stored numbers are not proven to satisfy paper eqs.
            (14), (15) / (25), (26): names the
            pair and the LMI.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [2.0]], [[1.0, 0.0]],
        ...                 np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
        >>> none = {(0, 0): np.zeros((0, 0))}
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([0.5, 1.0])},
        ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
        ...                 "common", "by hand", "", 0.0, {(0, 0): J})
        >>> try:                                   # M < C'C: (L1) fails
        ...     c.precision()
        ... except Exception as err:
        ...     print(type(err).__name__, err.pair)
        CertificateError (0, 0)
        """
        if self.proof_cache is None:
            self.prove(raise_on_failure=True, bounds=False)
        return self.proof_cache

    def _norm_table(self, kind):
        """Proven ||Mbar^1/2 B|| for every pair, cached: kind "gains" ->
        pair -> (g1, g2, g3, g_perp); kind "plan" -> pair -> (h_u, h_x,
        h_G) or None."""
        table = self.norm_cache.get(kind)
        if table is not None:
            return table
        self.require_proof()
        mats = {}
        if kind == "gains":
            g = proven_norms(self, gain_matrices(self))
            table = {p: tuple(g.get((p, k), 0.0) for k in range(4))
                     for p in self.pairs}
        else:
            have = {}
            for p in self.pairs:
                blocks = _plan_blocks(self.joints[p])
                have[p] = blocks is not None
                if blocks is not None:
                    for k, B in enumerate(blocks):
                        mats[(p, k)] = (p, B)
            h = proven_norms(self, mats)
            table = {p: (tuple(h[(p, k)] for k in range(3)) if have[p]
                         else None) for p in self.pairs}
        self.norm_cache[kind] = table
        return table

    def gains(self, pair):
        """(g1, g2, g3) = (||Mbar^½ B2bar||, ||Mbar^½ C_c_bar||,
        ||Mbar^½ B1bar||), spectral norms (D9; the paper's gamma_1..3
        times lambda/2, proof of Theorem 1), as PROVEN upper bounds: the
        certificate is proven first (`require_proof`) and each g^2 is
        bounded by a Cholesky proof (`ctrl_pwa.certification.proof_bounds.proven_norms`;
        the proof is an extension beyond the paper, issue 19).  They
        exceed the float norms by about 1e-12 relative.

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [2.0]], [[1.0, 0.0]],
        ...                 np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
        >>> none = {(0, 0): np.zeros((0, 0))}
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
        ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> g = c.gains((0, 0))
        >>> all(2.0 <= v <= 2.0 * (1 + 1e-9) for v in g)
        True
        """
        pair = self.check_pair(pair)
        return self._norm_table("gains")[pair][:3]

    def plan_gains(self, pair):
        """(h_u, h_x, h_G) = (||Mbar^½ [B_iR - PG; 0]||,
        ||Mbar^½ [Delta; 0]||, ||Mbar^½ [0; G_j]||) for the u2_sup form
        of the forcing bound, or None when the pair's joint system does
        not record the abstraction's L_j (``meta["L"]``) or its B'_1 is
        not [(B_iR - PG) L_j + Delta; 0] (an extension beyond the paper,
        docs/theory/bound_corrected.md, "Bounding the plan by sup ||u_2||").
        Proven upper bounds, like `gains`.

        With u_2 = L_j x_2 + u~_2, D2 gives B'_1 x_2 + B'_2 u~_2 =
        [(B_iR - PG) u_2 + Delta x_2; G_j u~_2], so by the triangle
        inequality ||Mbar^½ (B'_1 x_2 + B'_2 u~_2)|| <= h_u ||u_2|| +
        h_x ||x_2|| + h_G ||u~_2||.

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).
        """
        pair = self.check_pair(pair)
        if _plan_blocks(self.joints[pair]) is None:
            return None
        return self._norm_table("plan")[pair]

    def disturbance_term(self, pair):
        """sup ||Mbar^½ v_c|| over the admissible disturbances of the pair:
        g2 c_bound, plus ||Mbar^½ [I; 0]|| c_perp for a structured
        disturbance with a remainder (the joint system's
        ``disturbance_channels``; triangle inequality, extension beyond
        the paper, docs/theory/structured.md).  With C_c = [I; 0] it is
        the g2 c_bar of D9.  A proven upper bound, rounded up.

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> J = JointSystem((0, 0), 2, 1, -np.eye(3), np.zeros((3, 1)),
        ...                 np.zeros((3, 1)), [[1.0, 0, 0]],
        ...                 np.zeros((0, 4)), np.zeros((2, 1)), 0.5,
        ...                 D=np.array([[0.0], [1.0]]), c_perp=0.1)
        >>> none = {(0, 0): np.zeros((0, 0))}
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1, 1])},
        ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> round(c.disturbance_term((0, 0)), 12)       # 1*0.5 + 2*0.1
        0.7
        """
        pair = self.check_pair(pair)
        J = self.joints[pair]
        _, g2, _, gp = self._norm_table("gains")[pair]
        out = next_up(g2 * _bound_of(pair, "c_bound", J.c_bound))
        cperp = float(getattr(J, "c_perp", 0.0) or 0.0)
        if cperp > 0:
            out = next_up(out + next_up(gp * _bound_of(pair, "c_perp",
                                                       cperp)))
        return out

    @property
    def m_max(self):
        """Largest m over the pairs (the m of the common structure)."""
        return max([float(v) for v in self.m.values()] + [0.0])

    def d_bar(self, ubar_sup, x2_sup, pair=None, u2_sup=None):
        """dbar = max over pairs of g1 ubar_sup + g2 c_sup_p + g3 x2_sup
        (D9; the sup of the disturbance term in the proof of Theorem 1),
        with c_sup_p = ``J_p.c_bound`` (g2 c_sup_p is
        `disturbance_term`, which adds the remainder channel of a
        structured disturbance); only ``pair`` if given.  From the proven
        gains, every operation rounded up: an upper bound of the exact
        dbar of the stored numbers (issue 19).

        Parameters
        ----------
        ubar_sup : float
            Bound on sup ||u~_2|| (the plan).
        x2_sup : float
            Bound on sup ||x_2|| (the abstraction state).
        pair : tuple (i, j), optional
            Only this pair (default: the max over all pairs).
        u2_sup : float, optional
            Bound on sup ||u_2||, u_2 = L_j x_2 + u~_2 the abstraction's
            commanded input.  Where a pair has `plan_gains`, its term is
            the smaller of g1 ubar_sup + g3 x2_sup and
            h_G ubar_sup + h_x x2_sup + h_u u2_sup (both are bounds of the
            same forcing; an extension beyond the paper).  None: the
            first (D9).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
        ...                 np.zeros((1, 1)), 0.5)
        >>> none = {(0, 0): np.zeros((0, 0))}
        >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.eye(2)},
        ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> d = c.d_bar(2.0, 1.0)                # 1*2 + 1*0.5 + 1*1
        >>> bool(3.5 <= d <= 3.5 * (1 + 1e-9))
        True
        """
        pairs = self.pairs if pair is None else [self.check_pair(pair)]
        u = _nonneg_real("ubar_sup", ubar_sup)
        x = _nonneg_real("x2_sup", x2_sup)
        u2 = None if u2_sup is None else _nonneg_real("u2_sup", u2_sup)
        gains = self._norm_table("gains")
        out = 0.0
        for p in pairs:
            g1, _, g3, _ = gains[p]
            dist = self.disturbance_term(p)
            term = next_up(next_up(next_up(g1 * u) + dist)
                           + next_up(g3 * x))
            h = None if u2 is None else self.plan_gains(p)
            if h is not None:
                hu, hx, hG = h
                alt = next_up(next_up(next_up(next_up(hG * u) + dist)
                                      + next_up(hx * x)) + next_up(hu * u2))
                term = min(term, alt)
            out = max(out, term)
        return out

    def corrected_bound(self, S0=0.0, ubar_sup=None, x2_sup=None):
        """Deprecated alias of `precision` (a number; "bound" names a
        series over time, see `ctrl_pwa.certification.bounds.corrected_bound`): the
        corrected precision of D9.

        Parameters
        ----------
        S0, ubar_sup, x2_sup : float, optional
            As for `precision`.

        Examples
        --------
        >>> import warnings
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> with warnings.catch_warnings(record=True) as w:
        ...     warnings.simplefilter("always")
        ...     value = cert.corrected_bound()
        >>> value == cert.precision(), w[0].category.__name__
        (True, 'DeprecationWarning')
        """
        warn_deprecated("Certificate.corrected_bound",
                        "Certificate.precision (same arguments, same number)")
        return self.precision(S0, ubar_sup, x2_sup)

    def precision(self, S0=0.0, ubar_sup=None, x2_sup=None, u2_sup=None):
        """The corrected a-priori precision of D9 (replacing paper eq.
        (16) of Theorem 1),
        max(S0, sqrt(m) + 2 dbar / lam) (defaults: the certify weights),
        as a rigorous upper bound for the stored numbers: the certificate
        is proven first (`require_proof`, `CertificateError` naming the
        pair and the LMI if it is not), the gains are proven (`gains`)
        and every operation is rounded up (issue 19; an extension beyond
        the paper).  `precision_estimate` is the plain float formula.

        Parameters
        ----------
        S0 : float
            S at the initial state (0 for the a-priori bound).
        ubar_sup : float, optional
            Bound on sup ||u~_2||; default the certify weight.
        x2_sup : float, optional
            Bound on sup ||x_2||; default the certify weight.
        u2_sup : float, optional
            Bound on sup ||u_2|| = sup ||L_j x_2 + u~_2||, the
            abstraction's commanded input: each pair's plan term is then
            the smaller of its x2_sup form and its u2_sup form (`d_bar`,
            `plan_gains`; an extension beyond the paper).

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import certify
        >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
        ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
        ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
        >>> cert = certify([J], lam=1.0)
        >>> est = cert.precision_estimate()
        >>> bool(est <= cert.precision() <= est * (1 + 1e-9))
        True
        """
        u = self.ubar_sup if ubar_sup is None else ubar_sup
        x = self.x2_sup if x2_sup is None else x2_sup
        S0 = _nonneg_real("S0", S0)
        dbar = self.d_bar(u, x, u2_sup=u2_sup)
        val = next_up(next_up(math.sqrt(self.m_max))
                      + next_up(next_up(2.0 * dbar) / float(self.lam)))
        return max(S0, val)

    def precision_estimate(self, S0=0.0, ubar_sup=None, x2_sup=None):
        """The corrected precision of D9, max(S0, sqrt(m) + 2 dbar / lam),
        evaluated in plain floating point from float gains, with no proof:
        the objective the lambda search compares before a candidate is
        proven, NOT a bound (use `precision`).  Paper eq. (16) as
        corrected by D9.

        Parameters
        ----------
        S0, ubar_sup, x2_sup : float, optional
            As for `precision`.

        Returns
        -------
        float

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [1.0]], [[1.0, 0.0]], np.zeros((0, 3)),
        ...                 np.zeros((1, 1)), 0.5)
        >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)},
        ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False}, "common",
        ...                 "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> c.precision_estimate(0.0, 1.0, 1.0)     # (1 + 0.5 + 1) * 2 / 2
        2.5
        """
        u = float(self.ubar_sup if ubar_sup is None else ubar_sup)
        x = float(self.x2_sup if x2_sup is None else x2_sup)
        dbar = 0.0
        for p in self.pairs:
            J = self.joints[p]
            R = self.factor(p)
            dist = 0.0
            for C, b in (getattr(J, "disturbance_channels", None)
                         or [(J.C_c, J.c_bound)]):
                dist += norm2(R @ C) * float(b)
            dbar = max(dbar, norm2(R @ np.asarray(J.B2, float)) * u + dist
                       + norm2(R @ np.asarray(J.B1, float)) * x)
        return max(float(S0), math.sqrt(self.m_max) + 2.0 * dbar / self.lam)

    # -- proof ---------------------------------------------------------------
    def prove(self, raise_on_failure=True, bounds=True):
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

    def proven_precision(self, S0=0.0, ubar_sup=None, x2_sup=None):
        """A rigorous upper bound of the corrected precision of D9, by the
        proof module's own evaluation
        (`ctrl_pwa.certification.proof_bounds.proven_precision`; an extension
        beyond the paper): the same number as `precision` up to the last
        bits, kept as an independent second evaluation.

        Parameters
        ----------
        S0, ubar_sup, x2_sup : float, optional
            As for `precision`.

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
        >>> cert = certify([J], lam=1.0)
        >>> est = cert.precision_estimate()
        >>> bool(est <= cert.proven_precision() <= est * (1 + 1e-9))
        True
        """
        return proven_precision(self, S0, ubar_sup, x2_sup,
                                report=self.require_proof())

    # -- verification -------------------------------------------------------
    def verify(self, rtol=None, raise_on_failure=True):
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
            return self._report(rows, rtol, raise_on_failure)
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
                return self._report(rows, rtol, raise_on_failure)
        if self.balance is not None:
            T = np.asarray(self.balance, dtype=float)
            N = next(iter(self.joints.values())).N if self.joints else 0
            bal_ok = bool(T.shape == (N,) and np.all(np.isfinite(T))
                          and np.all(T > 0))
            rows.append(LMICheck(None, "balance", float(np.min(T)) if T.size
                                 else np.nan, 1.0, 0.0 if bal_ok else -np.inf,
                                 bal_ok))
            if not bal_ok:
                return self._report(rows, rtol, raise_on_failure)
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
                return self._report(rows, rtol, raise_on_failure)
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
        return self._report(rows, rtol, raise_on_failure)

    @staticmethod
    def _report(rows, rtol, raise_on_failure):
        report = VerificationReport(rows, rtol)
        if raise_on_failure and not report.ok:
            p, lmi, mg = report.worst
            raise CertificateError(
                f"certificate verification failed: pair {p}, check {lmi}, "
                f"margin {mg:.3e} (rtol {rtol:g}). The solver's numbers do "
                f"not satisfy the LMIs; {INFEASIBLE_HINT}, or certify with a "
                "larger margin.", pair=p, margin=mg)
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
            asym = maxabs(X - X.T)
            sc = max(1.0, maxabs(X))
            rows.append(LMICheck(p, name, -asym, sc, -asym / sc,
                                 asym <= rtol * sc))
        # nonnegativity of the S-procedure multipliers
        for name, X in (("U>=0", U), ("W>=0", W)):
            lo = float(X.min()) if X.size else 0.0
            sc = max(1.0, maxabs(X))
            rows.append(LMICheck(p, name, lo, sc, lo / sc,
                                 lo >= -rtol * sc))
        # m
        sc_m = max(1.0, maxabs(M))
        rows.append(LMICheck(p, "m", m, sc_m, m / sc_m,
                             (m > 0) if lifted else (m == 0.0)))
        # the reduced form drops the affine column of Ebar, so its
        # S-procedure terms (E_k w)(E_l w) >= 0 hold on the cell only for
        # rows without an affine part: every multiplier touching a row
        # with one must be exactly zero
        if not lifted:
            aff = np.asarray(J.Ebar, dtype=float)[:, N] != 0.0
            if np.any(aff):
                bad = max(maxabs(U[aff, :]), maxabs(U[:, aff]),
                          maxabs(W[aff, :]), maxabs(W[:, aff]))
                rows.append(LMICheck(p, "affine rows", -bad, 1.0, -bad,
                                     bad == 0.0))
        lam_p = (float(self.lam) if self.pair_lam is None
                 else float(self.pair_lam[p]))
        mats = lmi_matrices(J, lam_p, lifted)
        Mb = self.Mbar(p)
        Mb = 0.5 * (Mb + Mb.T)
        # the unit floor of the scales below is in the user's coordinates;
        # through the congruence by Tb it becomes min(Tb)^2 (so a balance
        # of 2^-20 everywhere checks exactly what no balance checks)
        unit = 1.0
        if self.balance is not None:            # congruence by Tb
            T = np.asarray(self.balance, dtype=float)
            tb = np.append(T, 1.0) if lifted else T
            mats = balanced_matrices(mats, T)
            Mb = Mb * tb[:, None] * tb[None, :]
            unit = float(np.min(tb)) ** 2
        U = 0.5 * (U + U.T)
        W = 0.5 * (W + W.T)
        # (L1)
        CtC = mats.C.T @ mats.C
        X = Mb - CtC
        e = float(np.linalg.eigvalsh(X).min())
        sc = max(unit, norm2(Mb), norm2(CtC))
        rows.append(LMICheck(p, "L1", e, sc, e / sc, e >= -rtol * sc))
        # (L2), strict
        EUE = mats.E.T @ U @ mats.E
        X = Mb - EUE
        e = float(np.linalg.eigvalsh(X).min())
        sc = max(unit, norm2(Mb), norm2(EUE))
        rows.append(LMICheck(p, "L2", e, sc, e / sc, e > 0))
        # (L3)
        AM = mats.A.T @ Mb + Mb @ mats.A
        EWE = mats.E.T @ W @ mats.E
        LM = mats.Lam @ Mb
        X = AM + EWE + LM
        X = 0.5 * (X + X.T)
        e = -float(np.linalg.eigvalsh(X).max())
        sc = max(unit, norm2(AM), norm2(EWE), norm2(LM))
        rows.append(LMICheck(p, "L3", e, sc, e / sc, e >= -rtol * sc))
        return rows

    def __repr__(self):
        return (f"Certificate(lam={self.lam:.4g}, pairs={len(self.pairs)}, "
                f"structure={self.structure!r}, m={self.m_max:.3g}, "
                f"bound={self.bound:.4g}, solver={self.solver!r}, "
                f"backend={self.backend!r})")


# ---------------------------------------------------------------------------
# the constant data of the LMIs (trusted: the verifier uses it)
# ---------------------------------------------------------------------------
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
    >>> from ctrl_pwa.certification.certificate import lmi_matrices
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


# ---------------------------------------------------------------------------
# how well scaled the data are (trusted: verify judges a balancing by it)
# ---------------------------------------------------------------------------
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


def balanced_matrices(mats, T):
    """The LMI matrices of the balanced problem: Tb^-1 A Tb, C Tb, E Tb
    with Tb = T (reduced) or blkdiag(T, 1) (lifted); Lam is diagonal and
    unchanged.  (L1)-(L3) of the balanced problem are the congruences by
    Tb of the original ones."""
    tb = np.append(T, 1.0) if mats.lifted else T
    return LMIMatrices(mats.A / tb[:, None] * tb[None, :],
                       mats.C * tb[None, :], mats.E * tb[None, :],
                       mats.Lam, mats.lifted)
