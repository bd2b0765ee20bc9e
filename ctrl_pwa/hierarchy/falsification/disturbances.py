"""Disturbance signals of the falsification search that pickle (they
travel to joblib and Dask workers): `GridDisturbance`, a w(t) on a time
grid, and the per-mode rescaling of ``radius="per_mode"`` (an extension
beyond the paper; docs page "Tightness of the bounds").
"""

import math

import numpy as np

from ...errors import FalsificationError, PWAError
from ...simulation.signals import Signal

__all__ = ["GridDisturbance"]


# ---------------------------------------------------------------------------
# disturbance signals that pickle (they travel to joblib / Dask workers)
# ---------------------------------------------------------------------------
class GridDisturbance:
    """A disturbance w(t) given on a time grid, picklable.

    ``kind="linear"``: values interpolated linearly between the grid times
    and rescaled to the norm the two neighbours have (so a signal of
    constant norm cbar keeps norm cbar between the nodes, and never exceeds
    it); ``kind="hold"``: zero-order hold, value ``values[k]`` on
    ``[times[k], times[k+1])``.  Outside the grid the end values are held.
    Used by `falsify` (an extension beyond the paper; see the docs page
    "Tightness of the bounds").

    Parameters
    ----------
    times : array_like (G,)
        Increasing grid times.
    values : array_like (G, n)
    kind : {"linear", "hold"}

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.falsification import GridDisturbance
    >>> w = GridDisturbance([0.0, 1.0], [[1.0, 0.0], [0.0, 1.0]])
    >>> v = w(0.5)
    >>> round(float(np.linalg.norm(v)), 12), v.round(6).tolist()
    (1.0, [0.707107, 0.707107])
    >>> GridDisturbance([0.0, 1.0], [[1.0], [2.0]], kind="hold")(0.99)
    array([1.])
    """

    def __init__(self, times, values, *, kind="linear"):
        self.times = np.asarray(times, dtype=float).reshape(-1)
        self.values = np.asarray(values, dtype=float).reshape(
            self.times.size, -1)
        if kind not in ("linear", "hold"):
            raise FalsificationError(
                f"GridDisturbance kind must be 'linear' or 'hold', got "
                f"{kind!r}.")
        self.kind = kind
        self._norms = np.linalg.norm(self.values, axis=1)
        self._t0 = float(self.times[0])
        self._t1 = float(self.times[-1])
        G = self.times.size
        self._uniform = G > 2 and np.allclose(
            np.diff(self.times), (self._t1 - self._t0) / (G - 1),
            rtol=1e-12, atol=0.0)
        self._h = (self._t1 - self._t0) / (G - 1) if G > 1 else 1.0
        self._inv_h = 1.0 / self._h if self._h > 0 else 0.0
        self._last = max(G - 2, 0)
        self._tl = self.times.tolist()
        self._nl = self._norms.tolist()
        self._diff = np.diff(self.values, axis=0) if G > 1 else self.values

    def _index(self, t):
        if self._uniform:
            k = int((t - self._t0) * self._inv_h)
            if k > self._last:
                k = self._last
            # guard against rounding at the nodes
            if t < self._tl[k]:
                k -= 1
            elif k < self._last and t >= self._tl[k + 1]:
                k += 1
            return max(k, 0)
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        return min(max(k, 0), self._last)

    def __call__(self, t, x=None):
        if self.times.size == 1 or t <= self._t0:
            return self.values[0].copy()
        if t >= self._t1:
            return self.values[-1].copy()
        k = self._index(t)
        if self.kind == "hold":
            return self.values[k].copy()
        t0, t1 = self._tl[k], self._tl[k + 1]
        a = (t - t0) / (t1 - t0)
        v = self.values[k] + a * self._diff[k]
        nv = math.sqrt(float(v @ v))
        n0, n1 = self._nl[k], self._nl[k + 1]
        target = n0 + a * (n1 - n0)
        if nv > 0.0 and target > 0.0:
            v = v * (target / nv)
        return v

    @property
    def breakpoints(self):
        """Times where the value may jump (``hold`` only)."""
        return self.times[1:].copy() if self.kind == "hold" else np.zeros(0)

    def as_signal(self, n):
        """The `~ctrl_pwa.simulation.signals.Signal` to pass to ``simulate`` (with the
        jump times of a ``hold`` signal as breakpoints): the disturbance
        c_i(t) of paper eq. (1) that `falsify` searches (an extension
        beyond the paper; docs page "Tightness of the bounds").

        Parameters
        ----------
        n : int
            Size of the signal (the concrete state dimension).

        Returns
        -------
        Signal

        Examples
        --------
        >>> from ctrl_pwa.hierarchy.falsification import GridDisturbance
        >>> s = GridDisturbance([0.0, 1.0, 2.0], [[1.0], [2.0], [3.0]],
        ...                     kind="hold").as_signal(1)
        >>> s.breakpoints.tolist()
        [1.0, 2.0]
        """
        if self.kind == "hold":
            return Signal((self.times, self.values), n, "disturbance",
                          hold="zoh")
        return Signal(self, n, "disturbance", allow_state=True)


