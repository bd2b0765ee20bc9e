"""From a nonlinear model dx/dt = f(x, u) to a PWA model on a box grid.

The paper motivates PWA systems as approximations of nonlinear ones on a
partition, with the affine term c_i(t) of paper eq. (1) covering the
approximation error.  `pwa_from_nonlinear` builds that approximation
(an extension beyond the paper; the derivation is on the docs page
"From a nonlinear model", ``docs/theory.md``):

* the state space is gridded by boxes in chosen coordinates (``edges``);
* on each cell, f is linearised at the cell centre (x_i, u_i):
  A_i = df/dx, B_i = df/du, offset_i = f(x_i, u_i) - A_i x_i - B_i u_i;
* the linearisation error over the cell and the input range,
  ||f(x, u) - (A_i x + B_i u + offset_i)||, is bounded either
  rigorously from a bound H on the second derivatives (Taylor's theorem:
  0.5 H r^2, r the largest distance from the centre in (x, u)), or by a
  sampled estimate (clearly labelled as such), and enters the PWA
  system's ``disturbance_bound``.

The result is a `GriddedPWASystem` (a `~ctrl_pwa.PWASystem` whose regions
are the grid's boxes) with a ``linearization`` report.
"""

import itertools

import numpy as np
import control as ct

from ..cluster import as_client, chunks_for, map_chunks
from ..errors import DimensionError, LinearizationError, ModelError
from ..geometry.grid import cell_bounds, check_edges
from ..simulation.integrator import io_output, io_rhs
from .cell_models import (as_hessian, cell_errors, cell_jacobians,
                          centre_values, error_structure, output_maps)
from .gridded import GriddedPWASystem
from .linearization import CellLinearization, Linearization, frozen
from .pwa_checks import fmt_point

__all__ = ["pwa_from_nonlinear", "SAMPLED_SAFETY", "SAMPLES_PER_CELL"]


#: Default safety factor of the sampled error estimate: the estimate is
#: ``SAMPLED_SAFETY * (largest error seen at the samples)``.
SAMPLED_SAFETY = 2.0


#: Default number of quasi-random (scrambled Halton) samples per cell of
#: the sampled error estimate, in addition to the corners of the cell's
#: (x, u) box.
SAMPLES_PER_CELL = 128


#: Corners of the (x, u) box are added to the samples up to this dimension
#: (2**12 = 4096 corners).
_MAX_CORNER_DIM = 12


def _as_pair(value):
    """A `scipy.optimize.Bounds` (anything with ``lb``/``ub``) as a pair."""
    if hasattr(value, "lb") and hasattr(value, "ub"):
        return value.lb, value.ub
    return value


def _range_size(value, what):
    """Length of a range given as (lower, upper) or a Bounds."""
    value = _as_pair(value)
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise DimensionError(
            f"{what} must be a pair (lower, upper) of arrays or a "
            "scipy.optimize.Bounds.") from None
    return max(np.size(lo), np.size(hi))


def _range(value, size, what):
    """(lo, hi) arrays of length ``size`` (infinite when None); a pair or
    a `scipy.optimize.Bounds`."""
    if value is None:
        return np.full(size, -np.inf), np.full(size, np.inf)
    value = _as_pair(value)
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise DimensionError(
            f"{what} must be a pair (lower, upper) of arrays of length "
            f"{size}.") from None
    lo = np.broadcast_to(np.asarray(lo, dtype=float).reshape(-1)
                         if np.ndim(lo) else float(lo), (size,)).copy() \
        if np.size(lo) in (1, size) else None
    hi = np.broadcast_to(np.asarray(hi, dtype=float).reshape(-1)
                         if np.ndim(hi) else float(hi), (size,)).copy() \
        if np.size(hi) in (1, size) else None
    if lo is None or hi is None:
        raise DimensionError(
            f"{what} must be a pair (lower, upper) of arrays of length "
            f"{size}.")
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ModelError(f"{what} = ({fmt_point(lo)}, {fmt_point(hi)}) needs "
                         "lower <= upper (no NaN).")
    return lo, hi


