"""Progress bars and log lines for long computations.

Everything ctrl_pwa says goes through the `logging` module, one logger per
module (``"ctrl_pwa.certification.certificate"``, ``"ctrl_pwa.io.saving"``, ...); nothing is
printed.  Long computations also show a `tqdm` progress bar: the lambda
search of `ctrl_pwa.certify` (a line search over the decay rate of paper
eq. (15)), the rounds of constraint generation, the runs of
`ctrl_pwa.falsify`, and simulations that last longer than
``SIMULATION_BAR_DELAY`` seconds.  They show only where a person is
watching: when standard error is a terminal, tqdm is installed and no
doctest is running, so never in CI logs, in the docs or in a notebook
(whose standard error is not a terminal).  `set_progress` forces the bars
on or off.  tqdm is imported only when a bar is shown, and as its plain
text bar (``tqdm.tqdm``, not ``tqdm.auto``), which needs no notebook
widgets.  An extension beyond the paper.

To see the log lines::

    import logging
    logging.basicConfig()
    logging.getLogger("ctrl_pwa").setLevel(logging.INFO)
"""

import contextlib
import importlib.util
import logging
import sys

from .errors import ModelError

__all__ = ["set_progress", "progress_enabled"]

#: Seconds a simulation runs before its bar appears (shorter runs show
#: none).
SIMULATION_BAR_DELAY = 2.0

_state = {"enabled": None}
_tasks = []
_open = []            # the bars shown and not yet closed


def set_progress(enabled=None):
    """Show progress bars always (True), never (False) or only where a
    person is watching (None, the default).

    An extension beyond the paper (docs page "Coming from
    python-control"); it changes nothing that is computed.

    Parameters
    ----------
    enabled : bool or None
        True: always, False: never, None: when standard error is a
        terminal, tqdm is installed and no doctest runs.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> cp.set_progress(False)
    >>> cp.progress_enabled()
    False
    >>> cp.set_progress(None)            # back to the default
    """
    if enabled is not None and not isinstance(enabled, bool):
            raise ModelError(f"set_progress takes True, False or None, got "
                         f"{enabled!r}.")
    _state["enabled"] = enabled


def _have_tqdm():
    """Whether tqdm is installed, without importing it."""
    if sys.modules.get("tqdm") is not None:
        return True
    try:
        return importlib.util.find_spec("tqdm") is not None
    except (ImportError, ValueError):
        return False


def _in_doctest():
    mod = sys.modules.get("doctest")
    return mod is not None and isinstance(sys.stdout,
                                          getattr(mod, "_SpoofOut", ()))


def progress_enabled():
    """Whether a progress bar would be shown now (see `set_progress`; an
    extension beyond the paper).

    Returns
    -------
    bool

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> cp.progress_enabled()            # a doctest: nobody is watching
    False
    """
    if _state["enabled"] is False:
        return False                  # decided without looking for tqdm
    if _state["enabled"]:
        return _have_tqdm()
    stream = sys.stderr
    try:
        tty = bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):
        tty = False
    # the cheap checks first: most runs (CI, docs, redirected scripts)
    # stop at the terminal test without looking for tqdm
    return tty and not _in_doctest() and _have_tqdm()


class NoBar:
    """What `bar` returns when no bar is shown: every method does
    nothing (an extension beyond the paper).

    Examples
    --------
    >>> from ctrl_pwa.progress import NoBar
    >>> NoBar().update(5) is None
    True
    """

    n = 0
    disable = True

    def update(self, n=1):
        """Nothing (a tqdm bar would advance by ``n``)."""

    def set_postfix(self, *args, **kwargs):
        """Nothing (a tqdm bar would show the values next to it)."""

    def close(self):
        """Nothing (a tqdm bar would close)."""


def bar(total=None, desc="", unit="step", enabled=None, delay=0.0):
    """A tqdm progress bar on standard error if one is to be shown, else a
    `NoBar` (an extension beyond the paper).

    tqdm is imported here, and only when the bar is shown, as its text bar
    ``tqdm.tqdm``: ``tqdm.auto`` would pick the notebook widget, which
    warns ("IProgress not found") where ipywidgets is missing.

    Parameters
    ----------
    total : float, optional
        The bar's end (steps, or seconds of simulated time).
    desc : str
        Its label.
    unit : str
        The unit of ``total``.
    enabled : bool or None
        True or False: a caller's own ``progress=`` argument; None: as
        `progress_enabled`, and no bar inside another shown bar (the
        constraint generation inside the lambda search, the simulations
        inside `falsify`).  False always wins, and so does
        ``set_progress(False)``.
    delay : float
        Seconds before the bar appears (a short computation shows none).

    Returns
    -------
    tqdm.tqdm or NoBar

    Examples
    --------
    >>> from ctrl_pwa.progress import bar
    >>> b = bar(10, "demo")              # a doctest: nobody is watching
    >>> type(b).__name__
    'NoBar'
    >>> b.update(3); b.close()
    """
    _open[:] = [b for b in _open if not b.disable]     # tqdm: closed
    if enabled is None:
        show = progress_enabled() and not _open
    else:
        show = bool(enabled) and _state["enabled"] is not False \
            and _have_tqdm()
    if not show:
        return NoBar()
    import tqdm
    shown = tqdm.tqdm(total=total, desc=desc, unit=unit, leave=False,
                      file=sys.stderr, delay=delay)
    _open.append(shown)
    return shown


class _Task:
    def __init__(self, desc, logger, bar):
        self.desc, self.logger, self.bar = desc, logger, bar


@contextlib.contextmanager
def task(desc, logger, verbose=False, unit="step"):
    """Context of a long computation: a bar if `progress_enabled`, and with
    ``verbose`` the logger's INFO lines on standard error for its
    duration."""
    log = logging.getLogger(logger)
    handler = old_level = None
    if verbose:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
        log.addHandler(handler)
        old_level = log.level
        if log.getEffectiveLevel() > logging.INFO:
            log.setLevel(logging.INFO)
    shown = bar(desc=desc, unit=unit)
    _tasks.append(_Task(desc, log, shown))
    try:
        yield _tasks[-1]
    finally:
        _tasks.pop()
        shown.close()
        if handler is not None:
            log.removeHandler(handler)
            log.setLevel(old_level)


def step(logger, message, *args, **postfix):
    """One step of the current task: an INFO line on ``logger`` and, when a
    bar is shown, one tick with ``postfix`` next to it."""
    logging.getLogger(logger).info(message, *args)
    if _tasks:
        shown = _tasks[-1].bar
        if postfix:
            shown.set_postfix(postfix, refresh=False)
        shown.update(1)
