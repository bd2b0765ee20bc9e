"""Result types of a hybrid (switched) simulation.

`Switch` (one discrete transition), `HybridTrajectory` (what
`ctrl_pwa.simulation.hybrid.simulate_hybrid` returns) and `HybridResponse` (the
`control.TimeResponseData` of a PWA system, returned by
`ctrl_pwa.systems.pwa_simulation.simulate_pwa` and `PWASystem.simulate`).  Plain
containers: nothing here integrates or decides anything.
"""

from dataclasses import dataclass, field as _dc_field

import numpy as np
import control as ct

from ..errors import warn_deprecated
from ..present.plotting import plot_hybrid_response
from ..present.tables import hybrid_table

__all__ = ["Switch", "HybridTrajectory", "HybridResponse"]


@dataclass(frozen=True)
class Switch:
    """One discrete transition of a hybrid run: the active mode i of paper
    eq. (1) (or pair (i, j)) changes, or a sliding motion starts
    or ends.

    Attributes
    ----------
    time : float
        Switching instant.
    from_mode, to_mode : int
        Mode indices (0-based) before and after.  For ``"sliding_start"``
        ``to_mode`` is the mode across the sliding facet; for
        ``"sliding_end"`` ``from_mode`` is the mode the sliding motion came
        from and ``to_mode`` the mode it leaves into.
    kind : str
        ``"crossing"``, ``"sliding_start"`` or ``"sliding_end"``.
    state : ndarray or None
        The state at the switch.

    Examples
    --------
    >>> from ctrl_pwa.simulation.hybrid import Switch
    >>> Switch(1.0, 0, 1, "crossing").kind
    'crossing'
    """

    time: float
    from_mode: int
    to_mode: int
    kind: str
    state: np.ndarray = _dc_field(default=None, compare=False)


@dataclass
class HybridTrajectory:
    """Result of `simulate_hybrid` (a run of paper eq. (1) or of
    the joint system of paper eq. (11)).

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times (a switching instant appears twice).
    states : ndarray, shape (nz, N)
    modes : ndarray of int, shape (N,)
        Active mode at each sample; during sliding the mode the trajectory
        came from.
    sliding : ndarray of bool, shape (N,)
        True at samples taken during a sliding motion.
    switches : list of Switch
    sliding_intervals : list of tuple
        ``(t_start, t_end, mode_a, mode_b)``.
    status : str
        ``"completed"``, ``"max_switches"``, ``"outside"``,
        ``"sliding_stop"`` or ``"chattering"`` (the right-hand side
        chatters inside one integrator call, see `ChatteringWarning`).
    message : str
    stats : dict
        ``segments``, ``rhs_evaluations``, ``switches``, ``stalls`` (events
        without a switch: zero-length segments, boundary touches),
        ``refinement_steps`` (corrective Newton integrations),
        ``integrator_calls`` (segment integrations),
        ``sliding_segments``, ``grazing_checks`` (steps re-integrated by the
        grazing check), ``wall_time``.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.simulation.hybrid import simulate_hybrid
    >>> tr = simulate_hybrid([lambda t, z: np.array([1.0])],
    ...                      [Polyhedron.universe(1)], 2.0, [0.0])
    >>> tr.status, round(float(tr.states[0, -1]), 9)
    ('completed', 2.0)
    """

    time: np.ndarray
    states: np.ndarray
    modes: np.ndarray
    sliding: np.ndarray
    switches: list = _dc_field(default_factory=list)
    sliding_intervals: list = _dc_field(default_factory=list)
    status: str = "completed"
    message: str = ""
    stats: dict = _dc_field(default_factory=dict)

    @property
    def final_state(self):
        """State at the last sample."""
        return self.states[:, -1].copy()

    @property
    def final_mode(self):
        """Mode at the last sample."""
        return int(self.modes[-1])


