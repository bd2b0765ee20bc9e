"""The numbers of each cell of `pwa_from_nonlinear`: f at the
linearisation point, the Jacobians (A_i, B_i) and their error, the
linearisation-error bound (rigorous from a second-derivative bound, or a
labelled sampled estimate), the structure of the error and the output
maps.

An extension beyond the paper (docs page "From a nonlinear model",
``docs/theory.md``).  `centre_values`, `cell_jacobians` and `cell_errors`
take a chunk of the grid (``part``) and the shared context (``ctx``), so
that they run unchanged in this process or on a Dask client's workers.
"""

import numpy as np

from ..config import get_default
from ..errors import DimensionError, LinearizationError, ModelError
from .linearization import DisturbanceStructure, frozen
from .pwa_checks import fmt_point

__all__ = []


#: An entry of a numerical Jacobian with |J| <= JACOBIAN_NOISE * (its
#: error estimate) is rounding noise and becomes exactly 0 (its value stays
#: in the error bound).  scipy's estimate of an entry whose differences are
#: rounding only is about half the entry (status -2, "error increased").
JACOBIAN_NOISE = 4.0


#: A row of f whose sampled error is below ROW_NOISE_RTOL times the size of
#: f_k and of its model at the samples carries no linearisation error (only
#: rounding) for ``disturbance_rows="auto"``; its estimate is reported as
#: the ``remainder`` of the structure.
ROW_NOISE_RTOL = 1e-10


def _columns(point, fvec, n, Z):
    """Evaluate f at the columns z = [x; u] of Z (d, K) -> (n, K)."""
    if fvec is not None:
        out = np.asarray(fvec(Z[:n], Z[n:]), dtype=float)
        return out.reshape(n, Z.shape[1])
    out = np.empty((n, Z.shape[1]))
    for k in range(Z.shape[1]):
        out[:, k] = point(Z[:n, k], Z[n:, k])
    return out


def centre_values(part, ctx):
    """f at the linearisation point of each cell of ``part`` (a chunk of
    the grid: ``first`` is its first mode number), checked: (K, n)."""
    point, n, guessed = ctx["point"], ctx["n"], ctx["guessed"]
    pts = part["pts"]
    f0 = np.empty((len(part["cells"]), n))
    for j, cell in enumerate(part["cells"]):
        k = part["first"] + j
        try:
            val = point(pts[j, :n], pts[j, n:])
        except Exception as exc:
            if not guessed:
                raise
            raise LinearizationError(
                f"f(x, u) failed when called with a state of length {n} "
                f"(a guess from the {ctx['ngrid']} gridded coordinates: no "
                f"nstates, x_range or system gives the size): "
                f"{type(exc).__name__}: {exc}. Pass nstates= (the length "
                "of x).", cell=cell) from exc
        if val.shape != (n,):
            hint = (f" The state size {n} is a guess from the gridded "
                    f"coordinates: pass nstates={val.size} if x has "
                    f"{val.size} entries." if guessed else "")
            raise LinearizationError(
                f"f returned {val.size} values at the centre of cell {cell} "
                f"(mode {k}); dx/dt needs {n}.{hint}", cell=cell)
        if not np.all(np.isfinite(val)):
            raise LinearizationError(
                f"f returned NaN/inf at the centre of cell {cell} (mode {k}),"
                f" x = {fmt_point(pts[j, :n])}, u = {fmt_point(pts[j, n:])}; f must be "
                "finite on every cell (change the edges or x_range).",
                cell=cell)
        f0[j] = val
    return f0


def cell_jacobians(part, ctx):
    """`_jacobians` of the cells of ``part``: (A, B, dJ)."""
    return _jacobians(ctx["point"], ctx["fvec"], ctx["jacobian"],
                      part["pts"], ctx["n"], ctx["p"], part["cells"],
                      (part["blo"], part["bhi"]), ctx["indep"],
                      first=part["first"])


