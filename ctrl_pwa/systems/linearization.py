"""The report of `pwa_from_nonlinear`: per cell the linearisation point,
the error bound and how it was obtained (`CellLinearization`), the grid
(`Linearization`), and the directions of the model error
(`DisturbanceStructure`).

An extension beyond the paper, which motivates PWA systems (paper eq.
(1)) as approximations of nonlinear ones; derivation on the docs page
"From a nonlinear model", ``docs/theory.md``.
"""

from dataclasses import dataclass, field

import numpy as np

from ..config import get_default

__all__ = ["Linearization", "CellLinearization"]


@dataclass(frozen=True, eq=False)
class CellLinearization:
    """How one mode of a `GriddedPWASystem` was obtained: the mode
    (A_i, B_i, offset_i) of paper eq. (1) on one cell and the bound of
    its linearisation error, which enters the certificate as the
    disturbance bound of that mode (an extension beyond the paper, see
    the theory page, "From a nonlinear model").

    Attributes
    ----------
    mode : int
        Mode (and region) index in the PWA system.
    cell : tuple of int
        Grid index of the cell, one entry per gridded coordinate.
    lower, upper : ndarray
        The cell's bounds in the gridded coordinates (``-inf``/``inf`` for
        the outermost cells with ``bounded=False``).
    x_point, u_point : ndarray
        The linearisation point (x_i, u_i).
    box_lower, box_upper : ndarray (n + p,)
        The box in (x, u) over which ``error_bound`` holds: the cell,
        clipped by ``x_range``, times the input range.
    radius : float
        Largest distance from (x_i, u_i) to a point of the box.
    error_bound : float
        Bound on ||f(x, u) - (A_i x + B_i u + offset_i)|| over the box.
    method : {"rigorous", "sampled"}
        ``"rigorous"``: 0.5 H r^2 from the given second-derivative bound
        (plus ||dJ||_F r for the estimated error dJ of a numerical
        Jacobian).  ``"sampled"``: an *estimate*, ``safety`` times the
        largest error at the samples; not a proof.
    samples : int
        Number of points where the error was evaluated (0 for rigorous).
    sampled_max : float or None
        The largest error at the samples (before the safety factor).
    safety : float or None
        Safety factor of a sampled estimate.
    hessian_bound : float, ndarray (n, n + p, n + p) or None
        H used by a rigorous bound: a scalar (a bound on the Euclidean
        norm of the second derivative) or the per-row, per-coordinate
        bounds ``H[k][i, j] >= |d^2 f_k / dz_i dz_j|`` (read-only).
    jacobian_error : float
        Frobenius norm of ``jacobian_entry_error`` (0 for a user-supplied
        Jacobian).
    row_error : ndarray (n,)
        Bound (rigorous) or estimate (sampled) of
        ``|f_k(x, u) - (A_i x + B_i u + offset_i)_k|`` over the box, per
        row k of f (read-only).
        Rows that are 0 carry no linearisation error.  ``error_bound``
        bounds the Euclidean norm of the whole vector.
    half_widths : ndarray (n + p,)
        rho_j, the largest ``|z_j - z_i,j|`` over the box, per coordinate of
        z = (x, u); 0 for the coordinates of ``independent_of``, which do
        not enter the bound (read-only).
    jacobian_entry_error : ndarray (n, n + p)
        Error bound dJ of each entry of the numerical Jacobian [A_i, B_i]
        after the noise cleaning: scipy's error estimate, plus the
        removed value for entries set to 0 (read-only; zeros for a
        user-supplied Jacobian).

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> sys = cp.pwa_from_nonlinear(lambda x, u: x ** 2 + u, [[0.0, 1.0]],
    ...                             u_range=([-1.0], [1.0]), bounded=True,
    ...                             hessian_bound=2.0)
    >>> c = sys.linearization[0]
    >>> c.cell, c.method, c.x_point.tolist(), round(c.error_bound, 6)
    ((0,), 'rigorous', [0.5], 1.25)
    """

    mode: int
    cell: tuple
    lower: np.ndarray
    upper: np.ndarray
    x_point: np.ndarray
    u_point: np.ndarray
    box_lower: np.ndarray
    box_upper: np.ndarray
    radius: float
    error_bound: float
    method: str
    samples: int = 0
    sampled_max: float = None
    safety: float = None
    hessian_bound: float = None
    jacobian_error: float = 0.0
    row_error: np.ndarray = None
    half_widths: np.ndarray = None
    jacobian_entry_error: np.ndarray = None

    @property
    def is_estimate(self):
        """True for a sampled estimate (not a proven bound)."""
        return self.method == "sampled"

    def contains(self, x, u, *, rtol=None):
        """Whether (x, u) lies in the box where ``error_bound`` holds
        (an extension beyond the paper: the box of the cell's error bound,
        see the theory page, "From a nonlinear model").

        Membership is relative, as in `Polyhedron.contains`
        (``polyhedron.contains_rtol``).

        Parameters
        ----------
        x : array_like (n,)
            State.
        u : array_like (p,)
            Input.
        rtol : float, optional
            Relative membership tolerance; default
            ``defaults["polyhedron.contains_rtol"]``.

        Returns
        -------
        bool

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> sys = cp.pwa_from_nonlinear(lambda x, u: x ** 2 + u,
        ...                             [[0.0, 1.0]], u_range=([-1.0], [1.0]),
        ...                             bounded=True, hessian_bound=2.0)
        >>> c = sys.linearization[0]
        >>> c.contains([0.5], [0.0]), c.contains([0.5], [2.0])
        (True, False)
        """
        rtol = get_default("polyhedron.contains_rtol", rtol)
        z = np.concatenate([np.asarray(x, dtype=float).reshape(-1),
                            np.asarray(u, dtype=float).reshape(-1)])
        tol = rtol * np.maximum(1.0, np.abs(z))
        return bool(np.all(z >= self.box_lower - tol)
                    and np.all(z <= self.box_upper + tol))


