"""Design of the interface gains K, L, R of paper eqs. (10) / (21).

`design_interface` fills an `~ctrl_pwa.relation.interface.Interface` (the data, in
the relation layer) from the matching solution: K_i per concrete mode
(``control.lqr`` by default, ``control.place`` with poles, given matrices,
or ``K="lmi"``, the gain co-design of `ctrl_pwa.synthesis.codesign`), L_j per
abstraction mode and R_ij per pair (design decision D1, see
`ctrl_pwa.relation.interface`).
"""

import numpy as np
import control as ct
from scipy.linalg import matrix_balance

from .codesign import synthesize_gains
from ..config import get_default
from ..errors import DimensionError, GainError, ModelError, PWATypeError
from ..relation.interface import Interface
from ..relation.matching import MatchingSolution
from ..relation.modes import mode_data, pinv_each

__all__ = ["design_interface", "is_hurwitz", "GAIN_CONVENTIONS"]


#: Signs of given gains: the paper's u = K x and python-control's u = -K x.
GAIN_CONVENTIONS = ("paper", "python-control")


def is_hurwitz(A, *, margin=None):
    """Whether every eigenvalue of ``A`` has real part below
    ``-margin * max(1, s)``, s = min(||A||_2, ||T^-1 A T||_2) with T the
    balancing of `scipy.linalg.matrix_balance` (the permuted diagonal
    scaling with which LAPACK's eigensolver starts).

    This is the stability requirement on A_i + B_i K_i and F_j + G_j L_j
    stated with paper eqs. (10) and (4).  The margin is measured against
    the balanced matrix, whose eigenvalues are those of ``A`` and are
    computed from it, so a change of the state's units (x -> D x, D
    diagonal) does not make a Hurwitz matrix fail the test through a
    large ||A|| (an extension beyond the paper); no matrix that passes
    with s = ||A||_2 fails.

    Parameters
    ----------
    A : array_like (n, n)
        The matrix.
    margin : float, optional
        Relative margin; default ``defaults["interface.hurwitz_margin"]``
        (`~ctrl_pwa.tolerances.HURWITZ_MARGIN`), read at call time.

    Examples
    --------
    >>> from ctrl_pwa import is_hurwitz
    >>> is_hurwitz([[-1, 0], [0, -2]]), is_hurwitz([[0, 1], [0, 0]])
    (True, False)
    """
    A = np.atleast_2d(np.array(A, dtype=float))
    return bool(_hurwitz_flags([A], margin)[0])


def _balanced_norm(A):
    """||T^-1 A T||_2 with T the balancing of `scipy.linalg.matrix_balance`
    (permutation and powers of two: the balanced matrix is exact)."""
    return float(np.linalg.norm(matrix_balance(A)[0], 2))


def _hurwitz_flags(mats, margin=None):
    """`is_hurwitz` of each of a list of (n, n) matrices (its one
    implementation): the eigenvalues by one batched call (the values of
    `numpy.linalg.eigvals` matrix by matrix), ||A||_2 only where the
    bound ||A||_2 <= ||A||_F does not already decide, and the balanced
    norm only where ||A||_2 does not."""
    if not mats:
        return np.zeros(0, dtype=bool)
    if mats[0].size == 0:
        return np.ones(len(mats), dtype=bool)
    margin = get_default("interface.hurwitz_margin", margin)
    stack = np.stack(mats)
    worst = np.linalg.eigvals(stack).real.max(axis=1)
    fro = np.sqrt(np.einsum("kij,kij->k", stack, stack)) * (1 + 1e-12)
    ok = worst < -margin * np.maximum(1.0, fro)
    unsure = np.flatnonzero(~ok & (worst < 0))
    if unsure.size:
        two = np.linalg.norm(stack[unsure], 2, axis=(1, 2))
        ok[unsure] = worst[unsure] < -margin * np.maximum(1.0, two)
    for k in unsure[~ok[unsure]]:
        ok[k] = worst[k] < -margin * max(1.0, _balanced_norm(stack[k]))
    return ok


