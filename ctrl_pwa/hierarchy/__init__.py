"""The hierarchy: `ApproximateSimulation` (the facade, Theorems 1 and 2),
guaranteed planning on the abstraction (`plan`) and the search for the
worst disturbance (`falsify`), and the reachable tube of the error
(`reach_bound`).
"""

from .falsification import (FalsificationResult, falsify,
                            adjoint_disturbance, support_value,
                            GridDisturbance, plot_falsification,
                            FALSIFY_METHODS, reach_starts)
from .planning import Plan, plan
from .reach import (ReachBound, ReachWindow, reach_bound, covering_directions,
                    COVERS, DEFAULT_COVERS, ReachMargins, reach_margins,
                    reach_guarantee)
from .approx import ApproximateSimulation, ApproximateSimulationResponse

__all__ = ["FalsificationResult", "falsify",
           "adjoint_disturbance", "support_value", "GridDisturbance",
           "plot_falsification", "FALSIFY_METHODS", "reach_starts", "Plan",
           "plan",
           "ReachBound", "ReachWindow", "reach_bound", "covering_directions",
           "COVERS", "DEFAULT_COVERS", "ReachMargins", "reach_margins",
           "reach_guarantee",
           "ApproximateSimulation", "ApproximateSimulationResponse"]