def cell_errors(part, ctx):
    """The linearisation-error bound of each cell of ``part``: a list of
    (bound, row bounds, significant rows, report fields)."""
    n, d, method = ctx["n"], ctx["n"] + ctx["p"], ctx["method"]
    free, coords = ctx["free"], ctx["coords"]
    point, fvec = ctx["point"], ctx["fvec"]
    hessian_bound, H0 = ctx["hessian_bound"], ctx["H0"]
    safety, unit = ctx["safety"], ctx["unit"]
    blo, bhi, pts = part["blo"], part["bhi"], part["pts"]
    As, Bs, offsets = part["As"], part["Bs"], part["offsets"]
    dJ, jerr = part["dJ"], part["jerr"]
    rho, radius = part["rho"], part["radius"]
    out = []
    for j, cell in enumerate(part["cells"]):
        k = part["first"] + j
        info = dict(samples=0, sampled_max=None, safety=None,
                    hessian_bound=None)
        if method == "rigorous":
            H = as_hessian(hessian_bound(blo[j].copy(), bhi[j].copy()), n,
                            d, cell, k) if callable(hessian_bound) else H0
            if np.ndim(H) == 0:
                if H == 0:
                    # f affine on the box: its central differences are
                    # exact up to rounding (the error estimate is rounding
                    # noise)
                    bound, rows = 0.0, np.zeros(n)
                else:
                    _need_finite(blo[j], bhi[j], n, cell, k, "rigorous",
                                 free, coords=coords)
                    bound = 0.5 * H * radius[j] ** 2 + jerr[j] * radius[j]
                    rows = 0.5 * H * radius[j] ** 2 \
                        + np.linalg.norm(dJ[j], axis=1) * radius[j]
            else:
                rows = _row_bounds(H, dJ[j], rho[j], n, cell, k)
                bound = float(np.linalg.norm(rows))
            sig = rows > 0
            info["hessian_bound"] = H
        else:
            _need_finite(blo[j], bhi[j], n, cell, k, "sampled", free,
                         coords=coords)
            Z = np.repeat(pts[j][:, None], unit.shape[0], axis=1)
            Z[free] = (blo[j][free][:, None]
                       + (bhi[j] - blo[j])[free][:, None] * unit.T)
            vals = _columns(point, fvec, n, Z)
            bad = ~np.all(np.isfinite(vals), axis=0)
            if np.any(bad):
                z = Z[:, int(np.argmax(bad))]
                raise LinearizationError(
                    f"f returned NaN/inf in cell {cell} (mode {k}) at x = "
                    f"{fmt_point(z[:n])}, u = {fmt_point(z[n:])}; f must be finite on "
                    "the whole cell and input range.", cell=cell)
            lin = As[j] @ Z[:n] + Bs[j] @ Z[n:] + offsets[j][:, None]
            smax = float(np.max(np.linalg.norm(vals - lin, axis=0)))
            bound = safety * smax
            rows = safety * np.max(np.abs(vals - lin), axis=1)
            scale = np.max(np.abs(vals) + np.abs(lin), axis=1)
            sig = rows > ROW_NOISE_RTOL * scale
            info.update(samples=Z.shape[1], sampled_max=smax, safety=safety)
        out.append((bound, rows, sig, info))
    return out


def _need_finite(lo, hi, n, cell, k, method, free=None, coords=None):
    """An error bound over an unbounded box is infinite: refuse it, and
    advise only what makes the box finite for that coordinate (a finite
    range; ``bounded=True`` only for a gridded state coordinate, whose
    outer cells it ends; ``independent_of=`` when f does not depend on
    it)."""
    ok = np.isfinite(lo) & np.isfinite(hi)
    if free is not None:
        ok = ok | ~free
    bad = np.flatnonzero(~ok)
    if bad.size:
        j = int(bad[0])
        if j < n:
            what = f"state coordinate {j}"
            gridded = coords is not None and j in tuple(coords)
            edge = ("bounded=True (outer cells end at the outermost edges)"
                    if gridded else
                    f"(x[{j}] is not gridded, so bounded=True does not "
                    "bound it)")
            fix = (f"x_range with finite bounds for x[{j}] (the box the state "
                   f"stays in), {edge}, or "
                   f"independent_of=({j},) if f does not depend on x[{j}]")
        else:
            what = f"input {j - n}"
            fix = (f"u_range with finite bounds for u[{j - n}] (the range "
                   "the input stays in)")
        if method == "rigorous":
            fix += (", or a per-coordinate hessian_bound array with zeros "
                    f"in every entry of coordinate {j} together with "
                    "jacobian= (exact derivatives) if f is affine in it")
        raise LinearizationError(
            f"cell {cell} (mode {k}) is unbounded in {what}, so a {method} "
            f"linearisation-error bound over it would be infinite.  Pass "
            f"{fix}.", cell=cell, coordinate=j)