def _worst_eig(A):
    ev = np.linalg.eigvals(A)
    return ev[np.argmax(ev.real)]


#: An eigenvalue is printed as real when |Im z| is below this fraction of
#: max(1, |z|) (display only; no decision depends on it).
_PRINT_REAL_RTOL = 1e-14


def _fmt_eig(z):
    if abs(z.imag) < _PRINT_REAL_RTOL * max(1.0, abs(z)):
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


def _as_matrix(value, shape, what):
    M = np.array(value, dtype=float)
    if M.ndim < 2 and M.size == shape[0] * shape[1]:
        M = M.reshape(shape)
    if M.shape != shape:
        raise DimensionError(
            f"{what} has shape {M.shape}, expected {shape}.")
    if not np.all(np.isfinite(M)):
        raise ModelError(f"{what} contains NaN or inf.")
    return M


def _per_mode(value, nmodes, shape, what):
    """A single matrix for every mode, or a list with one per mode."""
    if isinstance(value, np.ndarray) and value.ndim == 3:
        value = list(value)
    try:
        vshape = np.shape(value)
    except ValueError:             # ragged list of per-mode matrices
        vshape = None
    if isinstance(value, np.ndarray) or vshape == shape:
        M = _as_matrix(value, shape, what)
        return [M.copy() for _ in range(nmodes)]
    if isinstance(value, (list, tuple)):
        if len(value) != nmodes:
            raise DimensionError(
                f"{what}: got a list of {len(value)} entries; give a single "
                f"{shape} matrix or a list of {nmodes} (one per mode).")
        return [_as_matrix(v, shape, f"{what} of mode {k} (paper {k + 1})")
                for k, v in enumerate(value)]
    M = _as_matrix(value, shape, what)
    return [M.copy() for _ in range(nmodes)]


#: Iteration cap of the batched matrix-sign iteration; its convergence is
#: quadratic, so a mode that needs more is solved by `control.lqr`.
_SIGN_MAX_ITER = 50
#: The sign iteration of a mode stops after an iteration that changed it
#: by at most this, relative (Frobenius norm): the convergence is
#: quadratic, so the iterate it returns is within about the square of this
#: (times ||Z^-1||) of the sign, at the level of rounding.
_SIGN_STEP_RTOL = 1e-8