class ModeScaledDisturbance:
    """A searched disturbance rescaled, in each concrete mode, to that
    mode's own radius: ``w(t, x) = base(t)`` with its part in range D_i
    (all of it for the paper's unstructured model) multiplied by
    ``scale[i]`` = disturbance_bound_i / min_k disturbance_bound_k, for
    the mode i whose region contains x.  Admissible in every mode (the
    model's hypothesis is ||c|| <= cbar_i in mode i), so `falsify` with
    ``radius="per_mode"`` searches the whole admissible set, not only the
    ball of the smallest radius (an extension beyond the paper).

    Parameters
    ----------
    base : GridDisturbance
        The disturbance of norm <= min_k cbar_k.
    concrete : PWASystem
        Its ``mode`` picks i (outside every region: no rescaling).
    scale : array_like (nmodes,)
        The factors, each >= 1.
    """

    def __init__(self, base, concrete, scale):
        self.base = base
        self.concrete = concrete
        self.scale = np.asarray(scale, dtype=float)
        Ds = getattr(concrete, "disturbance_matrix", None)
        self.Ds = None if Ds is None else [np.asarray(D, float) for D in Ds]

    def __call__(self, t, x):
        # x is required: the simulator passes the state only to a
        # disturbance whose signature asks for it (f(t, x))
        v = self.base(t)
        if x is None:
            return v
        x = np.asarray(x, dtype=float)
        try:
            i = self.concrete.mode(x)
        except PWAError:
            return v
        f = float(self.scale[i])
        R = self.concrete.regions[i]
        E, fr = np.asarray(R.E, float), np.asarray(R.f, float)
        if E.shape[0] and float(np.min(E @ x - fr)) <= 1e-7 * (
                1.0 + float(np.max(np.abs(fr), initial=0.0))):
            # on (or at rounding distance from) a shared boundary: the
            # smallest factor of the regions there, admissible for either
            f = min(float(self.scale[k]) for k in
                    (self.concrete.modes_of(x, tol=1e-6) or [i]))
        if f == 1.0:
            return v
        if self.Ds is None:
            return v * f
        D = self.Ds[i]
        return v + (f - 1.0) * (D @ (D.T @ v))

    def as_signal(self, n):
        """The state-dependent `~ctrl_pwa.simulation.signals.Signal` to
        pass to ``simulate``."""
        return Signal(self, n, "disturbance", allow_state=True)


def mode_scale(asim, radius):
    """Per-mode factors of ``radius="per_mode"`` (None for "min")."""
    if radius == "min":
        return None
    if radius != "per_mode":
        raise FalsificationError(f"radius must be 'min' or 'per_mode', got "
                                 f"{radius!r}.")
    b = np.asarray(asim.concrete.disturbance_bound, dtype=float)
    lo = float(np.min(b))
    if not lo > 0:
        return None
    return b / lo


def wrap_scaled(asim, job, w):
    """``w`` rescaled per mode when the job asks for it."""
    scale = job.get("mode_scale")
    if scale is None or isinstance(w, ModeScaledDisturbance):
        return w
    return ModeScaledDisturbance(w, asim.concrete, scale)


