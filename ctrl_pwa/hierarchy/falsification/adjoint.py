"""The adjoint step of the falsification search: the disturbance that
maximises z' e(t*) for a fixed sequence of pairs and the support value it
gives (Proposition F1 on the docs page "Tightness of the bounds"; an
extension beyond the paper).
"""

import numpy as np
from scipy.linalg import expm

__all__ = ["adjoint_disturbance", "support_value"]


# ---------------------------------------------------------------------------
# the adjoint step
# ---------------------------------------------------------------------------
def _acl(asim):
    """A_i + B_i K_i per concrete mode (the x_1 block of the closed loop)."""
    con = asim.concrete
    return [np.asarray(con.As[i] + con.Bs[i] @ asim.K[i], dtype=float)
            for i in range(con.nmodes)]


def cbar_of(asim):
    """The radius of the disturbance ball searched: min_i
    disturbance_bound_i (with the offsets on top, ||offset_i + w|| <=
    c_bound_i holds in every mode)."""
    return float(np.min(np.asarray(asim.concrete.disturbance_bound,
                                   dtype=float)))


def structure_of(asim):
    """(D_i per mode, c_perp) of a structured disturbance, or None for
    the paper's w in the ball (D_i = I).  The searched set of mode i is
    {D_i c + r : ||c|| <= cbar, ||r|| <= c_perp} (docs/theory/structured.md),
    with c_perp = min_i disturbance_remainder_i."""
    con = asim.concrete
    Ds = getattr(con, "disturbance_matrix", None)
    if Ds is None:
        return None
    cperp = float(np.min(np.asarray(con.disturbance_remainder, float)))
    return [np.asarray(D, dtype=float) for D in Ds], cperp


def _worst_push(lam, D, cbar, cperp):
    """argmax of lam' w over {D c + r : ||c|| <= cbar, ||r|| <= cperp},
    and the value lam' w (= cbar ||D' lam|| + cperp ||lam||)."""
    a = D.T @ lam
    na, nl = float(np.linalg.norm(a)), float(np.linalg.norm(lam))
    w = np.zeros(lam.size)
    if na > 0:
        w += cbar * (D @ a) / na
    if nl > 0 and cperp > 0:
        w += cperp * lam / nl
    return w, cbar * na + cperp * nl


def schedule_of(resp):
    """(times, concrete modes) of a response, for the adjoint."""
    return (np.asarray(resp.time, dtype=float),
            np.asarray(resp.active_pairs[:, 0], dtype=int))