def _care_batch(A, B, Qw, Rw):
    """Stabilising solutions of A'X + XA - X B Rw^-1 B' X + Qw = 0 for a
    stack of modes, by the matrix sign function of the Hamiltonians.

    The sign S of H = [[A, -G], [-Qw, -A']] (G = B Rw^-1 B') is computed by
    the scaled Newton iteration Z <- (c Z + Z^-1 / c) / 2, c =
    sqrt(||Z^-1||_F / ||Z||_F) (Byers 1987), batched over the modes, until
    a step changes Z by at most 1e-8 relative (quadratic convergence).  The
    stable invariant subspace of H is the null space of S + I, spanned by
    [I; X]: X solves [S_12; S_22 + I] X = -[S_11 + I; S_21] (least
    squares, by a QR).  This is the Riccati equation `control.lqr` solves
    one mode at a time (by `scipy.linalg.solve_continuous_are`, or
    slycot); the solutions agree to rounding, relative to the conditioning
    of the equation.

    Parameters
    ----------
    A : ndarray (S, n, n)
    B : ndarray (S, n, p)
    Qw : ndarray (n, n)
    Rw : ndarray (p, p)

    Returns
    -------
    X : ndarray (S, n, n)
        Symmetrised solutions (NaN where the iteration did not converge).
    ok : ndarray of bool (S,)
        Whether the iteration converged, X is finite and its residual is
        within ``defaults["interface.lqr_residual_rtol"]`` of the sizes of
        the terms it cancels.
    """
    S, n = A.shape[0], A.shape[1]
    At = np.swapaxes(A, 1, 2)
    G = B @ np.linalg.solve(Rw, np.swapaxes(B, 1, 2))
    Z = np.empty((S, 2 * n, 2 * n))
    Z[:, :n, :n], Z[:, :n, n:] = A, -G
    Z[:, n:, :n], Z[:, n:, n:] = -Qw, -At
    sign = np.full_like(Z, np.nan)
    todo = np.arange(S)
    with np.errstate(all="ignore"):
        znorm = np.sqrt(np.einsum("kij,kij->k", Z, Z))
        for _ in range(_SIGN_MAX_ITER):
            try:
                Zi = np.linalg.inv(Z)
            except np.linalg.LinAlgError:   # some H singular: one by one
                Zi = np.stack([_inv_or_nan(Zk) for Zk in Z])
            c = np.sqrt(np.sqrt(np.einsum("kij,kij->k", Zi, Zi)) / znorm)
            Zi *= (0.5 / c)[:, None, None]
            Zi += (0.5 * c)[:, None, None] * Z       # the next iterate
            Z -= Zi
            step = np.sqrt(np.einsum("kij,kij->k", Z, Z))
            znorm = np.sqrt(np.einsum("kij,kij->k", Zi, Zi))
            step /= znorm
            done = step <= _SIGN_STEP_RTOL
            sign[todo[done]] = Zi[done]
            keep = ~done & np.isfinite(step)
            if keep.all():
                Z = Zi
            else:
                Z, znorm, todo = Zi[keep], znorm[keep], todo[keep]
            if not todo.size:
                break
        eye = np.eye(n)
        lhs = np.concatenate([sign[:, :n, n:], sign[:, n:, n:] + eye], axis=1)
        rhs = np.concatenate([sign[:, :n, :n] + eye, sign[:, n:, :n]], axis=1)
        ok = np.all(np.isfinite(lhs), axis=(1, 2))
        X = np.full((S, n, n), np.nan)
        if ok.any():
            q, r = np.linalg.qr(lhs[ok])
            try:
                Xo = -np.linalg.solve(r, np.swapaxes(q, 1, 2) @ rhs[ok])
            except np.linalg.LinAlgError:
                Xo = np.stack([_solve_or_nan(rk, -qk.T @ hk) for rk, qk, hk
                               in zip(r, q, rhs[ok])])
            X[ok] = 0.5 * (Xo + np.swapaxes(Xo, 1, 2))
        AtX = At @ X
        XGX = X @ G @ X
        res = np.linalg.norm(AtX + np.swapaxes(AtX, 1, 2) - XGX + Qw,
                             axis=(1, 2))
        size = (np.linalg.norm(Qw) + 2 * np.linalg.norm(AtX, axis=(1, 2))
                + np.linalg.norm(XGX, axis=(1, 2)))
        rtol = get_default("interface.lqr_residual_rtol")
        ok &= np.all(np.isfinite(X), axis=(1, 2)) & (res <= rtol * size)
    return X, ok


def _inv_or_nan(Z):
    try:
        return np.linalg.inv(Z)
    except np.linalg.LinAlgError:
        return np.full_like(Z, np.nan)


def _solve_or_nan(r, b):
    try:
        return np.linalg.solve(r, b)
    except np.linalg.LinAlgError:
        return np.full_like(b, np.nan)