def _plant_functions(f, vectorized):
    """(f(x, u) for one point, f for columns (d, K), ninputs, nstates, h)."""
    if isinstance(f, ct.NonlinearIOSystem) or isinstance(f, ct.StateSpace):
        sys = f
        if not sys.isctime():
            raise ModelError(f"{sys.name} is discrete-time; give a "
                             "continuous-time system (dt = 0).")

        def point(x, u):
            return io_rhs(sys, 0.0, x, u)

        def out(x, u):
            return io_output(sys, 0.0, x, u)

        return point, None, sys.ninputs, sys.nstates, out
    if not callable(f):
        raise ModelError(
            "f must be a callable f(x, u) -> dx/dt or a "
            f"control.NonlinearIOSystem, got {type(f).__name__}.")
    if vectorized:
        def point(x, u):
            return np.asarray(f(x[:, None], u[:, None]),
                              dtype=float).reshape(-1)
        return point, f, None, None, None

    def point(x, u):
        return np.asarray(f(x, u), dtype=float).reshape(-1)

    return point, None, None, None, None


def _centre(lo, hi, fallback):
    """Centre of [lo, hi] per coordinate; ``fallback`` where infinite."""
    fin = np.isfinite(lo) & np.isfinite(hi)
    c = np.where(fin, 0.5 * (np.where(fin, lo, 0.0) + np.where(fin, hi, 0.0)),
                 fallback)
    return np.clip(c, lo, hi)


def _unit_samples(d, count, seed):
    """Corners of [0, 1]^d (d <= 12) and ``count`` scrambled Halton points."""
    from scipy.stats import qmc
    pts = []
    if d <= _MAX_CORNER_DIM:
        pts.append(np.array(list(itertools.product((0.0, 1.0), repeat=d))))
    if count > 0:
        pts.append(qmc.Halton(d, scramble=True, seed=seed).random(count))
    return np.vstack(pts) if pts else np.zeros((0, d))