def as_hessian(H, n, d, cell, k):
    """A scalar H >= 0, or the per-row array (n, d, d) >= 0."""
    where = "" if cell is None else f" for cell {cell} (mode {k})"
    try:
        arr = np.array(H, dtype=float)
    except (TypeError, ValueError):
        raise LinearizationError(
            f"hessian_bound{where} must be a number or an array (n, n + p, "
            f"n + p), got {type(H).__name__}.", cell=cell) from None
    if arr.ndim == 0:
        val = float(arr)
        if not (np.isfinite(val) and val >= 0):
            raise (ModelError if cell is None else LinearizationError)(
                f"hessian_bound{where} must be finite and >= 0, got "
                f"{H!r}." if cell is None else
                f"hessian_bound returned {H!r}{where}; it must be finite "
                "and >= 0.", **({} if cell is None else {"cell": cell}))
        return val
    if arr.shape != (n, d, d):
        raise DimensionError(
            f"hessian_bound{where} has shape {arr.shape}; give a scalar or "
            f"the per-row bounds H[k][i, j] >= |d^2 f_k / dz_i dz_j| of "
            f"shape ({n}, {d}, {d}) (z = (x, u)).")
    bad = np.argwhere(~(np.isfinite(arr) & (arr >= 0)))
    if bad.size:
        r, i, j = (int(v) for v in bad[0])
        raise LinearizationError(
            f"hessian_bound{where}: entry H[{r}][{i}, {j}] = "
            f"{arr[r, i, j]!r}; every entry must be finite and >= 0.",
            cell=cell, row=r, coordinate=i)
    arr.flags.writeable = False
    return arr


def _row_bounds(H, dJ, rho, n, cell, k):
    """Per-row Taylor bound 1/2 rho' H_k rho + dJ_k . rho (0 * inf = 0).

    |r_k(z)| <= 1/2 sum_ij H[k][i, j] |dz_i| |dz_j| + sum_j dJ[k, j] |dz_j|
    is increasing in every |dz_j|, and |dz_j| <= rho_j on the box, so the
    maximum over the box is the value at rho (a corner)."""
    out = np.zeros(H.shape[0])
    fin = np.isfinite(rho)
    rf = np.where(fin, rho, 0.0)
    for r in range(H.shape[0]):
        Hr = H[r]
        if not np.any(Hr):
            continue            # row affine on the box (as H = 0)
        used = np.any(Hr != 0, axis=0) | np.any(Hr != 0, axis=1) \
            | (dJ[r] != 0)
        bad = np.flatnonzero(used & ~fin)
        if bad.size:
            j = int(bad[0])
            what = f"x[{j}]" if j < n else f"u[{j - n}]"
            raise LinearizationError(
                f"row {r} of f needs a finite range in {what} (coordinate "
                f"{j}) on cell {cell} (mode {k}): hessian_bound[{r}] "
                + ("is nonzero there" if np.any(Hr[j]) or np.any(Hr[:, j])
                   else "is nonzero and the numerical Jacobian entry "
                   f"({r}, {j}) has an estimated error")
                + f", so the bound would be infinite.  Give a finite range "
                f"for {what}" + (f", or independent_of=({j},) if f does "
                                 f"not depend on it" if j < n else "")
                + ", or jacobian= (exact derivatives) if row "
                f"{r} is affine in {what}.", cell=cell, row=r, coordinate=j)
        out[r] = 0.5 * rf @ Hr @ rf + dJ[r] @ rf
    return out


