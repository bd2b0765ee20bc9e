"""The paper's two simulation cases (Section IV), ready to use.

`case1` is "PWA by linear" (Section IV-A), `case2` is "PWA by PWA"
(Section IV-B).  The paper gives the models and gains but no plan and no
initial states; the plans here start in the first region and end in a
target disc in the last one, crossing every region (see the tutorials
docs/tutorials/case1.md and case2.md).
Parameters follow the paper; the case-2 regions are read as E x >= f with
the listed f (design decision D6, see the docs' "Design decisions" page).

Examples
--------
>>> import ctrl_pwa as cp
>>> case = cp.cases.case1()
>>> case.concrete.nmodes, case.concrete.nstates, case.kappa
(3, 6, 8.0)
>>> case2 = cp.cases.case2()
>>> case2.concrete.nmodes, case2.abstraction.nmodes, case2.kappa
(5, 3, 12.0)
"""

from dataclasses import dataclass, field

import control as ct
import numpy as np

from .polyhedron import Polyhedron
from .pwa import PWASystem

__all__ = ["PaperCase", "case1", "case2", "paper_disturbance"]


def paper_disturbance(n):
    """The paper's lumped term c(t) = (-0.1 + 0.05 sin t) 1_n.

    Its Euclidean bound is 0.15 sqrt(n) (design decision D8).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> c = cp.cases.paper_disturbance(2)
    >>> c(0.0)
    array([-0.1, -0.1])
    """
    ones = np.ones(n)

    def c(t):
        return (-0.1 + 0.05 * np.sin(t)) * ones

    return c


@dataclass
class PaperCase:
    """Everything needed to reproduce one of the paper's cases.

    Attributes
    ----------
    name : str
    concrete : PWASystem
        The concrete system Sigma (paper eq. (PWA_concrete_simulation)).
    abstraction : control.StateSpace or PWASystem
        Sigma' (eq. (PWA_abstract_simulation)) or Sigma''
        (eq. (PWA_abstract_simulation_1)).
    K : list of ndarray
        Interface gains K_i per concrete mode.
    L : list of ndarray
        Abstraction input transformations L_j (eq. (abstraction_ioft)).
    kappa : float
        The kappa used in the paper's figures.
    disturbance : callable
        c(t) of the paper.
    disturbance_bound : float
        Euclidean bound on c (D8).
    ubar : callable
        The plan u~_2(t): the abstraction follows a smooth path from the
        start disc to the target disc (16 s in case 1, 10 s in case 2),
        then holds.
    x1_0, x2_0 : ndarray
        Initial states.
    T : float
        Final time.
    start, target : tuple
        ``(centre, radius)`` of the start and target discs (output space).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> case.name, case.T, case.target[1]
    ('case1', 20.0, 0.3)
    """

    name: str
    concrete: object
    abstraction: object
    K: list
    L: list
    kappa: float
    disturbance: object
    disturbance_bound: float
    ubar: tuple
    x1_0: np.ndarray
    x2_0: np.ndarray
    T: float
    start: tuple
    target: tuple
    bounds: tuple = field(default=((-4.0, 4.0), (-1.5, 4.0)))


def _smooth_plan(path, dpath, T_move, gain):
    """u~_2(t) that makes x_2' = -gain x_2 + u~_2 follow ``path`` exactly.

    The path is traversed with the smoothstep s = 3 r^2 - 2 r^3,
    r = t / T_move, and held at its end afterwards; with x_2(0) = path(0),
    u~_2 = gain path(s) + path'(s) s' gives x_2(t) = path(s(t)).
    """

    def ubar(t):
        r = min(max(t / T_move, 0.0), 1.0)
        s = r * r * (3.0 - 2.0 * r)
        ds = 6.0 * r * (1.0 - r) / T_move
        return gain * path(s) + dpath(s) * ds

    return ubar


def _blk(*rows):
    return np.block([[np.asarray(b, dtype=float) for b in r] for r in rows])


def case1():
    """Case 1: a 3-mode triple integrator tracked by a single integrator.

    Paper Section IV-A: A_i = [[0, I, 0], [0, 0, I], [0, 0, 0]],
    B_1 = 0.5 B_2 = 2 B_3 = [0; 0; I], C_i = [I 0 0], cone regions
    ``p_1 <= -|p_2|``, ``p_2 >= |p_1|``, ``p_1 >= |p_2|`` on the position p; abstraction
    x_2' = u_2 with u_2 = -x_2 + u~_2 (L = -I);
    K_1 = 2 K_2 = 0.5 K_3 = -[52 I, 52.3 I, 13 I]; kappa = 8.

    The three cones leave the sector ``p_2 < -|p_1|`` uncovered, as in the
    paper; the plan stays in the upper half plane.

    Returns
    -------
    PaperCase

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> case.concrete.mode(case.x1_0), case.concrete.mode([3.0, 0.5, 0, 0, 0, 0])
    (0, 2)
    """
    Z, I = np.zeros((2, 2)), np.eye(2)
    A = _blk([Z, I, Z], [Z, Z, I], [Z, Z, Z])
    B1 = _blk([Z], [Z], [I])
    Bs = [B1, 2.0 * B1, 0.5 * B1]           # B_1 = 0.5 B_2 = 2 B_3
    C = _blk([I, Z, Z])
    modes = [ct.ss(A, B, C, np.zeros((2, 2))) for B in Bs]
    E11 = np.array([[-1.0, 1.0], [-1.0, -1.0]])
    E21 = np.array([[-1.0, 1.0], [1.0, 1.0]])
    E31 = -E11
    regions = [Polyhedron(np.hstack([Ei, np.zeros((2, 4))]), np.zeros(2))
               for Ei in (E11, E21, E31)]
    dbound = 0.15 * np.sqrt(6)
    concrete = PWASystem(modes, regions, disturbance_bound=dbound,
                         name="case1_concrete")
    abstraction = ct.ss(np.zeros((2, 2)), I, I, np.zeros((2, 2)),
                        name="case1_abstraction")
    K1 = -np.hstack([52.0 * I, 52.3 * I, 13.0 * I])
    K = [K1, 0.5 * K1, 2.0 * K1]            # K_1 = 2 K_2 = 0.5 K_3
    L = [-I]
    # Plan: an arc over the top from the start disc (region 1) through
    # region 2 to the target disc (region 3); x_2' = -x_2 + u~_2.
    start, target = np.array([-3.0, 0.5]), np.array([3.0, 0.5])

    def path(s):
        th = np.pi * (1.0 - s)
        return np.array([3.0 * np.cos(th), 0.5 + 2.5 * np.sin(th)])

    def dpath(s):
        th = np.pi * (1.0 - s)
        return np.pi * np.array([3.0 * np.sin(th), -2.5 * np.cos(th)])

    ubar = _smooth_plan(path, dpath, 16.0, 1.0)
    x2_0 = start.copy()
    x1_0 = np.concatenate([start + np.array([-0.1, -0.1]), np.zeros(4)])
    return PaperCase(
        name="case1", concrete=concrete, abstraction=abstraction, K=K, L=L,
        kappa=8.0, disturbance=paper_disturbance(6),
        disturbance_bound=dbound, ubar=ubar, x1_0=x1_0,
        x2_0=x2_0, T=20.0, start=(start, 0.3), target=(target, 0.3),
        bounds=((-4.0, 4.0), (-1.0, 4.0)))