@dataclass(frozen=True, eq=False)
class DisturbanceStructure:
    """The directions in which the model error of a `GriddedPWASystem`
    acts (an extension beyond the paper): the rows of f that carry a
    linearisation error, together with the physical disturbance channel,
    as an orthonormal matrix D.  On every cell's error box,

        c_i(t) - offset_i = eps_i(x, u) + w(t)  lies in range(D)

    up to ``remainder`` (a bound on the part outside range(D), from rows
    whose error is rounding noise only), so the PWA model reads
    dx/dt = A_i x + B_i u + offset_i + D xi with ||xi|| <=
    ``disturbance_bound[i]``.  Built by `pwa_from_nonlinear` with
    ``disturbance_rows=`` / ``disturbance_matrix=``; recorded as
    ``sys.linearization.structure``.

    Attributes
    ----------
    matrix : ndarray (n, q)
        D, orthonormal columns spanning the unit vectors of ``rows`` and
        the columns of ``physical`` (exactly those unit vectors when the
        span is a coordinate subspace).  Read-only.
    rows : tuple of int
        Rows of f whose linearisation error enters D.
    physical : ndarray (n, r) or None
        The user's physical disturbance channel (``disturbance_matrix=``);
        None: the external disturbance acts in every direction when
        ``disturbance_bound > 0`` (then D is the identity) and not at all
        when it is 0.
    row_error : ndarray (n,)
        Largest per-row error bound over the cells (read-only).
    row_method : tuple of str
        ``"rigorous"`` or ``"sampled"`` per row of f: whether the row's
        error is a proven bound or an estimate.
    remainder : float
        Bound on the part of the linearisation error outside range(D)
        (largest over the cells of the norm of the row errors that were
        left out as rounding noise); 0 when every row with an error is
        in D.

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> def pendulum(x, u):
    ...     return np.array([x[1], -np.sin(x[0]) + u[0]])
    >>> H = np.zeros((2, 3, 3)); H[1, 0, 0] = 1.0     # |d2 f_1/dx0^2| <= 1
    >>> sys = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-1, 1, 5)], u_range=([-1], [1]),
    ...     x_range=([-1, -2], [1, 2]), hessian_bound=H,
    ...     disturbance_rows="auto")
    >>> st = sys.linearization.structure
    >>> st.rows, st.matrix.tolist(), st.row_method
    ((1,), [[0.0], [1.0]], ('rigorous', 'rigorous'))
    """

    matrix: np.ndarray
    rows: tuple
    physical: np.ndarray
    row_error: np.ndarray
    row_method: tuple
    remainder: float = 0.0


