"""Named numerical tolerances of ctrl_pwa.

Every tolerance used by the library is defined here, with what it is
relative to.  Functions take them as keyword defaults so that a user can
override any of them per call.  Relative tolerances are scaled by the size
of the data they compare (matrix norms, right-hand sides, state norms).
"""

__all__ = [
    "CONTAINS_RTOL", "INTERIOR_RTOL", "MATCHING_RTOL", "INJECTIVE_RTOL",
    "HURWITZ_MARGIN", "LMI_MARGIN", "LMI_VERIFY_RTOL", "EVENT_TOL",
    "DEFAULT_RTOL", "DEFAULT_ATOL", "DIRECTION_RTOL", "VERTEX_DEDUP_RTOL",
    "DISTURBANCE_BOUND_RTOL", "CROSS_CHECK_RTOL", "LAM_SEARCH_RTOL",
    "CG_OBJECTIVE_RTOL",
]

#: Membership x in {E x >= f}: a row may be violated by at most
#: ``CONTAINS_RTOL * max(1, |f_k|, ||E_k|| ||x||)``.
CONTAINS_RTOL = 1e-9

#: A polyhedron has a non-empty interior when its Chebyshev radius exceeds
#: ``INTERIOR_RTOL * max(1, ||chebyshev centre||)``.
INTERIOR_RTOL = 1e-7

#: The matching equations are solved when the relative residual
#: ``||res|| / max(1, ||data||)`` is below this value.
MATCHING_RTOL = 1e-8

#: P is injective when sigma_min(P) > INJECTIVE_RTOL * sigma_max(P).
INJECTIVE_RTOL = 1e-9

#: A matrix is Hurwitz when max Re(eig) < -HURWITZ_MARGIN * max(1, ||A||).
HURWITZ_MARGIN = 1e-9

#: Margin imposed on strict LMIs in the solver, relative to the problem scale.
LMI_MARGIN = 1e-7

#: Re-verification of a returned certificate: an LMI X >= 0 passes when
#: lambda_min(X) >= -LMI_VERIFY_RTOL * max(1, ||X||).
LMI_VERIFY_RTOL = 1e-9

#: Switching instants are located to within this many seconds.
EVENT_TOL = 1e-9

#: Default relative integrator tolerance (users compare trajectories and
#: bounds, so the default is well below rtol = 1e-6).
DEFAULT_RTOL = 1e-8

#: Default absolute integrator tolerance.
DEFAULT_ATOL = 1e-10

#: A vector field f "points into" a region through an active row e when
#: ``e . f >= -DIRECTION_RTOL * ||e|| * ||f||`` (relative to ||e|| ||f||).
DIRECTION_RTOL = 1e-9

#: Two vertices are the same point when they differ by at most this much,
#: relative to max(1, ||vertex||).
VERTEX_DEDUP_RTOL = 1e-8

#: A disturbance sample may exceed the stated bound by this relative amount
#: before a response is flagged (the bounds assume ||c|| <= c_bar).
DISTURBANCE_BOUND_RTOL = 1e-9

#: `cross_check` agreement tolerance: largest accepted relative difference
#: ``abs(a - b) / max(abs(a), abs(b))`` between the certify objectives
#: (the optimal value of the same convex SDP) of the two backends, each
#: recomputed in numpy from the returned numbers; relative to the
#: objective itself.  Both default solvers stop at relative gaps of about
#: 1e-8; the largest difference measured on the test problems (Cases 1
#: and 2, both structures, 11 random systems) was 1.5e-7, so 1e-5 leaves a
#: wide margin while still catching a wrongly stated LMI.
CROSS_CHECK_RTOL = 1e-5

#: The lambda search stops when its bracket is narrower than this fraction
#: of the feasibility limit lam_max (both the bisection and the
#: golden-section stage).
LAM_SEARCH_RTOL = 1e-2

#: Constraint generation: a pair outside the working set is accepted when
#: its objective term (sum_k w_k^2 ||M^½ B_k||^2 + (lam/2)^2 m) exceeds
#: the master problem's tau by at most this fraction of tau, so the final
#: objective is within this relative amount of the optimum over all pairs
#: (relative to tau).
CG_OBJECTIVE_RTOL = 1e-5