def pwa_from_nonlinear(f, edges, *, coords=None, u_range=None,
                       jacobian=None, hessian_bound=None,
                       samples=SAMPLES_PER_CELL, bounded=False,
                       x_range=None, disturbance_bound=0.0,
                       safety=SAMPLED_SAFETY, C=None, nstates=None,
                       ninputs=None, vectorized=False, seed=0, name=None,
                       independent_of=None, disturbance_rows=None,
                       disturbance_matrix=None, client=None):
    """Build a PWA model of dx/dt = f(x, u) on a box grid, with a
    certified or estimated linearisation-error bound per cell.

    An extension beyond the paper, which motivates PWA systems (paper eq.
    (1)) as approximations of nonlinear ones; the derivation is
    in the docs (theory page, section "From a nonlinear model").  On each
    cell i (C order of the grid index), f is linearised at the centre
    (x_i, u_i) of the cell's box, like `control.linearize`::

        A_i = df/dx,  B_i = df/du,  offset_i = f(x_i, u_i) - A_i x_i - B_i u_i

    and ``disturbance_bound[i]`` = (error bound of cell i) +
    ``disturbance_bound``, where the error bound covers
    ||f(x, u) - (A_i x + B_i u + offset_i)|| over the cell's box in
    (x, u): the cell in the gridded coordinates, ``x_range`` in the
    others (and clipping the gridded ones), times ``u_range``.

    Parameters
    ----------
    f : callable or control.NonlinearIOSystem
        ``f(x, u) -> dx/dt`` (ndarrays of length n and p), or a
        continuous-time `control.NonlinearIOSystem` (its update function
        at t = 0 with its own params; its output map must be y = C_i x).
    edges : list of array_like
        Strictly increasing cell edges, one 1-D array per gridded
        coordinate.
    coords : sequence of int, optional
        The state coordinates that ``edges`` grid (default: the first
        ``len(edges)``).
    u_range : (lower, upper), scipy.optimize.Bounds or callable, optional
        Input range (arrays of length p); its centre is the input
        linearisation point (0 where unbounded).  The error bound holds
        for inputs in this range.  A callable ``u_range(x_i) -> (lower,
        upper)`` gives a range per cell from the cell's state point x_i
        (e.g. centred on the torque that holds a robot still there; then
        give ``ninputs``).
    jacobian : callable, optional
        ``jacobian(x, u) -> (A, B)`` with shapes (n, n), (n, p).  Default:
        `scipy.differentiate.jacobian` of f (central differences of
        adaptive order with an error estimate e).  Its entries with ``|J|`` <=
        ``JACOBIAN_NOISE`` * e are rounding noise and become exactly 0
        (a true zero computed as 8e-13 would otherwise couple states
        that are not coupled); the error e + ``|removed value|`` of every
        entry stays in the rigorous bound, and a sampled estimate is
        measured against the cleaned model.
    hessian_bound : float, array_like (n, n + p, n + p) or callable, optional
        A scalar H >= ||d^2 f|| (the second derivative of f in (x, u), as
        a bilinear form, in the Euclidean norm) over every cell's box:
        the rigorous bound 0.5 H r^2 (Taylor's theorem; r the distance
        from the centre to a corner of the box), plus ||dJ||_F r with the
        error dJ of a numerical Jacobian.  H = 0 (f affine on every
        cell) gives an exact model and a zero bound, also on unbounded
        cells.  Or, per row and coordinate (an extension beyond the
        paper), an array with ``H[k][i, j] >= |d^2 f_k / dz_i dz_j|`` over
        the box, z = (x, u): row k's bound is then
        0.5 sum_ij H[k][i, j] rho_i rho_j + sum_j dJ[k, j] rho_j with
        rho_j the largest ``|z_j - z_i,j|`` on the box, so only the
        coordinates f_k is nonlinear in count (a row with H[k] = 0 is
        affine: bound 0), and ``error_bound`` is the norm of the row
        bounds.  Or a callable ``hessian_bound(lower, upper)`` of the box
        in (x, u) returning either form.
    samples : int
        Without ``hessian_bound``: the error is evaluated at the 2^(n+p)
        corners of the box (when n + p <= 12) and at ``samples``
        scrambled Halton points in it (seeded), and the estimate is
        ``safety`` times the largest value.  This is an ESTIMATE, labelled
        ``"sampled"`` in the report, not a proof.
    bounded : bool
        False (default): the outermost cells extend to infinity in the
        gridded coordinates.  True: the model is defined on the grid's
        box only.
    x_range : (lower, upper) or scipy.optimize.Bounds, optional
        Box (arrays of length n) in which the state is assumed to stay:
        it bounds the coordinates that are not gridded (whose centre is
        the linearisation point, 0 where unbounded) and clips the gridded
        ones.  The error bound holds in this box only.
    disturbance_bound : float
        External disturbance bound added to every cell's error bound.
    safety : float
        Safety factor of the sampled estimate (>= 1).
    C : array_like (k, n), optional
        Output matrix of every mode (default: identity, or the
        NonlinearIOSystem's output map linearised per cell).
    nstates, ninputs : int, optional
        Sizes, when they cannot be read from f, ``x_range`` or
        ``u_range``.
    vectorized : bool
        f accepts columns: ``f(X, U)`` with X (n, K), U (p, K) returns
        (n, K).  Much faster for the sampled estimate.
    seed : int
        Seed of the Halton scrambling.
    name : str, optional
        Name of the PWA system.
    independent_of : sequence of int, optional
        State coordinates f does not depend on (e.g. the positions of a
        vehicle).  They need no range (``x_range`` may be infinite there),
        their Jacobian columns are exactly 0 (checked against the
        numerical Jacobian: a column that is not noise raises
        `LinearizationError` naming the row), and they do not enter the
        error bound (rho_j = 0; the samples hold them at the centre).
    disturbance_rows : "auto", sequence of int or None
        Record the structure of the model error (an extension beyond the
        paper): ``"auto"`` finds the rows of f that carry a linearisation
        error on some cell (a nonzero per-row bound, or a sampled error
        above rounding, after the Jacobian cleaning); a sequence states
        them (a row left out that carries an error raises
        `LinearizationError`).  With ``disturbance_matrix`` they give the
        orthonormal D of ``sys.linearization.structure``
        (`DisturbanceStructure`, also ``sys.linearization.
        disturbance_matrix``), in which c_i(t) - offset_i lies.  Default
        None: no structure (``"auto"`` when ``disturbance_matrix`` is
        given).  With ``disturbance_bound > 0`` and no
        ``disturbance_matrix`` the external disturbance may act in every
        direction, so D is the identity.
    disturbance_matrix : array_like (n, q), optional
        The physical disturbance channel: the external disturbance w,
        ||w|| <= ``disturbance_bound``, lies in its range.
    client : dask.distributed.Client, optional
        Compute the cells' values, Jacobians and error bounds (the
        samples, or the Taylor bounds) on the client's workers, in
        contiguous chunks of cells combined in mode order (an extension
        beyond the paper; docs/scale.md, "On a cluster").  ``f``,
        ``jacobian`` and ``hessian_bound`` travel to the workers (Dask
        pickles closures with cloudpickle).  The model is bit for bit the
        one of the serial run, and so is an error (each stage, the
        values, the Jacobians, the bounds, runs on every chunk before the
        next; the first failing chunk's error is raised).  None
        (default): in this process.

    Returns
    -------
    GriddedPWASystem
        Its ``linearization`` attribute (`Linearization`) reports per mode
        the cell, the linearisation point, the error bound and
        ``"rigorous"`` or ``"sampled"``.

    Raises
    ------
    LinearizationError
        f returns NaN/inf or the wrong size, a Jacobian has the wrong
        shape or is not finite, an error bound is asked for over an
        unbounded box, or f has not the structure stated by
        ``independent_of``/``disturbance_rows`` (message, ``.cell``,
        ``.row`` and ``.coordinate`` name the cell, row of f and
        coordinate; the message says which range, ``bounded=True`` or
        ``independent_of=`` to give).  Also when f fails or returns the
        wrong size with a state size guessed from the gridded
        coordinates: the message asks for ``nstates=``.
    ModelError, DimensionError
        Bad edges, ranges or sizes.

    Examples
    --------
    A pendulum, gridded over the angle in 6 cells, with a rigorous bound
    from the bound 1 on the second derivative of sin:

    >>> import numpy as np, ctrl_pwa as cp
    >>> def pendulum(x, u):
    ...     return np.array([x[1], -np.sin(x[0]) - 0.1 * x[1] + u[0]])
    >>> sys = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-np.pi, np.pi, 7)], u_range=([-1], [1]),
    ...     x_range=([-np.pi, -2], [np.pi, 2]), hessian_bound=1.0)
    >>> sys.nmodes, sys.linearization.method
    (6, 'rigorous')
    >>> c = sys.linearization[3]
    >>> np.round(c.x_point, 4).tolist(), round(c.error_bound, 4)
    ([0.5236, 0.0], 2.6371)
    >>> np.round(sys.A(3), 4).tolist()
    [[0.0, 1.0], [-0.866, -0.1]]

    Without ``hessian_bound`` the error is estimated from samples; the
    estimate is much smaller here and says that it is one:

    >>> est = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-np.pi, np.pi, 7)], u_range=([-1], [1]),
    ...     x_range=([-np.pi, -2], [np.pi, 2]), samples=64)
    >>> est.linearization.method, bool(est.linearization[3].error_bound < 0.3)
    ('sampled', True)

    Per-row, per-coordinate second-derivative bounds count only the
    angle, in which the second row alone is nonlinear, and record where
    the error acts:

    >>> H = np.zeros((2, 3, 3)); H[1, 0, 0] = 1.0
    >>> fine = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-np.pi, np.pi, 7)], u_range=([-1], [1]),
    ...     x_range=([-np.pi, -2], [np.pi, 2]), hessian_bound=H,
    ...     disturbance_rows="auto")
    >>> round(fine.linearization[3].error_bound, 4)
    0.1371
    >>> fine.linearization.row_error[3].round(4).tolist()
    [0.0, 0.1371]
    >>> fine.linearization.disturbance_matrix.tolist()
    [[0.0], [1.0]]

    A kinematic car does not depend on its position: with
    ``independent_of`` the position needs no range, and the Jacobian's
    rounding noise in the position columns is exactly 0:

    >>> def car(x, u):
    ...     return np.array([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]),
    ...                      u[0] / 3.0 * np.tan(u[1])])
    >>> from scipy.optimize import Bounds
    >>> kc = cp.pwa_from_nonlinear(
    ...     car, [np.linspace(-np.pi, np.pi, 9)], coords=(2,),
    ...     u_range=Bounds([5, -0.2], [15, 0.2]), independent_of=(0, 1),
    ...     bounded=True, samples=16)
    >>> bool(np.all(kc.A(2)[:, :2] == 0)), kc.linearization.independent_of
    (True, (0, 1))
    """
    client = as_client(client, "pwa_from_nonlinear")
    point, fvec, p_sys, n_sys, out = _plant_functions(f, vectorized)
    if isinstance(f, ct.InputOutputSystem) and name is None:
        name = f"{f.name}_pwa"
    edges = [np.asarray(e, dtype=float) for e in edges] \
        if not isinstance(edges, np.ndarray) or edges.ndim != 1 \
        else [np.asarray(edges, dtype=float)]
    # -- sizes ----------------------------------------------------------
    guessed = False
    n = nstates if nstates is not None else n_sys
    if n is None and x_range is not None:
        n = _range_size(x_range, "x_range")
    if n is None:
        n = len(edges) if coords is None else max(coords) + 1
        guessed = True
    p = ninputs if ninputs is not None else p_sys
    if p is None and u_range is not None and not callable(u_range):
        p = _range_size(u_range, "u_range")
    if p is None:
        raise DimensionError(
            "cannot tell the number of inputs: give u_range=(lower, upper) "
            "or ninputs=.")
    n, p = int(n), int(p)
    coords = tuple(range(len(edges))) if coords is None else \
        tuple(int(c) for c in coords)
    check_edges(edges, coords, n)
    indep = _independent(independent_of, n, coords)
    xlo, xhi = _range(x_range, n, "x_range")
    if callable(u_range):
        ulo, uhi = np.full(p, np.nan), np.full(p, np.nan)   # per cell
    else:
        ulo, uhi = _range(u_range, p, "u_range")
    d = n + p
    free = np.ones(d, dtype=bool)      # the coordinates that enter r
    free[list(indep)] = False
    # -- error method -----------------------------------------------------
    if hessian_bound is not None:
        method = "rigorous"
        if not callable(hessian_bound):
            H0 = as_hessian(hessian_bound, n, d, None, None)
    else:
        method = "sampled"
        samples = int(samples)
        if samples < 0:
            raise ModelError(f"samples must be >= 0, got {samples}.")
        safety = float(safety)
        if not (np.isfinite(safety) and safety >= 1.0):
            raise ModelError(f"safety must be a finite factor >= 1, got "
                             f"{safety!r}.")
    dist = float(disturbance_bound)
    if not (np.isfinite(dist) and dist >= 0):
        raise ModelError(f"disturbance_bound must be finite and >= 0, got "
                         f"{disturbance_bound!r}.")
    phys = _physical_channel(disturbance_matrix, n)
    if disturbance_rows is None and phys is not None:
        disturbance_rows = "auto"
    shape = tuple(e.size - 1 for e in edges)
    cells = list(itertools.product(*(range(s) for s in shape)))
    # -- boxes and linearisation points -----------------------------------
    blo = np.empty((len(cells), d))
    bhi = np.empty((len(cells), d))
    pts = np.empty((len(cells), d))
    for k, cell in enumerate(cells):
        lo, hi = xlo.copy(), xhi.copy()
        clo, chi = cell_bounds(edges, cell, bounded)
        flo, fhi = cell_bounds(edges, cell, True)     # finite edge cell
        fallback = np.zeros(n)
        for dd, c in enumerate(coords):
            lo[c] = max(lo[c], clo[dd])
            hi[c] = min(hi[c], chi[dd])
            if lo[c] >= hi[c]:
                raise LinearizationError(
                    f"cell {cell} (mode {k}) does not meet x_range in "
                    f"coordinate {c}: [{clo[dd]:g}, {chi[dd]:g}] vs "
                    f"[{xlo[c]:g}, {xhi[c]:g}]; widen x_range or change the "
                    "edges.", cell=cell, coordinate=c)
            fallback[c] = 0.5 * (max(flo[dd], lo[c]) + min(fhi[dd], hi[c]))
        blo[k, :n], bhi[k, :n] = lo, hi
        pts[k, :n] = _centre(lo, hi, fallback)
        if callable(u_range):
            try:
                clo_u, chi_u = _range(u_range(pts[k, :n].copy()), p,
                                      f"u_range(x) of cell {cell}")
            except ModelError as err:
                raise LinearizationError(str(err), cell=cell) from None
        else:
            clo_u, chi_u = ulo, uhi
        blo[k, n:], bhi[k, n:] = clo_u, chi_u
        pts[k, n:] = _centre(clo_u, chi_u, 0.0)
    # -- values, Jacobians and error bounds, cell by cell ------------------
    # (in one piece here, or in contiguous chunks on a Dask client's
    # workers: each cell's numbers come from the same code either way)
    K = len(cells)
    ctx = dict(point=point, fvec=fvec, jacobian=jacobian, n=n, p=p,
               guessed=guessed, ngrid=len(edges), indep=indep, free=free,
               method=method, coords=coords,
               hessian_bound=hessian_bound if method == "rigorous" else None,
               H0=H0 if method == "rigorous" and not callable(hessian_bound)
               else None, safety=safety,
               unit=_unit_samples(int(free.sum()), samples, seed)
               if method == "sampled" else None)
    bounds = [(0, K)] if client is None else chunks_for(client, K)

    def parts(**arrays):
        return [dict(first=a, cells=cells[a:b],
                     **{k: v[a:b] for k, v in arrays.items()})
                for a, b in bounds]

    def run(fn, chunked):
        if client is None:
            return [fn(q, ctx) for q in chunked]
        return map_chunks(client, fn, chunked, ctx)

    f0 = np.concatenate(run(centre_values, parts(pts=pts)))
    jac = run(cell_jacobians, parts(pts=pts, blo=blo, bhi=bhi))
    As, Bs, dJ = (np.concatenate([q[j] for q in jac]) for j in range(3))
    jerr = np.linalg.norm(dJ.reshape(len(cells), -1), axis=1)
    offsets = f0 - np.einsum("kij,kj->ki", As, pts[:, :n]) \
        - np.einsum("kij,kj->ki", Bs, pts[:, n:])
    # -- error bounds -------------------------------------------------------
    # rho_j: largest |z_j - z_i,j| over the box; 0 where f does not depend
    # on z_j (its error does not either)
    rho = np.maximum(bhi - pts, pts - blo)
    rho[:, ~free] = 0.0
    radius = np.where(np.all(np.isfinite(rho), axis=1),
                      np.linalg.norm(np.where(np.isfinite(rho), rho, 0.0),
                                     axis=1), np.inf)
    per_cell = [r for q in run(cell_errors, parts(
        pts=pts, blo=blo, bhi=bhi, As=As, Bs=Bs, offsets=offsets, dJ=dJ,
        jerr=jerr, rho=rho, radius=radius)) for r in q]
    reports = []
    row_sig = np.zeros((len(cells), n), dtype=bool)
    for k, (cell, (bound, rows, sig, info)) in enumerate(zip(cells,
                                                             per_cell)):
        row_sig[k] = sig
        reports.append(CellLinearization(
            mode=k, cell=cell, lower=cell_bounds(edges, cell, bounded)[0],
            upper=cell_bounds(edges, cell, bounded)[1],
            x_point=pts[k, :n].copy(), u_point=pts[k, n:].copy(),
            box_lower=blo[k].copy(), box_upper=bhi[k].copy(),
            radius=float(radius[k]), error_bound=float(bound),
            method=method, jacobian_error=float(jerr[k]),
            row_error=frozen(rows), half_widths=frozen(rho[k]),
            jacobian_entry_error=frozen(dJ[k]), **info))
    structure = error_structure([r.row_error for r in reports], row_sig,
                           disturbance_rows, phys, dist, method, cells, n)
    # -- output maps ---------------------------------------------------------
    Cs = output_maps(C, out, pts, n, p, cells)
    modes = [ct.ss(As[k], Bs[k], Cs[k], np.zeros((Cs[k].shape[0], p)))
             for k in range(len(cells))]
    report = Linearization(cells=reports, edges=edges, coords=coords,
                           shape=shape, bounded=bool(bounded), method=method,
                           u_range=u_range if callable(u_range)
                           else (ulo, uhi), x_range=(xlo, xhi),
                           disturbance_bound=dist, independent_of=indep,
                           structure=structure)
    dbound = np.array([r.error_bound for r in reports]) + dist
    sys = GriddedPWASystem(modes, edges, coords, bounded=bounded,
                           offsets=list(offsets), disturbance_bound=dbound,
                           linearization=report, name=name)
    if structure is not None and structure.matrix is not None:
        # the structure seen (disturbance_rows=, disturbance_matrix=) is
        # the model's: w = D c + r, ||c|| <= the cell's bound, ||r|| <= the
        # remainder (docs/theory/structured.md)
        sys = sys.with_disturbance_matrix(
            structure.matrix, disturbance_remainder=structure.remainder)
    return sys