def _lqr_gains(As, Bs, Qw, Rw, what, margin=None):
    """Default LQR gains K_i = -control.lqr(A_i, B_i, Qw, Rw)[0] of many
    modes, and whether each closed loop A_i + B_i K_i is Hurwitz.

    Modes with identical (A_i, B_i) share one solve.  With at least
    ``defaults["interface.lqr_batch_min"]`` distinct modes, all but the
    first (which also checks the weights) are solved together by
    `_care_batch` (K = Rw^-1 B' X, as `control.lqr` forms it); a mode
    whose solution that check rejects, or whose closed loop is not
    Hurwitz, is solved by `control.lqr`, so the batch never turns a mode
    that `control.lqr` stabilises into an error.  With fewer, every
    distinct mode is solved by `control.lqr`, so small systems get exactly
    its gains.

    Parameters
    ----------
    As, Bs : list of ndarray
        The modes' (A_i, B_i).
    Qw, Rw : ndarray
        The weights.
    what : callable
        ``what(i)`` names mode i in error messages.
    margin : float, optional
        Hurwitz margin of `is_hurwitz`.

    Returns
    -------
    gains : list of ndarray
        K_i in the paper's sign (u = K_i x).
    hurwitz : ndarray of bool
        `is_hurwitz` (A_i + B_i K_i, margin) per mode.
    """
    first = {}
    for i, (A, B) in enumerate(zip(As, Bs)):
        first.setdefault((A.shape, B.shape, A.tobytes(), B.tobytes()), i)
    reps = list(first.values())
    # the first mode by control.lqr: it also checks the weights (symmetric)
    gains = {reps[0]: _lqr_gain(As[reps[0]], Bs[reps[0]], Qw, Rw,
                                what(reps[0]))}
    rest = reps[1:]
    batched = set()
    if len(reps) >= get_default("interface.lqr_batch_min"):
        A = np.stack([As[i] for i in rest])
        B = np.stack([Bs[i] for i in rest])
        X, ok = _care_batch(A, B, Qw, Rw)
        K = np.linalg.solve(Rw, np.swapaxes(B, 1, 2) @ X)
        batched = {i for k, i in enumerate(rest) if ok[k]}
        gains.update({i: -K[k] for k, i in enumerate(rest) if ok[k]})
    for i in rest:
        if i not in gains:
            gains[i] = _lqr_gain(As[i], Bs[i], Qw, Rw, what(i))
    flags = dict(zip(reps, _hurwitz_flags(
        [As[i] + Bs[i] @ gains[i] for i in reps], margin)))
    for i in reps:
        if not flags[i] and i in batched:
            gains[i] = _lqr_gain(As[i], Bs[i], Qw, Rw, what(i))
            flags[i] = is_hurwitz(As[i] + Bs[i] @ gains[i], margin=margin)
    keys = [first[(A.shape, B.shape, A.tobytes(), B.tobytes())]
            for A, B in zip(As, Bs)]
    return ([gains[k].copy() for k in keys],
            np.array([flags[k] for k in keys], dtype=bool))


def _lqr_gain(A, B, Qw, Rw, what):
    try:
        K = ct.lqr(A, B, Qw, Rw)[0]
    except Exception as exc:  # LinAlgError, ControlArgument, ...
        raise GainError(
            f"control.lqr failed for {what}: {exc}.  The mode is probably "
            "not stabilisable; pass an explicit stabilising gain, or check "
            "(A, B).") from exc
    return -np.asarray(K, dtype=float)


def _place_gain(A, B, poles, what):
    try:
        K = ct.place(A, B, poles)
    except Exception as exc:
        raise GainError(
            f"control.place failed for {what}: {exc}.  Check that the mode "
            "is controllable and that no pole is repeated more often than "
            "rank(B).") from exc
    return -np.asarray(K, dtype=float)


