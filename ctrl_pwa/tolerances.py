"""Named numerical tolerances of ctrl_pwa.

Every tolerance used by the library is defined here, with what it is
relative to.  These are the FACTORY values: the library reads the current
values at call time from `ctrl_pwa.defaults` (keys ``"module.name"``, see
`ctrl_pwa.config`), so change them with `ctrl_pwa.set_defaults`, or pass
a tolerance keyword per call.  Assigning to a name here changes nothing.
Relative tolerances are scaled by the size of the data they compare
(matrix norms, right-hand sides, state norms).
"""

__all__ = [
    "CONTAINS_RTOL", "INTERIOR_RTOL", "MATCHING_RTOL", "INJECTIVE_RTOL",
    "HURWITZ_MARGIN", "LMI_MARGIN", "LMI_VERIFY_RTOL", "EVENT_TOL",
    "DEFAULT_RTOL", "DEFAULT_ATOL", "DIRECTION_RTOL", "VERTEX_DEDUP_RTOL",
    "DISTURBANCE_BOUND_RTOL", "CROSS_CHECK_RTOL", "LAM_SEARCH_RTOL",
    "PLAN_CHECK_RTOL", "PLAN_MARGIN_GROWTH",
    "LAM_SEARCH_FLOOR", "LAM_SEARCH_STOP_RTOL", "RADIUS_CAP_RTOL", "RECESSION_TOL",
    "VERTEX_RANK_RTOL", "REDUNDANCY_RTOL", "BALANCE_MIN_SPREAD",
    "BALANCE_ZERO_RTOL",
    "SCALING_SPREAD",
    "REBUILD_RTOL",
    "EVENT_MARGIN_RTOL", "PARALLEL_RTOL", "FACET_NUDGE_RTOL",
    "OUTPUT_LINEAR_RTOL", "JOINT_GROUP_RTOL",
    "CG_OBJECTIVE_RTOL", "CG_REDUCE_ROWS", "BLOCK_SDP_TOL", "BLOCK_SDP_ACCEPT",
    "BLOCK_SDP_MAX_ITER",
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

#: A matrix is Hurwitz when max Re(eig) < -HURWITZ_MARGIN * max(1, s), with
#: s = min(||A||, ||balanced A||) (`ctrl_pwa.is_hurwitz`: the units of the
#: state do not matter).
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

#: `plan` re-checks the solver's plan in numpy (abstraction run recomputed
#: from u~_2 by the exact discretisation): a linear constraint of the
#: program may be violated by at most ``PLAN_CHECK_RTOL * max(1, |f_k|,
#: ||x||)`` (relative to the constraint's data and the state size) before
#: the plan is refused.  The guarantee itself is then checked against the
#: certified bound without any tolerance.
PLAN_CHECK_RTOL = 1e-6

#: The "trajectory" margin iteration of `plan` sets the next margin to
#: ``(1 + PLAN_MARGIN_GROWTH)`` times the plan's own bound, relative to
#: that bound, so the fixed point is reached with a little slack.
PLAN_MARGIN_GROWTH = 0.02

#: The bisection for the feasibility limit gives up (no feasible lambda)
#: once its upper end is below this fraction of the initial upper bracket.
LAM_SEARCH_FLOOR = 1e-6

#: The golden section of the lambda search also stops when no lambda in its
#: bracket can improve the best sampled bound by more than this fraction of
#: it, by the lower envelope of the secants through its samples (exact for
#: a bound convex in lambda, an estimate otherwise; relative to the best
#: bound).  0 runs the golden section to `LAM_SEARCH_RTOL` (issue 21
#: item 6; the measured effect is in docs/solvers.md).
LAM_SEARCH_STOP_RTOL = 1e-3

#: `Polyhedron.chebyshev_center` solves with a radius cap; a radius within
#: this fraction of the cap is re-checked without it (relative to the cap).
RADIUS_CAP_RTOL = 1e-12

#: `Polyhedron.is_bounded`: the set is unbounded when some recession
#: direction d in the unit box (E d >= 0, rows normalised) has a coordinate
#: larger than this (absolute: d lives in [-1, 1]^n).
RECESSION_TOL = 1e-9

#: `Polyhedron.vertices`: n active rows define a vertex when their smallest
#: singular value exceeds this fraction of the largest (rows normalised).
VERTEX_RANK_RTOL = 1e-10

#: A row of {E x >= f} is dropped as redundant only when the others imply
#: it with the margin ``REDUNDANCY_RTOL * max(1, |f_k| / ||E_k||)``
#: (distance along the unit normal; far above the LP solver's 1e-7, so a
#: row kept is never a sliver cut off; `ctrl_pwa.geometry.redundancy`).
REDUNDANCY_RTOL = 1e-6

#: `certify` balances the joint state (a diagonal similarity by powers of
#: two, undone in the certificate) when the balancing factors spread by
#: more than this ratio; a problem whose balancing is the identity is
#: solved as stated.  1: balance whenever the balancing changes anything.
#: Powers of two make the balanced problem an exact rescaling, and the
#: balanced solve is the more accurate one: with 1024 (before issue 19's
#: last item) Case 1 (factors up to 32) and Case 2 (up to 8) were solved
#: unbalanced, 6e-5 and 2e-4 relative above their balanced optimum, and
#: Case 1 in the units T = diag(1, 1, 1e2, 1e2, 1e4, 1e4) (factors up to
#: 512) got a bound 1.4e-3 away from the same problem in metres
#: (`benchmarks/bench_trust.py`, tests/test_scaling.py).
BALANCE_MIN_SPREAD = 1.0

#: The balancing ignores entries below this fraction of the largest entry
#: of the pair's joint data (rounding noise such as B R - P G ~ 1e-17;
#: relative to the largest absolute entry of A', B1, B2 and C' of that
#: pair, so that a matrix made only of rounding noise counts as zero).
BALANCE_ZERO_RTOL = 1e-14

#: A solver failure is blamed on the units of the states (instead of lambda
#: or the gains) when the entries of A', B and C' still span more than this
#: ratio (largest / smallest nonzero magnitude) after balancing.
SCALING_SPREAD = 1e8

#: `pwa_from_nonlinear` with a `control.NonlinearIOSystem`: its output map
#: must be y = C_i x on every cell.  At each linearisation point the
#: direct feedthrough ||dh/du|| and the affine part ||h(x, u) - C_i x|| may
#: be at most this fraction of max(1, ||h(x, u)||, ||dh/dx|| ||x||).
OUTPUT_LINEAR_RTOL = 1e-8

#: ``ApproximateSimulation.certify(s_procedure=False)`` solves one LMI for
#: joint systems whose matrices (A', B'_1, B'_2, C') agree to within this
#: fraction of max(1, largest entry); the certificate is then re-verified
#: on every pair, so this only decides how much work is shared.
JOINT_GROUP_RTOL = 1e-10

#: `load` accepts a rebuilt joint system (A', B1, B2, C', Ebar, Delta) that
#: differs from the saved one by at most this much, relative to
#: max(1, largest entry of the saved matrix).  Rebuilding from the saved P
#: and gains is bit-exact with the same library versions; the slack is for
#: other BLAS/LAPACK builds.
REBUILD_RTOL = 1e-9

#: Row events of a segment that starts on (or rounding-wise just outside)
#: a facet are shifted so that they start at this small positive slack,
#: relative to ``max(1, |f_k|, ||E_k|| ||z||)``; far below CONTAINS_RTOL,
#: far above rounding noise.
EVENT_MARGIN_RTOL = 1e-12

#: Two region rows are the same hyperplane when their unit normals agree
#: to this much (``1 - abs(cos)`` below it) and so do their normalised
#: right-hand sides, relative to ``max(1, abs(f))``.
PARALLEL_RTOL = 1e-9

#: One-sided limits at a facet (Filippov semantics): a mode's field and
#: state-dependent inputs are evaluated at the point moved into the mode's
#: region by this distance, relative to max(1, ||z||).
FACET_NUDGE_RTOL = 1e-10

#: An adjoint start of `ctrl_pwa.falsify` has settled when max ||e|| changed
#: by less than this fraction of itself between two simulations (and the
#: sequence of pairs is the same); relative to max ||e||.
FALSIFY_SETTLE_RTOL = 1e-6
__all__ += ["FALSIFY_SETTLE_RTOL"]

#: Strictness margin of the per-pair decay SDP of `ctrl_pwa.pair_decay_rates`
#: (relative to max(1, ||Abar||, ||Cbar||^2)); it only steers the solver,
#: the numpy re-verification decides.  Smaller than `LMI_MARGIN` because
#: with M fixed a margin on (L3) is a margin on lambda_p times the smallest
#: eigenvalue of M, which can be tiny on the x_2 block.
PAIR_DECAY_MARGIN = 1e-9
__all__ += ["PAIR_DECAY_MARGIN"]

#: Share of the step from each pair's current decay rate lambda_p to its
#: largest feasible rate for the current M that `optimise_pair_rates`
#: takes before re-solving M (a dimensionless ratio in (0, 1]; below 1 it
#: leaves the re-solved M room to move away from the edge of (L3)).
PAIR_DECAY_FRACTION = 0.9
#: Iteration cap of `optimise_pair_rates` (a count: each iteration is one
#: SDP per pair plus one certify solve and one simulation).
PAIR_DECAY_MAX_ITER = 5
__all__ += ["PAIR_DECAY_FRACTION", "PAIR_DECAY_MAX_ITER"]

#: Constraint generation: a pair outside the working set is accepted when
#: its objective term (sum_k w_k^2 ||M^½ B_k||^2 + (lam/2)^2 m) exceeds
#: the master problem's tau by at most this fraction of tau, so the final
#: objective is within this relative amount of the optimum over all pairs
#: (relative to tau).
CG_OBJECTIVE_RTOL = 1e-5

#: Constraint generation states each lifted cell's S-procedure on the rows
#: the other rows do not imply (`ctrl_pwa.geometry.redundancy`; a hyperplane
#: arrangement repeats every hyperplane in every cell).  False: on every
#: row, as given.
CG_REDUCE_ROWS = True

#: The interior-point master of constraint generation (`ctrl_pwa.certification.block_sdp`)
#: stops when its duality gap and its primal and dual infeasibilities,
#: each relative to the size of the data (1 + largest entry), are below
#: this (Clarabel's default gap tolerance).
BLOCK_SDP_TOL = 1e-8

#: On masters of many pairs it often stalls before BLOCK_SDP_TOL: the
#: Schur complement becomes singular to rounding (measured: eigenvalues
#: 1e-14 of the unit-diagonal matrix, in directions of M that only the
#: trace regulariser fixes).  Its best iterate is then used ("inaccurate")
#: when its relative gap and infeasibilities are below this.  The
#: certificate is verified in numpy anyway; the objective is then within
#: this (plus CG_OBJECTIVE_RTOL) of the optimum.  Above it the round is
#: solved by Clarabel.
BLOCK_SDP_ACCEPT = 1e-5

#: Iteration cap of that solver (a count); when it is reached the loop
#: solves the round's master with Clarabel instead.
BLOCK_SDP_MAX_ITER = 80

#: The default LQR gains of a system with at least LQR_BATCH_MIN distinct
#: modes (A_i, B_i) are solved together, by the matrix sign function of
#: the stacked Hamiltonians (`ctrl_pwa.synthesis.interface_design`); with
#: fewer, each mode is solved by `control.lqr` (a count).
LQR_BATCH_MIN = 32
#: A Riccati solution X of that batch is accepted when its residual
#: ||A'X + XA - XGX + Q||_F is at most this fraction of
#: ||Q||_F + 2 ||A'X||_F + ||XGX||_F (the sizes of the terms it cancels);
#: a mode above it is solved again by `control.lqr`.
LQR_RESIDUAL_RTOL = 1e-10
__all__ += ["LQR_BATCH_MIN", "LQR_RESIDUAL_RTOL"]