class HybridResponse(ct.TimeResponseData):
    """Time response of a PWA system (`simulate_pwa`), a
    `control.TimeResponseData` with the discrete information of the run.

    Simulates paper eq. (1).  ``time``, ``outputs``, ``states``,
    ``inputs`` behave as in python-control; ``outputs`` are ``C_i x`` with
    the active mode ``i`` at each sample.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times.
    outputs, states, inputs : array_like, shape (p, N), (n, N), (m, N)
        The samples, as for `control.TimeResponseData`.
    modes : array_like of int, shape (N,)
        The mode active at each sample (0-based).
    switches : sequence of Switch, optional
        The switching events of the run.
    sliding_intervals : sequence of tuple, optional
        ``(t_start, t_end, ...)`` of every sliding motion.
    sliding : array_like of bool, shape (N,), optional
        Whether the run slides at each sample (default: never).
    status : str, optional
        ``"completed"`` (default) or why the run stopped
        (``"max_switches"``, ``"chattering"``, ``"sliding_stop"``,
        ``"outside"``).
    message : str, optional
        Human-readable account of ``status``.
    stats : dict, optional
        Counters of the engine (segments, integrator calls, ...).
    trajectory : HybridTrajectory, optional
        The engine's raw trajectory.
    **kwargs
        Further keywords of `control.TimeResponseData` (e.g. ``title``,
        ``issiso``, signal labels); an unknown one raises its `TypeError`.

    Attributes
    ----------
    active_modes : ndarray of int, shape (N,)
        The mode active at each sample (``modes`` is a deprecated alias).
    sliding : ndarray of bool, shape (N,)
    switches : list of Switch
    sliding_intervals : list of tuple
    status : str
    message : str
    stats : dict
    trajectory : HybridTrajectory

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa.simulation.hybrid import HybridResponse
    >>> r = HybridResponse([0.0, 1.0], np.zeros((1, 2)), np.zeros((1, 2)),
    ...                    np.zeros((1, 2)), modes=np.zeros(2, int))
    >>> isinstance(r, ct.TimeResponseData), r.status
    (True, 'completed')
    """

    def __init__(self, time, outputs, states, inputs, *, modes,
                 switches=(), sliding_intervals=(), sliding=None,
                 status="completed", message="", stats=None,
                 trajectory=None, **kwargs):
        outputs = np.asarray(outputs, dtype=float)
        inputs = np.asarray(inputs, dtype=float)
        if "issiso" not in kwargs:
            kwargs["issiso"] = bool(inputs.shape[0] == 1
                                    and outputs.shape[0] == 1)
        kwargs.setdefault("success", status == "completed")
        super().__init__(time, outputs, states, inputs, message=message,
                         **kwargs)
        self.modes = np.asarray(modes, dtype=int)
        self.sliding = (np.zeros(self._active_modes.shape, dtype=bool)
                        if sliding is None else np.asarray(sliding, bool))
        self.switches = list(switches)
        self.sliding_intervals = list(sliding_intervals)
        self.status = status
        self.stats = dict(stats or {})
        self.trajectory = trajectory

    # -- python-control conventions (docs: "Coming from python-control") --
    @property
    def active_modes(self):
        """Index of the mode active at each sample, shape (N,), 0-based."""
        return self._active_modes

    @property
    def modes(self):
        """Deprecated name of `active_modes` (removed in ctrl_pwa 0.3)."""
        warn_deprecated("HybridResponse.modes",
                        "HybridResponse.active_modes (same array)")
        return self._active_modes

    @modes.setter
    def modes(self, value):
        self._active_modes = value

    def to_pandas(self):
        """Table of the run: python-control's columns plus ``mode`` and
        ``sliding`` (`ctrl_pwa.present.tables.to_pandas`; an extension beyond the
        paper, see the docs page "Coming from python-control").

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> r = cp.PWASystem([m], [cp.Polyhedron.universe(1)]).simulate(
        ...     [0.0, 1.0], [1.0])
        >>> r.to_pandas().columns.tolist()
        ['time', 'u[0]', 'y[0]', 'x[0]', 'mode', 'sliding']
        """
        return hybrid_table(self)

    def plot(self, ax=None, **kwargs):
        """Outputs over time with the active mode shaded
        (`ctrl_pwa.present.plotting.plot_hybrid_response`); a `control.ControlPlot`.
        An extension beyond the paper (which has no plotting), see the
        docs page "Coming from python-control".

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Defaults to the current axes.
        **kwargs
            ``outputs``, ``shade``, ``index_base``, ``legend`` as in
            `~ctrl_pwa.present.plotting.plot_hybrid_response`; an unknown keyword
            raises `PWATypeError` naming the valid ones.

        Returns
        -------
        control.ControlPlot

        Examples
        --------
        >>> import matplotlib; matplotlib.use("Agg")
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> cplt = sys.simulate(2.0, [-1.0], inputs=1.0).plot()
        >>> isinstance(cplt, ct.ControlPlot)
        True
        """
        return plot_hybrid_response(self, ax=ax, **kwargs)