def design_interface(concrete, abstraction, matching, *, K=None, L=None,
                     R=None, poles=None, lqr_weights=None,
                     margin=None, gain_convention="paper", gain_bound=None,
                     codesign=None):
    """Design the interface of paper eqs. (10) / (21).

    Parameters
    ----------
    concrete : PWASystem or control.StateSpace
        Modes (A_i, B_i, C_i).
    abstraction : control.StateSpace or PWASystem
        Modes (F_j, G_j, H_j); a StateSpace is the single mode j = 0.
    matching : MatchingSolution
        From `~ctrl_pwa.solve_matching`; gives P, Q_ij and the pairs.
    K : None, "lqr", "place", "lmi", array_like or list, optional
        Concrete feedback, one K_i (p, n) per mode.  ``"lmi"``: gains
        co-designed with a common M to make the D9 bound small under
        ``||K_i|| <= gain_bound`` (`ctrl_pwa.synthesis.codesign.synthesize_gains`;
        certify them afterwards as usual).  ``None``/"lqr":
        ``K_i = -control.lqr(A_i, B_i, Qw, Rw)[0]`` with identity weights
        or ``lqr_weights=(Qw, Rw)``.  ``"place"``:
        ``K_i = -control.place(A_i, B_i, poles)``.  A single matrix is used
        for every mode; a list gives one per mode.
    L : None, array_like or list, optional
        Abstraction gain, one L_j (q, m) per abstraction mode.  ``None``:
        ``L_j = -control.lqr(F_j, G_j, I, I)[0]``.
    R : None, array_like or dict, optional
        Feed-forward R_ij (p, q).  ``None``: ``pinv(B_i) P G_j`` (D1; the
        paper's ``B^T (B B^T)^-1`` is singular when p < n, and both paper
        cases give R = 0).  A single matrix is used for every pair; a dict
        maps pairs to matrices (missing pairs get the default).
    poles : array_like, optional
        For ``K="place"``: n poles used for every mode, or a sequence of
        one n-vector per mode.
    lqr_weights : (Qw, Rw), optional
        LQR weights for K (defaults identity).
    margin : float, optional
        Hurwitz margin; default ``defaults["interface.hurwitz_margin"]``
        (`~ctrl_pwa.tolerances.HURWITZ_MARGIN`), read at call time.
    gain_convention : {"paper", "python-control"}
        Sign of the given matrices ``K`` and ``L``.  "paper" (default):
        u = K x as in paper eqs. (21) and (4).
        "python-control": u = -K x, the sign of `control.lqr` and
        `control.place`, so their gains can be passed as they are; they
        are negated before use.  Designed gains (None, "lqr", "place")
        and R are not affected, and the returned `Interface` always holds
        the paper's sign.
    gain_bound : float or sequence, optional
        For ``K="lmi"``: spectral-norm limit on each K_i.
    codesign : dict, optional
        For ``K="lmi"``: keywords of `~ctrl_pwa.synthesis.codesign.synthesize_gains`
        (``lam``, ``ubar_sup``, ``x2_sup``, ``route``, ...).

    Returns
    -------
    Interface

    Raises
    ------
    GainError
        A closed loop A_i + B_i K_i or F_j + G_j L_j is not Hurwitz (the
        mode and its worst eigenvalue are named; when the negated gain
        would be stabilising, the message says to pass ``-K`` or
        ``gain_convention="python-control"``), a gain cannot be designed
        (lqr/place failure), ``K="place"`` without ``poles``, or an unknown
        ``gain_convention``.
    DimensionError
        A gain has the wrong shape.
    PWATypeError
        ``matching`` is not a `~ctrl_pwa.relation.matching.MatchingSolution`.

    Examples
    --------
    The paper's Case 1 in one axis: R = pinv(B) P G = 0 and the LQR gain
    stabilises the triple integrator.

    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import solve_matching, design_interface, is_hurwitz
    >>> conc = ct.ss(np.diag([1.0, 1.0], k=1), [[0], [0], [1]],
    ...              [[1, 0, 0]], 0)
    >>> absys = ct.ss(0, 1, 1, 0)
    >>> itf = design_interface(conc, absys, solve_matching(conc, absys))
    >>> float(abs(itf.R[0, 0]).max()), itf.L[0].tolist()
    (0.0, [[-1.0]])
    >>> is_hurwitz(conc.A + conc.B @ itf.K[0])
    True

    ``control.lqr``'s gain (for u = -K x) as it is:

    >>> Klqr, _, _ = ct.lqr(conc, np.eye(3), np.eye(1))
    >>> itf2 = design_interface(conc, absys, solve_matching(conc, absys),
    ...                         K=Klqr, gain_convention="python-control")
    >>> bool(np.allclose(itf2.K[0], -Klqr))
    True
    """
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    if not isinstance(matching, MatchingSolution):
        raise PWATypeError("matching must be a MatchingSolution from "
                           "solve_matching(), got "
                           f"{type(matching).__name__}.")
    n, p, m = con.nstates, con.ninputs, abs_.nstates
    q = abs_.ninputs
    P = np.asarray(matching.P, dtype=float)
    if P.shape != (n, m):
        raise DimensionError(
            f"matching.P has shape {P.shape}, expected ({n}, {m}).")
    pairs = list(matching.pairs)
    if gain_convention not in GAIN_CONVENTIONS:
        raise GainError(
            f"gain_convention must be 'paper' (u = K x) or "
            f"'python-control' (u = -K x, as control.lqr returns), got "
            f"{gain_convention!r}.")
    flip = gain_convention == "python-control"

    # -- K per concrete mode (K="lmi": after L and R, see below) ----------
    lmi = isinstance(K, str) and K == "lmi"
    Ks, hurwitz = ([], None) if lmi else _design_K(con, K, poles,
                                                   lqr_weights, margin)
    if flip and not (K is None or isinstance(K, str)):
        Ks = [-Ki for Ki in Ks]
    if hurwitz is None:
        hurwitz = _hurwitz_flags(
            [con.As[i] + con.Bs[i] @ Ki for i, Ki in enumerate(Ks)], margin)
    for i in np.flatnonzero(~hurwitz):
        i, Ki = int(i), Ks[int(i)]
        z = _worst_eig(con.As[i] + con.Bs[i] @ Ki)
        raise GainError(
            f"A_i + B_i K_i is not Hurwitz for concrete mode i = {i} "
            f"(paper mode {i + 1}): eigenvalue {_fmt_eig(z)} has the "
            "largest real part.  "
            + (_sign_hint("K", gain_convention)
               if is_hurwitz(con.As[i] - con.Bs[i] @ Ki, margin=margin) else
               "Use K='place' with poles=[...] in the open left "
               "half-plane, or an LQR gain (K=None)."))

    # -- L per abstraction mode ------------------------------------------
    if L is None or (isinstance(L, str) and L == "lqr"):
        Ls = [_lqr_gain(abs_.As[j], abs_.Bs[j], np.eye(m), np.eye(q),
                        f"abstraction mode j = {j} (paper {j + 1})")
              for j in range(abs_.nmodes)]
    elif isinstance(L, str):
        raise GainError(f"L must be None, 'lqr' or matrices (one L_j per "
                        f"abstraction mode), got {L!r}.")
    else:
        Ls = _per_mode(L, abs_.nmodes, (q, m), "L")
        if flip:
            Ls = [-Lj for Lj in Ls]
    for j, Lj in enumerate(Ls):
        Fcl = abs_.As[j] + abs_.Bs[j] @ Lj
        if not is_hurwitz(Fcl, margin=margin):
            z = _worst_eig(Fcl)
            raise GainError(
                f"F_j + G_j L_j is not Hurwitz for abstraction mode j = {j} "
                f"(paper mode {j + 1}): eigenvalue {_fmt_eig(z)} has the "
                "largest real part.  "
                + (_sign_hint("L", gain_convention)
                   if is_hurwitz(abs_.As[j] - abs_.Bs[j] @ Lj,
                                 margin=margin) else
                   "Choose L_j with F_j + G_j L_j stable (e.g. L_j = -k I "
                   "with k large enough), or L=None for LQR."))

    # -- R per pair (D1) --------------------------------------------------
    Rs = {}
    given = {}
    if isinstance(R, dict):
        given = {tuple(int(v) for v in k): v for k, v in R.items()}
        unknown = [k for k in given if k not in pairs]
        if unknown:
            raise DimensionError(
                f"R given for pairs {unknown} that are not matched pairs "
                f"{pairs}.")
    elif R is not None:
        Rall = _as_matrix(R, (p, q), "R")
    Bp = {}
    if R is None or isinstance(R, dict):
        used = sorted({i for i, _ in pairs})
        Bp = dict(zip(used, pinv_each([con.Bs[i] for i in used])))
    for pr in pairs:
        i, j = pr
        if isinstance(R, dict) and pr in given:
            Rs[pr] = _as_matrix(given[pr], (p, q),
                                f"R of pair {pr} (paper {(i + 1, j + 1)})")
        elif R is None or isinstance(R, dict):
            Rs[pr] = Bp[i] @ P @ abs_.Bs[j]
        else:
            Rs[pr] = Rall.copy()

    Q = {pr: np.asarray(matching.Q[pr], dtype=float) for pr in pairs}
    meta = {"K_method": K if isinstance(K, str) or K is None else "given",
            "residuals": dict(matching.residuals)}
    if lmi:
        design = synthesize_gains(concrete, abstraction, P, Q, Rs, Ls, pairs,
                                  gain_bound=gain_bound, **(codesign or {}))
        Ks = design.K
        meta["codesign"] = design
        for i, Ki in enumerate(Ks):
            if not is_hurwitz(con.As[i] + con.Bs[i] @ Ki, margin=margin):
                raise GainError(
                    f"the co-designed K_i does not stabilise concrete mode "
                    f"i = {i} (paper {i + 1}); raise gain_bound.")
    return Interface(P=P, Q=Q, R=Rs, K=Ks, L=Ls, pairs=pairs, meta=meta)


