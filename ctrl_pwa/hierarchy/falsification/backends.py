"""Execution backends of the falsification search: the starts run
serially, in parallel with joblib (``n_jobs=``) or on a Dask cluster, in
order, with one progress bar (an extension beyond the paper).
"""

from dataclasses import dataclass

from ...errors import FalsificationError
from ...progress import bar as progress_bar

__all__ = []


# ---------------------------------------------------------------------------
# execution backends
# ---------------------------------------------------------------------------
def _is_dask_client(obj):
    return type(obj).__name__ == "Client" and hasattr(obj, "submit")


@dataclass(frozen=True)
class Execution:
    """Where and how the starts run, as `falsify`'s keywords ``n_jobs``,
    ``backend``, ``client`` and ``progress`` say (built once there, read
    by `map_jobs`)."""

    n_jobs: object = None
    backend: object = None
    client: object = None
    progress: object = None


def map_jobs(fn, runner, jobs, execution, desc):
    """Run ``fn(runner, job)`` for every job, in order, as ``execution``
    says."""
    n_jobs, backend = execution.n_jobs, execution.backend
    bar = progress_bar(len(jobs), desc, unit="run",
                       enabled=execution.progress)
    out = [None] * len(jobs)
    try:
        if backend is not None and (backend == "dask" or _is_dask_client(backend)
                                    or (isinstance(backend, str)
                                        and "://" in backend)):
            out = _map_dask(fn, runner, jobs, backend, execution.client,
                            bar)
        elif backend not in (None, "loky", "joblib", "threading",
                             "multiprocessing", "sequential"):
            raise FalsificationError(
                f"backend must be None, 'loky', 'threading', 'dask', a "
                f"dask.distributed Client or a scheduler address, got "
                f"{backend!r}.")
        elif (n_jobs in (None, 1) and backend in (None, "sequential")) \
                or len(jobs) <= 1:
            for k, job in enumerate(jobs):
                out[k] = fn(runner, job)
                if bar is not None:
                    bar.update(1)
        else:
            try:
                from joblib import Parallel, delayed
            except ImportError as exc:  # pragma: no cover
                raise FalsificationError(
                    "n_jobs > 1 needs joblib: pip install "
                    "'ctrl-pwa[parallel]'.") from exc
            jb = None if backend in (None, "joblib") else backend
            par = Parallel(n_jobs=n_jobs, backend=jb, return_as="generator")
            gen = par(delayed(fn)(runner, job) for job in jobs)
            for k, res in enumerate(gen):
                out[k] = res
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def _map_dask(fn, runner, jobs, backend, client, bar):
    try:
        import distributed
    except ImportError as exc:
        raise FalsificationError(
            "backend='dask' needs dask.distributed: pip install "
            "'ctrl-pwa[parallel]'.") from exc
    own = None
    if _is_dask_client(backend):
        client = backend
    elif isinstance(backend, str) and backend != "dask":
        client = own = distributed.Client(backend)
    elif client is None:
        try:
            client = distributed.get_client()
        except ValueError as exc:
            raise FalsificationError(
                "backend='dask' found no dask.distributed Client: pass "
                "client=Client(...) or backend=<scheduler address>, or "
                "create a Client first.") from exc
    elif isinstance(client, str):
        client = own = distributed.Client(client)
    try:
        fr = client.scatter(runner, broadcast=True)
        futures = [client.submit(fn, fr, job, pure=False) for job in jobs]
        index = {f.key: k for k, f in enumerate(futures)}
        out = [None] * len(jobs)
        for fut in distributed.as_completed(futures):
            out[index[fut.key]] = fut.result()
            if bar is not None:
                bar.update(1)
        return out
    finally:
        if own is not None:
            own.close()