def error_structure(row_errors, sig, rows, phys, dist, method, cells, n):
    """The `DisturbanceStructure` of ``disturbance_rows`` / the physical
    channel, or None when neither was given."""
    if rows is None:
        return None
    E = np.array(row_errors, dtype=float).reshape(len(cells), n)
    if isinstance(rows, str):
        if rows != "auto":
            raise ModelError(f"disturbance_rows must be 'auto', a sequence "
                             f"of rows or None, got {rows!r}.")
        rows = tuple(int(r) for r in np.flatnonzero(sig.any(axis=0)))
    else:
        try:
            rows = tuple(sorted(int(r) for r in np.atleast_1d(rows)))
        except (TypeError, ValueError):
            raise ModelError(f"disturbance_rows must be 'auto', a sequence "
                             f"of rows or None, got {rows!r}.") from None
        if len(set(rows)) != len(rows) or any(not 0 <= r < n for r in rows):
            raise ModelError(f"disturbance_rows {list(rows)} must be "
                             f"distinct rows of f in 0..{n - 1}.")
        for r in range(n):
            if r not in rows and sig[:, r].any():
                k = int(np.argmax(E[:, r] * sig[:, r]))
                raise LinearizationError(
                    f"row {r} of f carries a linearisation error of "
                    f"{E[k, r]:.3g} on cell {cells[k]} (mode {k}) but is not "
                    f"in disturbance_rows {list(rows)}; add row {r}, or pass "
                    "disturbance_rows='auto'.", cell=cells[k], row=r)
    if phys is None and dist > 0:
        # the external disturbance may act in every direction
        D = np.eye(n)
    else:
        cols = [np.eye(n)[:, list(rows)]]
        if phys is not None:
            cols.append(phys)
        M = np.hstack(cols)
        support = np.flatnonzero(np.any(M != 0, axis=1))
        if M.size and np.linalg.matrix_rank(M) == support.size:
            D = np.eye(n)[:, support]      # a coordinate subspace
        elif M.size:
            U, s, _ = np.linalg.svd(M, full_matrices=False)
            tol = max(M.shape) * np.finfo(float).eps * s[0]
            D = U[:, s > tol]
        else:
            D = np.zeros((n, 0))
    inside = np.abs(D @ D.T - np.eye(n)).max(axis=0) <= 1e-12 \
        if D.size else np.zeros(n, dtype=bool)      # unit vectors in range D
    out_rows = [r for r in range(n) if not inside[r]]
    remainder = float(np.max(np.linalg.norm(E[:, out_rows], axis=1))) \
        if out_rows and E.size else 0.0
    return DisturbanceStructure(
        matrix=frozen(D), rows=rows,
        physical=None if phys is None else frozen(phys),
        row_error=frozen(E.max(axis=0) if E.size else np.zeros(n)),
        row_method=tuple(method for _ in range(n)), remainder=remainder)


def _jacobians(point, fvec, jacobian, pts, n, p, cells, boxes, indep=(),
               first=0):
    """A_i, B_i per cell and the error bound dJ (K, n, n + p) of each entry.

    A numerical Jacobian is cleaned with its own error estimate e (from
    `scipy.differentiate.jacobian`): an entry with |J| <= JACOBIAN_NOISE
    * e is rounding noise and becomes exactly 0.  The true entry then
    lies within e + |J| of the 0 kept, so dJ = e + |J - J_clean|: the
    linearisation-error bound counts dJ (``sum_j dJ[k, j] rho_j`` per
    row), and the sampled estimate is measured against the cleaned model
    itself.  The columns of ``indep`` are exactly 0 (f does not depend on
    those coordinates) with dJ = 0; a column that is not noise there
    raises `LinearizationError` naming the row and coordinate.  ``cells``
    may be a chunk of the grid: ``first`` is the mode number of its first
    cell (for the messages)."""
    K = len(cells)
    d = n + p
    As, Bs = np.empty((K, n, n)), np.empty((K, n, p))
    dJ = np.zeros((K, n, d))
    if jacobian is not None:
        for k, cell in enumerate(cells):
            try:
                A, B = jacobian(pts[k, :n].copy(), pts[k, n:].copy())
            except (TypeError, ValueError) as exc:
                raise LinearizationError(
                    f"jacobian(x, u) failed at the centre of cell {cell} "
                    f"(mode {first + k}): {exc}; it must return (A, B).",
                    cell=cell) from exc
            A = np.asarray(A, dtype=float)
            B = np.asarray(B, dtype=float)
            if A.size == n * n and A.ndim < 2:
                A = A.reshape(n, n)
            if B.size == n * p and B.ndim < 2:
                B = B.reshape(n, p)
            if A.shape != (n, n) or B.shape != (n, p):
                raise LinearizationError(
                    f"jacobian(x, u) at the centre of cell {cell} "
                    f"(mode {first + k}) "
                    f"returned A of shape {A.shape} and B of shape "
                    f"{B.shape}; expected ({n}, {n}) and ({n}, {p}).",
                    cell=cell)
            if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
                raise LinearizationError(
                    f"jacobian(x, u) returned NaN/inf at the centre of cell "
                    f"{cell} (mode {first + k}).", cell=cell)
            for c in indep:
                if np.any(A[:, c] != 0):
                    r = int(np.argmax(np.abs(A[:, c])))
                    raise LinearizationError(
                        f"jacobian(x, u) at the centre of cell {cell} (mode "
                        f"{first + k}) has A[{r}, {c}] = {A[r, c]:.3g}, but "
                        f"independent_of says f does not depend on x[{c}]; "
                        f"remove {c} from independent_of or fix the "
                        "Jacobian.", cell=cell, row=r, coordinate=c)
            As[k], Bs[k] = A, B
        return As, Bs, dJ
    from scipy.differentiate import jacobian as sp_jacobian

    def g(Z):
        shp = Z.shape
        flat = Z.reshape(d, -1)
        vals = _columns(point, fvec, n, flat)
        return vals.reshape((n,) + shp[1:])

    # steps well inside each cell's box, so that the differences of an f
    # that is affine per cell stay on one piece
    half = 0.5 * (boxes[1] - boxes[0]).T
    step = np.where(np.isfinite(half) & (half > 0), 0.25 * half, 0.5)
    res = sp_jacobian(g, pts.T.copy(), initial_step=step)   # df (n, d, K)
    df = np.asarray(res.df, dtype=float)
    err = np.asarray(res.error, dtype=float)
    for k, cell in enumerate(cells):
        J = df[:, :, k]
        if not np.all(np.isfinite(J)):
            raise LinearizationError(
                f"the numerical Jacobian of f at the centre of cell {cell} "
                f"(mode {first + k}), x = {fmt_point(pts[k, :n])}, u = "
                f"{fmt_point(pts[k, n:])}, is not finite (f returns NaN/inf "
                "near that point).", cell=cell)
        e = err[:, :, k]
        e = np.where(np.isfinite(e), e, 0.0)
        noise = np.abs(J) <= JACOBIAN_NOISE * e
        for c in indep:
            if not np.all(noise[:, c]):
                r = int(np.argmax(np.abs(J[:, c]) * ~noise[:, c]))
                raise LinearizationError(
                    f"f depends on x[{c}] at the centre of cell {cell} (mode "
                    f"{first + k}): df_{r}/dx_{c} = {J[r, c]:.3g} "
                    f"(estimated error "
                    f"{e[r, c]:.2g}), but independent_of says it does not; "
                    f"remove {c} from independent_of and give x[{c}] a finite "
                    "range (x_range).", cell=cell, row=r, coordinate=c)
        Jc = np.where(noise, 0.0, J)
        dJ[k] = e + np.abs(J - Jc)
        Jc[:, list(indep)] = 0.0
        dJ[k][:, list(indep)] = 0.0
        As[k], Bs[k] = Jc[:, :n], Jc[:, n:]
    return As, Bs, dJ