def _sign_hint(name, convention):
    """What to say when the negated gain would have been stabilising."""
    if convention == "paper":
        return (f"{name} has the opposite sign: with {name} negated the "
                "closed loop is stable.  ctrl_pwa uses the paper's sign "
                f"u = {name} x by default, while control.lqr and "
                f"control.place return {name} for u = -{name} x; pass "
                f"-{name}, or keep {name} and add "
                "gain_convention='python-control'.")
    return (f"{name} has the opposite sign for gain_convention="
            f"'python-control' (u = -{name} x): with {name} negated the "
            f"closed loop is stable.  Pass -{name}, or use "
            "gain_convention='paper' (u = K x).")


def _design_K(con, K, poles, lqr_weights, margin):
    """K_i per mode, and `is_hurwitz` of each closed loop where it was
    decided on the way (LQR gains), else None."""
    n, p = con.nstates, con.ninputs
    s = con.nmodes
    if K is None or (isinstance(K, str) and K == "lqr"):
        if lqr_weights is None:
            Qw, Rw = np.eye(n), np.eye(p)
        else:
            Qw, Rw = lqr_weights
            Qw = _as_matrix(Qw, (n, n), "lqr_weights[0] (state weight)")
            Rw = _as_matrix(Rw, (p, p), "lqr_weights[1] (input weight)")
        return _lqr_gains(con.As, con.Bs, Qw, Rw,
                          lambda i: f"concrete mode i = {i} (paper {i + 1})",
                          margin)
    if isinstance(K, str):
        if K != "place":
            raise GainError(
                f"K must be None, 'lqr', 'place' or matrices (one K_i per "
                f"concrete mode), got {K!r}.")
        if poles is None:
            raise GainError(
                "K='place' needs poles=[...]: n closed-loop poles (used for "
                "every mode) or one list of n poles per mode.")
        arr = np.asarray(poles, dtype=complex)
        if arr.ndim == 1:
            plist = [arr] * s
        elif arr.ndim == 2 and arr.shape[0] == s:
            plist = list(arr)
        else:
            raise DimensionError(
                f"poles has shape {arr.shape}; give {n} poles, or an "
                f"({s}, {n}) array (one row per mode).")
        for i, pl in enumerate(plist):
            if pl.size != n:
                raise DimensionError(
                    f"mode {i} (paper {i + 1}): {pl.size} poles given, "
                    f"{n} needed.")
        out = []
        for i in range(s):
            pl = plist[i]
            pl = pl.real if np.all(pl.imag == 0) else pl
            out.append(_place_gain(con.As[i], con.Bs[i], pl,
                                   f"concrete mode i = {i} (paper {i + 1})"))
        return out, None
    return _per_mode(K, s, (p, n), "K"), None
