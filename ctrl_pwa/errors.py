"""Exception and warning types of ctrl_pwa.

Every error that ctrl_pwa raises on purpose is a subclass of `PWAError`,
which is itself a `ValueError`, so ``except ValueError`` keeps working for
code written against python-control.  Messages name the offending mode,
region or pair and say what to change.
"""

__all__ = [
    "PWAError", "ModelError", "DimensionError", "RegionError",
    "OutsideDomainError", "MatchingError", "GainError", "CertificateError",
    "SimulationError", "SignalError",
    "PWAWarning", "SwitchingLimitWarning", "SlidingWarning",
    "ChatteringWarning", "StiffnessWarning",
]


class PWAError(ValueError):
    """Base class of every error raised by ctrl_pwa."""


class ModelError(PWAError):
    """Invalid model data: NaN/inf entries, D != 0, discrete-time modes."""


class DimensionError(ModelError):
    """Sizes that do not fit: modes, regions, gains or signals."""


class RegionError(PWAError):
    """Empty, lower-dimensional or overlapping regions, or a gap."""


class OutsideDomainError(PWAError):
    """A state lies outside every region of a PWA system.

    Attributes
    ----------
    state : ndarray or None
        The offending state.
    time : float or None
        The time at which it was reached (None outside a simulation).
    """

    def __init__(self, message, state=None, time=None):
        super().__init__(message)
        self.state = state
        self.time = time


class MatchingError(PWAError):
    """The matching equations H = C_i P, P F_j = A_i P + B_i Q have no
    (accurate enough) solution, or P is not injective.

    Attributes
    ----------
    pair : tuple or None
        The (concrete, abstraction) mode pair, 0-based, that fails worst.
    residual : float or None
        Its relative residual.
    """

    def __init__(self, message, pair=None, residual=None):
        super().__init__(message)
        self.pair = pair
        self.residual = residual


class GainError(PWAError):
    """A gain does not stabilise: A_i + B_i K_i or F_j + G_j L_j is not
    Hurwitz, or a gain cannot be designed."""


class CertificateError(PWAError):
    """The simulation-function LMIs are infeasible, or a solver's answer
    failed the independent numpy re-verification.

    Attributes
    ----------
    pair : tuple or None
        The pair whose LMI is tightest (most violated).
    margin : float or None
        Its smallest eigenvalue margin (negative means violated).
    """

    def __init__(self, message, pair=None, margin=None):
        super().__init__(message)
        self.pair = pair
        self.margin = margin


class SimulationError(PWAError):
    """The hybrid simulation cannot proceed (integrator failure, bad
    options)."""


class SignalError(SimulationError, DimensionError):
    """An input or disturbance signal has the wrong shape or non-finite
    values."""


class PWAWarning(UserWarning):
    """Base class of ctrl_pwa's warnings."""


class SwitchingLimitWarning(PWAWarning):
    """A simulation stopped at ``max_switches`` (Zeno or chattering)."""


class SlidingWarning(PWAWarning):
    """A sliding motion stopped or could not be continued."""


class ChatteringWarning(SwitchingLimitWarning):
    """A simulation stopped because the right-hand side chatters inside one
    integrator call (a discontinuity of the field inside a region, e.g. a
    state-dependent disturbance with sign(); status ``"chattering"``)."""


class StiffnessWarning(PWAWarning):
    """An explicit integrator ran at its stability limit: the mode is stiff;
    an implicit method (``method="Radau"`` or ``"LSODA"``) is much faster."""