@dataclass(eq=False)
class Linearization:
    """Per-mode report of `pwa_from_nonlinear` (the ``linearization``
    attribute of a `GriddedPWASystem`): how each mode of paper eq.
    (1) was linearised and its error bound (an extension beyond
    the paper, see the theory page, "From a nonlinear model").

    ``report[i]`` is the `CellLinearization` of mode i.

    Attributes
    ----------
    cells : list of CellLinearization
        One per mode, in mode order.
    edges : list of ndarray
        Cell edges, one array per gridded coordinate.
    coords : tuple of int
        The gridded state coordinates.
    shape : tuple of int
        Number of cells along each gridded coordinate.
    bounded : bool
        Whether the outermost cells end at the outermost edges.
    method : {"rigorous", "sampled"}
    u_range, x_range : (ndarray, ndarray)
        The input range (or the callable giving it per cell) and the state
        range used for the error boxes.
    disturbance_bound : float
        The external disturbance bound added to every error bound.
    meta : dict
        Further settings of the linearisation (free-form, for reports).
    independent_of : tuple of int
        State coordinates f does not depend on (they need no range and do
        not enter the error bound).
    structure : DisturbanceStructure or None
        The disturbance directions, when ``disturbance_rows`` or
        ``disturbance_matrix`` was given (see also ``disturbance_matrix``,
        ``row_error``).

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> sys = cp.pwa_from_nonlinear(lambda x, u: np.sin(x) + u,
    ...                             [np.linspace(-1, 1, 5)],
    ...                             u_range=([-1.0], [1.0]), bounded=True)
    >>> rep = sys.linearization
    >>> len(rep), rep.method, rep.shape, rep.is_estimate
    (4, 'sampled', (4,), True)
    >>> bool(rep.max_error_bound < 0.1)
    True
    """

    cells: list
    edges: list
    coords: tuple
    shape: tuple
    bounded: bool
    method: str
    u_range: tuple
    x_range: tuple
    disturbance_bound: float = 0.0
    meta: dict = field(default_factory=dict)
    independent_of: tuple = ()
    structure: DisturbanceStructure = None

    def __len__(self):
        return len(self.cells)

    def __getitem__(self, i):
        return self.cells[i]

    def __iter__(self):
        return iter(self.cells)

    @property
    def error_bounds(self):
        """Error bound of every mode, ndarray (nmodes,)."""
        return np.array([c.error_bound for c in self.cells])

    @property
    def max_error_bound(self):
        """Largest error bound over the modes."""
        return float(self.error_bounds.max())

    @property
    def is_estimate(self):
        """True when the bounds are sampled estimates, not proofs."""
        return self.method == "sampled"

    @property
    def row_error(self):
        """Per-row linearisation error of every mode, read-only ndarray
        (nmodes, n): ``row_error[i, k]`` bounds (or, sampled, estimates)
        ``|f_k - (A_i x + B_i u + offset_i)_k|`` over cell i's error box
        (without the external ``disturbance_bound``)."""
        out = np.array([c.row_error for c in self.cells], dtype=float)
        out.flags.writeable = False
        return out

    @property
    def row_method(self):
        """``"rigorous"`` or ``"sampled"`` per row of f, tuple."""
        n = self.cells[0].row_error.size if self.cells else 0
        return tuple(self.method for _ in range(n))

    @property
    def disturbance_matrix(self):
        """The orthonormal D (n, q) of the disturbance structure, or None
        when none was asked for (the identity: the model error may act
        in every direction).  Read-only; see `DisturbanceStructure`."""
        return None if self.structure is None else self.structure.matrix

    def mode_of_cell(self, cell):
        """Mode index of the grid cell ``cell`` (C order): the region of
        paper eq. (1) that the cell is.

        Parameters
        ----------
        cell : sequence of int
            Grid index, one entry per gridded coordinate.

        Returns
        -------
        int

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> sys = cp.pwa_from_nonlinear(
        ...     lambda x, u: np.zeros(2) + u.sum(), [[0, 1, 2], [0, 1, 2, 3]],
        ...     u_range=([0.0], [1.0]), bounded=True, hessian_bound=0.0)
        >>> sys.linearization.mode_of_cell((1, 2))
        5
        """
        return int(np.ravel_multi_index(tuple(int(k) for k in cell),
                                        self.shape))

    def __str__(self):
        b = self.error_bounds
        kind = ("sampled ESTIMATE (not a proof)" if self.is_estimate
                else "rigorous (Taylor, second-derivative bound)")
        lines = [f"Linearization: {len(self)} cells {self.shape} over "
                 f"coordinates {list(self.coords)}, "
                 f"{'bounded' if self.bounded else 'outer cells unbounded'}",
                 f"  error bound: {kind}",
                 f"  max {b.max():.4g}, mean {b.mean():.4g}, min "
                 f"{b.min():.4g}"]
        if self.is_estimate:
            c = self.cells[0]
            lines.append(f"  {c.samples} samples per cell, safety factor "
                         f"{c.safety:g}")
        if self.disturbance_bound:
            lines.append(f"  plus an external disturbance bound "
                         f"{self.disturbance_bound:g}")
        if self.independent_of:
            lines.append(f"  f independent of states "
                         f"{list(self.independent_of)}")
        if self.structure is not None:
            st = self.structure
            lines.append(f"  disturbance directions: rows {list(st.rows)}"
                         + ("" if st.physical is None else
                            " and the physical channel")
                         + f" -> D of {st.matrix.shape[1]} columns"
                         + (f", remainder {st.remainder:.3g}"
                            if st.remainder else ""))
        return "\n".join(lines)


def frozen(a):
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a
