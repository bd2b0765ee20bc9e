"""Falsification: the worst disturbance for a run, and how tight the bounds are.

A bound is only useful to a planner if it is close to the error that can
really happen.  `falsify` searches the disturbances ``||w(t)|| <= cbar``
(the concrete system's ``disturbance_bound``) for the one that makes
``max_t ||e(t)||`` largest along a given run (plan u~_2, initial states),
and reports the bounds of decision D9 along that run, so that
``tightness = max trajectory bound / max ||e||`` is measured against the
worst case found instead of one chosen signal.  This is an extension beyond
the paper (which names tighter bounds as future work); the method is
explained on the docs page "Tightness of the bounds" (``theory/tightness``).

Adjoint method (``method="adjoint"``)
    For a fixed sequence of pairs the closed loop is linear time-varying,
    z' = A_p(t) z + b(t) + [I; 0] w, with z = [x_1; x_2] and
    e = C_p z, so e(t*) is affine in w::

        z' e(t*) = z' e_0(t*) + int_0^t* lambda_1(s)' w(s) ds,

    where lambda = Phi(t*, s)' C_p' z solves the adjoint ODE
    lambda' = -A_p(s)' lambda backwards from lambda(t*) = C_p(t*)' z.  Only
    its x_1 block lambda_1 matters, and it obeys
    lambda_1' = -(A_i + B_i K_i)' lambda_1 on its own.  The maximiser over
    ``||w(s)|| <= cbar`` is ``w(s) = cbar lambda_1(s) / ||lambda_1(s)||``
    and the maximum is the support function
    ``z' e_0(t*) + cbar int ||lambda_1(s)|| ds`` (for one mode and no
    switching, exactly the support function of the reachable set).
    Re-simulating with that w can change the sequence of pairs, so the
    search iterates: t* becomes the time of the largest ||e|| of the new run
    and z the direction of e(t*) (this never decreases ||e(t*)|| for a fixed
    sequence), until the sequence of pairs and the value settle.  Several
    starts (t*, z) are run, the best is kept.

Random baseline (``method="random"``)
    Piecewise-constant disturbances with values on the sphere of radius
    cbar, alternating with sign patterns ``cbar * s / sqrt(n)``,
    ``s in {-1, 1}^n``.

Starts run serially, in parallel with joblib (``n_jobs=``), or on a Dask
cluster (``backend="dask"`` with a ``dask.distributed.Client``, or
``backend=<client or scheduler address>``).  All random numbers are drawn
in the calling process before the starts are dispatched, so every backend
gives the same result for the same ``seed``.

The subpackage, by concept:

* `~ctrl_pwa.hierarchy.falsification.search`: `falsify` and its result
  `FalsificationResult`;
* `~ctrl_pwa.hierarchy.falsification.starts`: one start of the search as
  it runs in a worker (the adjoint iteration, a random run, the restart
  off a cell boundary) and `reach_starts`;
* `~ctrl_pwa.hierarchy.falsification.adjoint`: the adjoint step,
  `adjoint_disturbance` and `support_value`;
* `~ctrl_pwa.hierarchy.falsification.disturbances`: the disturbance
  signals that pickle, `GridDisturbance`;
* `~ctrl_pwa.hierarchy.falsification.backends`: serial, joblib and Dask
  execution of the starts;
* `~ctrl_pwa.hierarchy.falsification.figure`: `plot_falsification`.
"""

from .search import FalsificationResult, falsify, FALSIFY_METHODS
from .adjoint import adjoint_disturbance, support_value
from .disturbances import GridDisturbance
from .figure import plot_falsification
from .starts import reach_starts

__all__ = ["FalsificationResult", "falsify", "adjoint_disturbance",
           "support_value", "GridDisturbance", "plot_falsification",
           "FALSIFY_METHODS", "reach_starts"]
