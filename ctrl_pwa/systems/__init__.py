"""The concrete systems: `PWASystem` (paper eq. (1)), its
simulation, and PWA models of nonlinear plants (`pwa_from_nonlinear`).
"""

from .pwa_simulation import simulate_pwa
from .pwa import PWASystem
from .partition import PartitionReport
from .gridded import GriddedPWASystem
from .linearization import Linearization, CellLinearization
from .nonlinear import pwa_from_nonlinear, SAMPLED_SAFETY, SAMPLES_PER_CELL

__all__ = ["simulate_pwa", "PWASystem", "PartitionReport",
           "pwa_from_nonlinear", "GriddedPWASystem", "Linearization",
           "CellLinearization", "SAMPLED_SAFETY", "SAMPLES_PER_CELL"]