def adjoint_disturbance(asim, schedule, z, t_star, grid, *, cbar=None):
    """The disturbance that maximises z' e(t*) for a fixed sequence of
    pairs (Proposition F1 on the docs page "Tightness of the bounds"; an
    extension beyond the paper).

    ``w(s) = cbar lambda_1(s) / ||lambda_1(s)||`` on ``[0, t*]`` with
    lambda_1' = -(A_i + B_i K_i)' lambda_1 backwards from
    ``lambda_1(t*) = C_i(t*)' z`` along the concrete modes of
    ``schedule``; after t* the value at t* is held.

    Parameters
    ----------
    asim : ApproximateSimulation
    schedule : (times, modes)
        Concrete mode ``modes[k]`` active from ``times[k]`` (a response's
        samples, `schedule_of`).
    z : array_like (k,)
        Output direction.
    t_star : float
    grid : array_like (G,)
        Uniform time grid of the returned signal, starting at 0.
    cbar : float, optional
        Radius; default min_i disturbance_bound_i.

    Returns
    -------
    values : ndarray (G, n)
        w on the grid (use `GridDisturbance`).
    lam1_norm : ndarray (G,)
        ||lambda_1|| on the grid (zero after t*), for the support value.

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.falsification import adjoint_disturbance
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> grid = np.linspace(0.0, 1.0, 11)
    >>> W, nl = adjoint_disturbance(asim, ([0.0], [0]), [1.0, 0.0], 1.0,
    ...                             grid)
    >>> W.shape, bool(np.allclose(np.linalg.norm(W, axis=1), 0.15 * 6**0.5))
    ((11, 6), True)
    """
    cbar = cbar_of(asim) if cbar is None else float(cbar)
    grid = np.asarray(grid, dtype=float).reshape(-1)
    st, sm = schedule
    st = np.asarray(st, dtype=float).reshape(-1)
    sm = np.asarray(sm, dtype=int).reshape(-1)
    z = np.asarray(z, dtype=float).reshape(-1)
    n = asim.concrete.nstates
    G = grid.size
    acl = _acl(asim)

    def mode_at(t):
        k = int(np.searchsorted(st, t, side="right") - 1)
        return int(sm[min(max(k, 0), sm.size - 1)])

    t_star = float(min(max(t_star, grid[0]), grid[-1]))
    ks = int(np.searchsorted(grid, t_star, side="right") - 1)
    ks = min(max(ks, 0), G - 1)
    lam = np.zeros((G, n))
    i_star = mode_at(t_star)
    lam_star = asim.concrete.Cs[i_star].T @ z
    # from t* back to grid[ks] (t* need not be a node)
    cache = {}

    def step(i, h):
        key = (i, round(h / max(grid[-1], 1.0), 14))
        E = cache.get(key)
        if E is None:
            E = expm(acl[i].T * h)
            cache[key] = E
        return E

    h0 = t_star - grid[ks]
    lam[ks] = step(mode_at(0.5 * (grid[ks] + t_star)), h0) @ lam_star \
        if h0 > 0 else lam_star
    for k in range(ks - 1, -1, -1):
        h = grid[k + 1] - grid[k]
        lam[k] = step(mode_at(0.5 * (grid[k] + grid[k + 1])), h) @ lam[k + 1]
    struct = structure_of(asim)
    if struct is not None:
        # structured: w(s) = argmax lam_1' w over D_i c + r in the mode of
        # the schedule; nl is the support density per unit cbar
        Ds, cperp = struct
        W = np.zeros((G, n))
        nl = np.zeros(G)
        for k in range(ks + 1):
            W[k], v = _worst_push(lam[k], Ds[mode_at(grid[k])], cbar, cperp)
            nl[k] = v / cbar if cbar > 0 else 0.0
        W[ks + 1:] = _worst_push(lam_star, Ds[i_star], cbar, cperp)[0]
        return W, nl
    nl = np.linalg.norm(lam, axis=1)
    W = np.zeros((G, n))
    good = nl > 0
    W[good] = cbar * lam[good] / nl[good, None]
    # after t*: keep pushing along C' z (the direction at t*)
    nstar = float(np.linalg.norm(lam_star))
    tail = cbar * lam_star / nstar if nstar > 0 else np.zeros(n)
    W[ks + 1:] = tail
    nl[ks + 1:] = 0.0
    return W, nl


def support_value(asim, resp0, z, t_star, grid, *, cbar=None):
    """The predicted maximum of z' e(t*) over ``||w|| <= cbar`` for the
    sequence of pairs of ``resp0`` (a run with w = 0):
    ``z' e_0(t*) + cbar int_0^t* ||lambda_1(s)|| ds`` (trapezoidal rule on
    ``grid``).  Exact for one mode and no switching (the support function
    of the reachable set); an extension beyond the paper (Proposition F1
    on the docs page "Tightness of the bounds").

    Parameters
    ----------
    asim : ApproximateSimulation
        The hierarchical system; its concrete modes give the adjoint.
    resp0 : ApproximateSimulationResponse
        A run with w = 0; its pairs fix the schedule and its error
        e_0(t*) the offset.
    z : array_like (k,)
        Output direction.
    t_star : float
        The time of the error maximised.
    grid : array_like (G,)
        Uniform time grid starting at 0 (the trapezoidal rule's nodes).
    cbar : float, optional
        Radius of the disturbance ball; default min_i
        disturbance_bound_i.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.falsification import support_value
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> r0 = asim.simulate(np.linspace(0, 1, 101), case.x1_0, case.x2_0,
    ...                    case.ubar)
    >>> v = support_value(asim, r0, [1.0, 0.0], 1.0, np.linspace(0, 1, 101))
    >>> bool(v > r0.error[0, -1])
    True
    """
    cbar = cbar_of(asim) if cbar is None else float(cbar)
    _, nl = adjoint_disturbance(asim, schedule_of(resp0), z, t_star, grid,
                                cbar=cbar)
    grid = np.asarray(grid, dtype=float)
    k = np.searchsorted(grid, t_star, side="right")
    integral = float(np.trapezoid(nl[:k], grid[:k])) if k > 1 else 0.0
    e0 = np.array([np.interp(t_star, resp0.time, row) for row in resp0.error])
    return float(np.asarray(z, dtype=float) @ e0) + cbar * integral