def _independent(value, n, coords):
    """``independent_of`` as a sorted tuple of state indices."""
    if value is None:
        return ()
    try:
        idx = [int(c) for c in np.atleast_1d(np.asarray(value))]
    except (TypeError, ValueError):
        raise ModelError(f"independent_of must be a sequence of state "
                         f"indices, got {value!r}.") from None
    for c in idx:
        if not 0 <= c < n:
            raise ModelError(
                f"independent_of: state coordinate {c} is out of range for "
                f"{n} states (0-based indices).")
        if c in coords:
            raise ModelError(
                f"independent_of: state coordinate {c} is gridded (coords "
                f"{list(coords)}); a coordinate f does not depend on needs "
                "no grid, so drop it from the edges.")
    if len(set(idx)) != len(idx):
        raise ModelError(f"independent_of {idx} repeats a coordinate.")
    return tuple(sorted(idx))


def _physical_channel(value, n):
    if value is None:
        return None
    M = np.array(value, dtype=float)
    if M.ndim == 1 and M.size == n:
        M = M.reshape(n, 1)
    if M.ndim != 2 or M.shape[0] != n or not np.all(np.isfinite(M)):
        raise DimensionError(
            f"disturbance_matrix has shape {M.shape}; give a finite (n, q) = "
            f"({n}, q) matrix whose columns span the directions of the "
            "physical disturbance.")
    return M
