"""`ApproximateSimulation`: the façade that ties the method together.

Given a concrete PWA system Sigma (paper eq. (1)) and an
abstraction, a linear `control.StateSpace` Sigma' (paper eq.
(2), Theorem 1) or a `PWASystem` Sigma'' (paper eq.
(3), Theorem 2), it

1. finds the admissible pairs (i, j) and solves the matching equations
   (paper eqs. (6), (9)) for one
   common P and a Q_ij per pair (decisions D3, D4, D5);
2. designs the interface gains K_i, L_j, R_ij (paper eqs. (10), (21), D1);
3. certifies a simulation function with the LMIs (paper eqs. (14),
   (15), (25), (26)) through picos, re-verified
   in numpy;
4. simulates the hierarchical closed loop (paper Fig. 1) with exact
   event-based switching of both systems, and returns the output error
   together with the three bounds of decision D9.

The subpackage, by concept:

* `~ctrl_pwa.hierarchy.approx.facade`: `ApproximateSimulation`, its
  construction, data and tasks (planning, reach, falsification);
* `~ctrl_pwa.hierarchy.approx.certified`: its certificate and a-priori
  bounds;
* `~ctrl_pwa.hierarchy.approx.closed_loop`: the simulation of its closed
  loop and the interface input;
* `~ctrl_pwa.hierarchy.approx.response`: `ApproximateSimulationResponse`.
"""

from .facade import ApproximateSimulation
from .response import ApproximateSimulationResponse

__all__ = ["ApproximateSimulation", "ApproximateSimulationResponse"]
