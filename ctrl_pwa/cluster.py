"""Per-pair and per-cell work on a Dask cluster: the ``client=`` argument
of `ctrl_pwa.certify` and `ctrl_pwa.pwa_from_nonlinear` (an extension
beyond the paper; docs/scale.md, "On a cluster").

The work these functions hand out is a list of independent items (the
pairs of a certificate, the cells of a grid).  `chunk_bounds` cuts it
into contiguous chunks that depend only on the number of items and of
chunks; `map_chunks` runs one function per chunk on the workers and
returns the results in chunk order, so the caller combines them in the
order of the serial loop.  Every item is computed by the same code on the
same numbers as in the serial run (no sum or reduction crosses an item),
so the results are bit for bit those of the serial run.

Dask is optional (the ``parallel`` extra): nothing here imports it.  A
client is recognised by its type name and methods (as `falsify` does),
so that ``client=None`` costs nothing without Dask.
"""

import math

from .errors import ModelError, PWATypeError

__all__ = []

#: Chunks per worker of one map (a count): a few, so that a slow chunk
#: does not keep the other workers idle, and few enough that the overhead
#: of a task (about a millisecond on a LocalCluster) stays small.
CHUNKS_PER_WORKER = 2


def as_client(client, where):
    """``client`` checked: None (the work stays in this process) or a
    running `dask.distributed.Client`.

    Parameters
    ----------
    client : None or dask.distributed.Client
    where : str
        The function's name, for the message.

    Returns
    -------
    None or Client

    Raises
    ------
    PWATypeError
        Not None and not a Client (a scheduler address is refused too:
        connect first, ``Client(address)``).
    ModelError
        A Client that is closed.

    Examples
    --------
    >>> from ctrl_pwa.cluster import as_client
    >>> as_client(None, "certify") is None
    True
    >>> try:
    ...     as_client(4, "certify")
    ... except Exception as err:
    ...     print(type(err).__name__, "client" in str(err))
    PWATypeError True
    """
    if client is None:
        return None
    if isinstance(client, str):
        raise PWATypeError(
            f"{where}: client must be a dask.distributed.Client or None, got "
            f"the string {client!r}; connect first, "
            f"client=dask.distributed.Client({client!r}), and pass that.")
    if not (type(client).__name__ == "Client"
            and callable(getattr(client, "submit", None))
            and callable(getattr(client, "scatter", None))):
        raise PWATypeError(
            f"{where}: client must be a dask.distributed.Client (pip install "
            f"'ctrl-pwa[parallel]') or None to run in this process, got "
            f"{type(client).__name__}.")
    status = getattr(client, "status", "running")
    if status not in ("running", "newly-created", "connecting"):
        raise ModelError(
            f"{where}: client is {status!r}; pass a running "
            "dask.distributed.Client (or client=None).")
    return client


def chunk_bounds(n, nchunks):
    """Contiguous chunks of ``range(n)``: a list of (start, stop), at
    most ``nchunks`` of them, all of one size but the last.  They depend
    on ``n`` and ``nchunks`` only.

    Examples
    --------
    >>> from ctrl_pwa.cluster import chunk_bounds
    >>> chunk_bounds(10, 4)
    [(0, 3), (3, 6), (6, 9), (9, 10)]
    >>> chunk_bounds(0, 4)
    []
    """
    n = int(n)
    if n <= 0:
        return []
    size = int(math.ceil(n / max(1, min(n, int(nchunks)))))
    return [(a, min(n, a + size)) for a in range(0, n, size)]


def worker_count(client):
    """The number of workers of ``client`` (at least 1)."""
    try:
        return max(1, len(client.scheduler_info()["workers"]))
    except Exception:  # noqa: BLE001 - an unusual client: one chunk each
        return 1


def chunks_for(client, n):
    """`chunk_bounds` of ``n`` items for the workers of ``client``:
    `CHUNKS_PER_WORKER` chunks per worker."""
    return chunk_bounds(n, CHUNKS_PER_WORKER * worker_count(client))


def scatter_chunks(client, chunks):
    """Send each chunk's data to the cluster once (one future per chunk),
    for work that reads the same data in several rounds."""
    return client.scatter(list(chunks), hash=False)


def map_chunks(client, fn, chunks, *args):
    """``[fn(c, *args) for c in chunks]``, each call a task on the
    workers, in chunk order.  The first exception in chunk order is
    raised (the error the serial loop would meet first among the chunks'
    own ones) and the remaining tasks are cancelled.

    Examples
    --------
    Without Dask in the base test environment this example cannot run
    there (``# doctest: +SKIP``); tests/test_cluster.py runs it on a
    LocalCluster:

    >>> from dask.distributed import Client           # doctest: +SKIP
    >>> from ctrl_pwa.cluster import map_chunks
    >>> with Client(processes=False) as client:       # doctest: +SKIP
    ...     map_chunks(client, sum, [[1, 2], [3]])
    [3, 3]
    """
    return map_calls(client, fn, [(c,) + args for c in chunks])


def map_calls(client, fn, calls):
    """``[fn(*a) for a in calls]``, each call a task on the workers, in
    order (`map_chunks` with other arguments per call; futures inside
    the arguments, e.g. of `scatter_chunks`, are resolved on the
    workers).  The first exception in call order is raised and the
    remaining tasks are cancelled."""
    futures = [client.submit(fn, *a, pure=False) for a in calls]
    try:
        return [f.result() for f in futures]
    finally:
        client.cancel(futures)
