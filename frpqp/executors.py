"""Executors: process pools and Dask for library builds and simulation batches, and the loops that use them.

Everything in frpqp that fans out work takes a :class:`concurrent.futures.Executor`
(:func:`frpqp.hybrid.library.build_library`, :func:`frpqp.hybrid.batch.simulate_batch`), so a Dask
cluster enters through ``distributed.Client.get_executor()``. This module makes that
executor from a scheduler address (or a local cluster), with errors that say what
to do, and maps a function over tasks in order with a progress bar::

    from frpqp.executors import dask_executor
    with dask_executor("tcp://10.0.0.5:8786") as ex:
        lib = build_library(formations, executor=ex, store=LibraryFile("lib.json"))

Tasks travel as plain data (dicts, lists, numbers); results come back as the objects
they are (a library edge is a ``Reconfiguration``), pickled by the executor on the way:
nothing is unpickled from a file. Needs the ``dask`` extra
(``pip install 'frpqp[dask]'``).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

from tqdm import tqdm

from .errors import ClusterError, DaskNotInstalledError
from .numbers import count

__all__ = ["DaskNotInstalledError", "ClusterError", "dask_executor", "executor_for", "map_tasks", "run_as_completed"]

T = TypeVar("T")
R = TypeVar("R")

# tcp://host:port, tls://host:port, host:port, or an in-process inproc:// address.
_ADDRESS = re.compile(r"^(?:(tcp|tls|inproc|ucx)://)?[^\s:/]+(?::\d{1,5})?(?:/\S*)?$")


def _client_class() -> Any:
    try:
        from distributed import Client
    except ImportError as exc:
        raise DaskNotInstalledError("scheduler: Dask distributed is not installed; pip install 'frpqp[dask]'") from exc
    return Client


@contextmanager
def dask_executor(
    address: str | None = None,
    *,
    n_workers: int = 2,
    timeout: float = 10.0,
) -> Iterator[Executor]:
    """Yield a :class:`concurrent.futures.Executor` on a Dask cluster, closed on exit.

    Parameters
    ----------
    address : str or None
        Scheduler address (``tcp://host:8786``, ``host:8786``). ``None`` or
        ``"local"`` starts a :class:`distributed.LocalCluster` of ``n_workers``
        single-threaded worker processes on the loopback interface.
    n_workers : int
        Workers of the local cluster (ignored for a remote scheduler).
    timeout : float
        Seconds to wait for the scheduler.

    Yields
    ------
    concurrent.futures.Executor
        ``client.get_executor()``; its futures are standard ones.

    Raises
    ------
    DaskNotInstalledError
        ``distributed`` is missing.
    ClusterError
        The address is malformed or no scheduler answers there in ``timeout`` s.
    """
    client_cls = _client_class()
    cluster = None
    if address is None or address == "local":
        count(n_workers, "workers", 1)
        from distributed import LocalCluster

        cluster = LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        )
        target: Any = cluster
    else:
        if not isinstance(address, str) or not _ADDRESS.match(address.strip()):
            raise ClusterError(f"scheduler: {address!r} is not a scheduler address; expected tcp://HOST:PORT")
        target = address.strip()
    try:
        try:
            client = client_cls(target, timeout=timeout)
        except ValueError as exc:  # distributed's own reading of the address (e.g. a missing port)
            raise ClusterError(
                f"scheduler: {address!r} is not a scheduler address ({exc}); expected tcp://HOST:PORT"
            ) from None
        except (OSError, TimeoutError) as exc:
            raise ClusterError(
                f"scheduler: no Dask scheduler answers at {target} ({type(exc).__name__}); "
                "start one with 'dask scheduler' or check the address"
            ) from None
        try:
            yield client.get_executor()
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


@contextmanager
def executor_for(
    scheduler: str | None = None, workers: int | None = None, timeout: float = 10.0
) -> Iterator[Executor | None]:
    """Yield the executor a command line asked for: Dask, a process pool, or none (inline).

    Parameters
    ----------
    scheduler : str or None
        A Dask scheduler address, or ``"local"`` for a local Dask cluster of
        ``workers`` processes (see :func:`dask_executor`).
    workers : int or None
        Without a scheduler: ``1`` runs inline (yields ``None``), more a process pool
        of that size, ``None`` a pool of ``os.cpu_count()`` processes.
    timeout : float
        Seconds to wait for the scheduler.
    """
    if workers is not None:
        workers = count(workers, "workers", 1)
    if scheduler is not None:
        with dask_executor(scheduler, n_workers=workers or 2, timeout=timeout) as ex:
            yield ex
    elif workers == 1:
        yield None
    else:
        pool = ProcessPoolExecutor(max_workers=workers)
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def map_tasks(
    fn: Callable[[T], R],
    tasks: Iterable[T],
    *,
    executor: Executor | None = None,
    progress: bool | None = None,
    desc: str = "",
) -> list[R]:
    """``[fn(t) for t in tasks]``, through ``executor`` when given, in task order.

    Parameters
    ----------
    fn : callable
        Picklable (a module-level function or a :func:`functools.partial` of one)
        when ``executor`` runs in other processes.
    tasks : iterable
        Plain-data arguments, one call each.
    executor : concurrent.futures.Executor, optional
        Where to run (not shut down here); ``None`` runs inline.
    progress : bool or None
        Progress bar on stderr (``None``: only on a terminal).
    desc : str
        Label of the bar.

    Returns
    -------
    list
        The results, in the order of ``tasks``. The first task that raised has its
        exception re-raised once every other task has been cancelled or finished.
    """
    items: Sequence[T] = list(tasks)
    with tqdm(total=len(items), desc=desc, disable=None if progress is None else not progress) as bar:
        if executor is None:
            out = []
            for item in items:
                out.append(fn(item))
                bar.update()
            return out
        futures: list[Future[R]] = [executor.submit(fn, item) for item in items]
        for fut in futures:
            fut.add_done_callback(lambda _f: bar.update())
        try:
            return [fut.result() for fut in futures]
        finally:
            for fut in futures:
                fut.cancel()


def run_as_completed(
    fn: Callable[[dict[str, Any]], Any],
    tasks: list[dict[str, Any]],
    record: Callable[[Any], None],
    done: Callable[[], None],
    executor: Executor | None,
    workers: int | None,
) -> None:
    """``record(fn(task))``, then ``done()``, for every task: inline (``workers == 1``) or on an executor.

    On an executor, the first failure cancels what has not started; every task that did
    finish is recorded before the failure is raised.

    Parameters
    ----------
    fn : callable
        Called on each task, ``fn(task)`` (picklable, for a process pool).
    tasks : list of dict
        The tasks.
    record : callable
        Called with each result, in the order they finish.
    done : callable
        Called after each task recorded (a progress bar's step).
    executor : concurrent.futures.Executor or None
        Where the tasks run; None: a process pool of ``workers`` made here (inline if 1).
    workers : int or None
        Processes of the pool made here (None: the CPU count).
    """
    if executor is None and workers == 1:
        for task in tasks:
            record(fn(task))
            done()
        return
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=workers) if executor is None else executor
    try:
        futures: list[Future[Any]] = [pool.submit(fn, task) for task in tasks]
        error: BaseException | None = None
        try:
            for fut in as_completed(futures):
                if fut.cancelled():
                    continue
                exc = fut.exception()
                if exc is None:
                    record(fut.result())
                    done()
                elif error is None:
                    error = exc
                    for other in futures:
                        other.cancel()
        finally:
            for fut in futures:
                fut.cancel()
        if error is not None:
            raise error
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
