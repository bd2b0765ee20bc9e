"""Exact event-based hybrid simulation: signals, the pure-numpy switching
logic, the one adapter to scipy's and python-control's private API
(``integrator``), `simulate_hybrid` (``hybrid``), its run loop (``run``)
on the engine of a run (``engine``), and its results.
"""

from .signals import Signal, as_signal, HOLDS
from .switching import one_sided
from .results import Switch, HybridTrajectory, HybridResponse
from .hybrid import simulate_hybrid

__all__ = ["Signal", "as_signal", "HOLDS", "one_sided", "Switch",
           "HybridTrajectory", "HybridResponse", "simulate_hybrid"]
