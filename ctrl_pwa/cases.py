"""The paper's two simulation cases (Section IV), ready to use, and a
nonlinear two-link arm (`two_link_arm`, beyond the paper).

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

import time as _time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .errors import ModelError
from .systems.nonlinear import pwa_from_nonlinear
from .geometry.polyhedron import Polyhedron
from .systems.pwa import PWASystem

__all__ = ["PaperCase", "case1", "case2", "paper_disturbance",
           "ARM_PARAMETERS", "arm_mass", "arm_gravity", "arm_dynamics",
           "ArmCase", "two_link_arm"]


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
        The concrete system Sigma (paper eq. (28)).
    abstraction : control.StateSpace or PWASystem
        Sigma' (paper eq. (29)) or Sigma''
        (paper eq. (30)).
    K : list of ndarray
        Interface gains K_i per concrete mode.
    L : list of ndarray
        Abstraction input transformations L_j (paper eq. (4)).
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


# ---------------------------------------------------------------------------
# beyond the paper: a nonlinear plant (docs: tutorial "A two-link arm")
# ---------------------------------------------------------------------------
#: Parameters of the planar two-link arm of `two_link_arm`: point masses
#: [kg] at the ends of links of length [m], gravity [m/s^2], and the
#: inertia of each joint's motor [kg m^2] (it adds to the diagonal of M).
ARM_PARAMETERS = dict(m1=1.0, m2=1.0, l1=0.5, l2=0.5, g=9.81, jm=0.05)


def arm_mass(q2, m1=1.0, m2=1.0, l1=0.5, l2=0.5, g=None, jm=0.05):
    """Inertia matrix M(q) of the two-link arm (depends on q2 only),
    shape (2, 2) + shape(q2).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> cp.cases.arm_mass(0.0).tolist()      # arm stretched out
    [[1.3, 0.5], [0.5, 0.3]]
    """
    c2 = np.cos(q2)
    a = m2 * l1 * l2 * c2
    m11 = (m1 + m2) * l1 ** 2 + m2 * l2 ** 2 + 2 * a + jm
    m12 = m2 * l2 ** 2 + a
    m22 = m2 * l2 ** 2 + jm + 0 * c2
    return np.array([[m11, m12], [m12, m22]])


def arm_gravity(q1, q2, m1=1.0, m2=1.0, l1=0.5, l2=0.5, g=9.81, jm=None):
    """Gravity torques g(q) of the two-link arm (angles from the
    horizontal, q2 relative to link 1).

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> np.round(cp.cases.arm_gravity(0.0, 0.0), 4).tolist()
    [14.715, 4.905]
    """
    c1, c12 = np.cos(q1), np.cos(q1 + q2)
    return np.array([(m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12,
                     m2 * g * l2 * c12])


def arm_dynamics(x, u, m1=1.0, m2=1.0, l1=0.5, l2=0.5, g=9.81, jm=0.05):
    """dx/dt of a fully actuated planar two-link arm in a vertical plane.

    x = (q1, q2, q1', q2'), u = joint torques (2,).  M(q) q'' + C(q, q') q'
    + g(q) = u with point masses at the link ends and a motor inertia jm
    at each joint (`ARM_PARAMETERS`).  Works on single
    points and on columns (x of shape (4, K), u of shape (2, K)).

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> x = np.array([0.3, 1.0, 0.0, 0.0])
    >>> hold = cp.cases.arm_gravity(0.3, 1.0)       # torque that holds it
    >>> bool(np.abs(cp.cases.arm_dynamics(x, hold)).max() < 1e-12)
    True
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    q1, q2, v1, v2 = x[0], x[1], x[2], x[3]
    M = arm_mass(q2, m1, m2, l1, l2, jm=jm)
    h = m2 * l1 * l2 * np.sin(q2)
    rhs1 = u[0] + h * (2 * v1 * v2 + v2 ** 2)
    rhs2 = u[1] - h * v1 ** 2
    gq = arm_gravity(q1, q2, m1, m2, l1, l2, g)
    rhs1, rhs2 = rhs1 - gq[0], rhs2 - gq[1]
    det = M[0, 0] * M[1, 1] - M[0, 1] ** 2
    a1 = (M[1, 1] * rhs1 - M[0, 1] * rhs2) / det
    a2 = (M[0, 0] * rhs2 - M[0, 1] * rhs1) / det
    return np.array([v1, v2, a1, a2])


@dataclass
class ArmCase:
    """The two-link arm of `two_link_arm`, ready to certify and simulate.

    Attributes
    ----------
    plant : callable
        The true nonlinear f(x, u) (`arm_dynamics`).
    concrete : GriddedPWASystem
        Its PWA model from `~ctrl_pwa.pwa_from_nonlinear`.
    abstraction : control.StateSpace
        Joint-space double integrator x_2 = (q_ref, q_ref'), y_2 = q_ref.
    P : ndarray (4, 4)
        Identity: x~ = x_1 - x_2 is the full tracking error.
    K : list of ndarray
        Computed-torque gains per mode: A_i + B_i K_i = [[0, I], [-kp I,
        -kd I]] in every mode.
    L : ndarray (2, 4)
        [-kp2 I, -kd2 I].
    ubar : callable
        The plan u~_2(t) that makes x_2 follow ``path`` exactly.
    path : callable
        q_ref(t): a quintic blend from ``q_start`` to ``q_end``.
    x1_0, x2_0 : ndarray
    T : float
    lam : float
        A decay rate that certifies (the closed loops decay at kd/2 and
        kd2/2).
    disturbance_bound : float
        The external disturbance bound (on top of the linearisation
        error).
    ubar_sup, x2_sup : float
        sup ||u~_2|| and sup ||x_2|| of the plan (for the certificate's
        objective and the a-priori precision).
    build_time : float
        Seconds `pwa_from_nonlinear` took.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> arm = cp.cases.two_link_arm(cells=4)
    >>> arm.concrete.nmodes, arm.concrete.linearization.method
    (16, 'sampled')
    """

    plant: object
    concrete: object
    abstraction: object
    P: np.ndarray
    K: list
    L: np.ndarray
    ubar: object
    path: object
    x1_0: np.ndarray
    x2_0: np.ndarray
    T: float
    lam: float
    disturbance_bound: float
    ubar_sup: float
    x2_sup: float
    build_time: float = 0.0
    q_start: np.ndarray = None
    q_end: np.ndarray = None


def _quintic(r):
    r = min(max(r, 0.0), 1.0)
    return (r ** 3 * (10 - 15 * r + 6 * r * r),
            30 * r ** 2 * (1 - r) ** 2,
            60 * r * (1 - r) * (1 - 2 * r))


def _position_row_remainder(conc, om):
    """Per mode, a rigorous bound on the position rows of
    f(x, u) - (A_i x + B_i u + offset_i) over the cell's box: f's position
    rows are om * x[2:] exactly, so the deviation is the affine
    dA x + dB u + d_off, bounded by ||[dA dB]|| max ||z|| + ||d_off||."""
    out = []
    exact = np.hstack([np.zeros((2, 2)), om * np.eye(2)])
    for i, rep in enumerate(conc.linearization):
        dAB = np.hstack([conc.A(i)[:2] - exact, conc.B(i)[:2]])
        zmax = np.maximum(np.abs(rep.box_lower), np.abs(rep.box_upper))
        doff = np.asarray(conc.offsets[i][:2], dtype=float)
        out.append(np.linalg.norm(dAB, 2) * np.linalg.norm(zmax)
                   + np.linalg.norm(doff))
    # a little above, for the rounding of this bound itself
    return np.asarray(out) * (1.0 + 1e-12) + 1e-300


def two_link_arm(cells=10, *, q1_range=(-1.0, 1.0), q2_range=(0.6, 2.2),
                 vmax=0.8, torque_margin=1.5, disturbance_bound=0.05,
                 samples=128, safety=2.0, hessian_bound=None, kp=100.0,
                 kd=20.0, kp2=16.0, kd2=8.0, q_start=(-0.75, 0.85),
                 q_end=(0.75, 2.05), T_move=5.0, T=7.0,
                 velocity_scale=1.0, structured=False):
    """A planar two-link arm with gravity (n = 4, fully actuated) as a PWA
    system gridded over the joint angles, with a joint-space double
    integrator as the abstraction (an example beyond the paper; see the
    tutorial "A two-link arm").

    The arm's PWA model comes from `~ctrl_pwa.pwa_from_nonlinear` on a
    ``cells`` x ``cells`` grid of (q1, q2), joint rates in [-vmax, vmax]
    and, per cell, torques within ``torque_margin`` of the range of
    torques that hold the arm still at the cell's corners.  The abstraction
    x_2 = (q_ref, q_ref'), x_2' = [[0, I], [0, 0]] x_2 + [0; I] u_2 fits
    the matching equations with P = I: A_i P + B_i Q_i = F needs
    Q_i = -B_i^+ A_i [only the acceleration rows], and R_i = B_i^+ P G
    gives B_i R_i = P G, so the plan enters the error dynamics not at all.

    Parameters
    ----------
    cells : int or (int, int)
        Cells along q1 and q2 (10 gives 100 modes, 30 gives 900).
    q1_range, q2_range : (float, float)
        The gridded joint ranges [rad] (the elbow stays bent, q2 > 0).
    vmax, torque_margin : float
        Joint-rate range [rad/s] and torque margin around the holding
        torques [N m] over which the linearisation error is bounded.
    disturbance_bound : float
        External disturbance bound [rad/s^2], added to each cell's
        linearisation bound.
    samples, safety, hessian_bound
        Passed to `~ctrl_pwa.pwa_from_nonlinear`.
    kp, kd : float
        Computed-torque gains of the interface.
    kp2, kd2 : float
        Abstraction gains, L = [-kp2 I, -kd2 I].
    q_start, q_end : (float, float)
        Ends of the joint-space path.
    T_move, T : float
        Duration of the move and of the run [s].
    velocity_scale : float
        omega > 0: model the arm in the coordinates (q, q'/omega) (and the
        abstraction in (q_ref, q_ref'/omega)).  The trajectories and the
        error e = q - q_ref are the same, but the linearisation error and
        the disturbance, which act on q'' only, shrink by omega in these
        coordinates, while the bounds (which let c push in any direction)
        stay as they are; omega ~ sqrt(kp) balances the closed loop.  The
        ``plant``, states and ``disturbance_bound`` of the result are in
        the scaled coordinates.
    structured : bool
        True: state what the arm's model error really is, a push on the
        accelerations.  The concrete system gets the disturbance matrix
        D = [0; I] (``disturbance_bound`` then bounds the acceleration
        error, docs/theory/structured.md), and as remainder the rigorous
        bound, over each cell's box, of the PWA model's deviation in the
        position rows (q' is linear, so this is only the rounding of the
        Jacobian, about 1e-14).  This replaces the hand scaling of
        ``velocity_scale``.  False (default): the paper's unstructured
        disturbance.

    Returns
    -------
    ArmCase

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> arm = cp.cases.two_link_arm(cells=3)
    >>> arm.concrete.nmodes, arm.concrete.grid_shape
    (9, (3, 3))
    >>> np.round(arm.path(arm.T), 6).tolist()
    [0.75, 2.05]
    """
    c1, c2 = (cells, cells) if np.ndim(cells) == 0 else cells
    edges = [np.linspace(q1_range[0], q1_range[1], int(c1) + 1),
             np.linspace(q2_range[0], q2_range[1], int(c2) + 1)]

    half = [0.5 * (e[1] - e[0]) for e in edges]

    def u_range(x):
        hold = np.array([arm_gravity(x[0] + a * half[0], x[1] + b * half[1])
                         for a in (-1, 1) for b in (-1, 1)])
        return hold.min(axis=0) - torque_margin, \
            hold.max(axis=0) + torque_margin

    om = float(velocity_scale)
    if not (np.isfinite(om) and om > 0):
        raise ModelError(f"two_link_arm: velocity_scale must be a finite "
                         f"number > 0 (omega in q'/omega), got "
                         f"{velocity_scale!r}.")
    if om == 1.0:
        plant = arm_dynamics
    else:
        def plant(x, u):
            """The arm in the coordinates (q, q'/omega)."""
            x = np.asarray(x, dtype=float)
            xv = np.concatenate([x[:2], om * x[2:]])
            f = arm_dynamics(xv, u)
            return np.concatenate([f[:2], f[2:] / om])
    t0 = _time.perf_counter()
    conc = pwa_from_nonlinear(
        plant, edges, coords=(0, 1), u_range=u_range, ninputs=2,
        x_range=([-np.inf, -np.inf, -vmax / om, -vmax / om],
                 [np.inf, np.inf, vmax / om, vmax / om]),
        bounded=True, samples=samples, safety=safety,
        hessian_bound=hessian_bound,
        disturbance_bound=disturbance_bound / om,
        C=np.hstack([np.eye(2), np.zeros((2, 2))]), vectorized=True,
        name=f"arm{int(c1)}x{int(c2)}")
    if structured:
        conc = conc.with_disturbance_matrix(
            np.vstack([np.zeros((2, 2)), np.eye(2)]),
            _position_row_remainder(conc, om))
    build = _time.perf_counter() - t0
    Z, I = np.zeros((2, 2)), np.eye(2)
    absys = ct.ss(np.block([[Z, om * I], [Z, Z]]), np.vstack([Z, I / om]),
                  np.hstack([I, Z]), Z, name="joint_integrator")
    Ks = []
    for i in range(conc.nmodes):
        A, B = conc.A(i), conc.B(i)
        Mi = np.linalg.inv(B[2:])          # B_i = [0; M_i^-1 / omega]
        Ks.append(Mi @ (np.hstack([-kp / om * I, -kd * I]) - A[2:]))
    L = np.hstack([-kp2 * I, -kd2 * om * I])
    qa, qb = np.asarray(q_start, float), np.asarray(q_end, float)

    def path(t):
        return qa + (qb - qa) * _quintic(t / T_move)[0]

    def ubar(t):
        s, ds, dds = _quintic(t / T_move)
        q = qa + (qb - qa) * s
        dq = (qb - qa) * ds / T_move
        ddq = (qb - qa) * dds / T_move ** 2
        return kp2 * q + kd2 * dq + ddq

    ts = np.linspace(0.0, T, 601)
    ub = np.array([ubar(t) for t in ts])
    xs = np.array([np.concatenate([path(t), (qb - qa) * _quintic(
        t / T_move)[1] / T_move / om]) for t in ts])
    x0 = np.concatenate([qa, [0.0, 0.0]])
    return ArmCase(plant=plant, concrete=conc, abstraction=absys,
                   P=np.eye(4), K=Ks, L=L, ubar=ubar, path=path,
                   x1_0=x0.copy(), x2_0=x0.copy(), T=float(T),
                   lam=min(kd, kd2) / 2.0,
                   disturbance_bound=float(disturbance_bound) / om,
                   ubar_sup=float(np.linalg.norm(ub, axis=1).max()),
                   x2_sup=float(np.linalg.norm(xs, axis=1).max()),
                   build_time=build, q_start=qa, q_end=qb)