def output_maps(C, out, pts, n, p, cells):
    if C is not None:
        Cm = np.array(C, dtype=float)
        if Cm.ndim == 1:
            Cm = Cm.reshape(1, -1)
        if Cm.ndim != 2 or Cm.shape[1] != n or not np.all(np.isfinite(Cm)):
            raise DimensionError(
                f"C has shape {Cm.shape}; give a finite (k, {n}) matrix.")
        return [Cm] * len(cells)
    if out is None:
        return [np.eye(n)] * len(cells)
    from scipy.differentiate import jacobian as sp_jacobian
    rtol = get_default("nonlinear.output_rtol")
    Cs = []
    d = n + p
    for k, cell in enumerate(cells):
        x, u = pts[k, :n], pts[k, n:]
        y = out(x, u)

        def g(Z):
            flat = Z.reshape(d, -1)
            vals = np.column_stack([out(flat[:n, j], flat[n:, j])
                                    for j in range(flat.shape[1])])
            return vals.reshape((y.size,) + Z.shape[1:])

        J = np.asarray(sp_jacobian(g, pts[k].copy()).df, dtype=float)
        Ck, Dk = J[:, :n], J[:, n:]
        scale = max(1.0, float(np.linalg.norm(y)),
                    float(np.linalg.norm(Ck, 2) * np.linalg.norm(x)))
        if (np.linalg.norm(Dk) > rtol * scale
                or np.linalg.norm(y - Ck @ x) > rtol * scale):
            raise LinearizationError(
                f"the output map of the system is not y = C x at the centre "
                f"of cell {cell} (mode {k}): ||dh/du|| = "
                f"{np.linalg.norm(Dk):.3g}, ||h - C x|| = "
                f"{np.linalg.norm(y - Ck @ x):.3g}; PWA modes have y = C_i x. "
                "Pass C= explicitly.", cell=cell)
        Ck = np.where(np.abs(Ck) <= rtol * scale, 0.0, Ck)
        Cs.append(Ck)
    return Cs