def case2():
    """Case 2: a 5-mode PWA system tracked by a 3-mode PWA abstraction.

    Paper Section IV-B: A_i = eta_i1 [[I, I], [0, I]],
    B_i = eta_i2 [0; I], C_i = [I 0], with
    ``eta_.1 = eta_.2 = (1, 1, 2, 0.5, 0.5)``; five strips of the first position
    coordinate (-inf, -1.5], [-1.5, -0.5], [-0.5, 0.5], [0.5, 1.5],
    [1.5, inf) (D6); abstraction F_j = eta_j I (eta = 1, 2, 0.5),
    G_j = H_j = I on ``p_1 <= -0.5``, ``|p_1| <= 0.5``, ``p_1 >= 0.5``, with
    u_2 = -k_j x_2 + u~_2, k = (3, 4, 2.5) so every F_j + G_j L_j = -2 I;
    K_1 = K_2 = 2 K_3 = 0.5 K_4 = 0.5 K_5 = -[50 I, 10 I]; kappa = 12.

    Returns
    -------
    PaperCase

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case2()
    >>> [case.concrete.mode([p, 0, 0, 0]) for p in (-2, -1, 0, 1, 2)]
    [0, 1, 2, 3, 4]
    """
    Z, I = np.zeros((2, 2)), np.eye(2)
    eta1 = [1.0, 1.0, 2.0, 0.5, 0.5]
    eta2 = [1.0, 1.0, 2.0, 0.5, 0.5]
    C = _blk([I, Z])
    modes = [ct.ss(e1 * _blk([I, I], [Z, I]), e2 * _blk([Z], [I]), C,
                   np.zeros((2, 2))) for e1, e2 in zip(eta1, eta2)]
    e = np.array([1.0, 0.0, 0.0, 0.0])
    breaks = [-1.5, -0.5, 0.5, 1.5]
    regions = [Polyhedron([-e], [-breaks[0]])]
    for lo, hi in zip(breaks[:-1], breaks[1:]):
        regions.append(Polyhedron([e, -e], [lo, -hi]))
    regions.append(Polyhedron([e], [breaks[-1]]))
    dbound = 0.15 * np.sqrt(4)
    concrete = PWASystem(modes, regions, disturbance_bound=dbound,
                         name="case2_concrete")
    ea = np.array([1.0, 0.0])
    etas = [1.0, 2.0, 0.5]
    amodes = [ct.ss(eta * I, I, I, Z) for eta in etas]
    aregions = [Polyhedron([-ea], [0.5]),
                Polyhedron([ea, -ea], [-0.5, -0.5]),
                Polyhedron([ea], [0.5])]
    abstraction = PWASystem(amodes, aregions, name="case2_abstraction")
    K1 = -np.hstack([50.0 * I, 10.0 * I])
    K = [K1, K1, 0.5 * K1, 2.0 * K1, 2.0 * K1]
    L = [-k * I for k in (3.0, 4.0, 2.5)]
    # Plan: left to right across the five strips with a gentle bend;
    # x_2' = -2 x_2 + u~_2 in every abstraction mode.
    start, target = np.array([-2.5, 0.0]), np.array([2.5, 0.5])

    def path(s):
        return np.array([-2.5 + 5.0 * s, 0.5 * s + 0.4 * np.sin(np.pi * s)])

    def dpath(s):
        return np.array([5.0, 0.5 + 0.4 * np.pi * np.cos(np.pi * s)])

    ubar = _smooth_plan(path, dpath, 10.0, 2.0)
    x2_0 = start.copy()
    x1_0 = np.concatenate([start + np.array([-0.1, 0.1]), np.zeros(2)])
    return PaperCase(
        name="case2", concrete=concrete, abstraction=abstraction, K=K, L=L,
        kappa=12.0, disturbance=paper_disturbance(4),
        disturbance_bound=dbound, ubar=ubar,
        x1_0=x1_0, x2_0=x2_0, T=14.0, start=(start, 0.3),
        target=(target, 0.3), bounds=((-3.5, 3.5), (-1.5, 2.0)))
