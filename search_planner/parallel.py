"""Map a function over chunks of work: in this process, on local processes, or on a Dask cluster.

Monte Carlo trials and sampled-P̄ draws are embarrassingly parallel. A caller cuts the work into
chunks whose result depends only on the chunk (seeds travel inside the chunks), so every backend
and every worker count gives the same results, in chunk order (docs/cluster.md).

- ``jobs == 1`` and no scheduler: in this process, in order.
- ``jobs > 1``: that many local processes, started with ``spawn`` (safe in a process that runs
  threads, such as a ROS node); ``func`` must be a picklable module-level function.
- ``scheduler="tcp://host:port"``: the tasks go to that running Dask cluster (``dask[distributed]``,
  the ``cluster`` extra). A worker that dies mid-study has its chunks re-run elsewhere by the
  scheduler; a chunk that raises is retried :data:`RETRIES` times. As a chunk's result depends only
  on the chunk, a re-run returns the same value and the result has each chunk exactly once.
"""

from __future__ import annotations

import multiprocessing
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

START_METHOD = "spawn"
RETRIES = 2
CONNECT_TIMEOUT_S = 10.0
WORKER_WAIT_S = 60.0


class ClusterError(RuntimeError):
    """The Dask scheduler cannot be reached or used (bad address, distributed not installed)."""


def map_chunks(func: Callable[[T], R], chunks: Sequence[T], *, jobs: int = 1, scheduler: str | None = None,
               progress: Callable[[int, int], None] | None = None) -> list[R]:
    """``[func(c) for c in chunks]`` on the chosen backend; ``progress(done, len(chunks))`` as chunks finish."""
    if jobs < 1:
        raise ValueError(f"jobs = {jobs}: must be >= 1")
    chunks = list(chunks)
    if scheduler is not None:
        return _on_cluster(func, chunks, scheduler, progress)
    if jobs == 1 or len(chunks) <= 1:
        return _in_process(func, chunks, progress)
    return _on_processes(func, chunks, min(jobs, len(chunks)), progress)


def _in_process(func: Callable[[T], R], chunks: list[T], progress: Callable[[int, int], None] | None) -> list[R]:
    results = []
    for chunk in chunks:
        results.append(func(chunk))
        if progress:
            progress(len(results), len(chunks))
    return results


def _on_processes(func: Callable[[T], R], chunks: list[T], jobs: int,
                  progress: Callable[[int, int], None] | None) -> list[R]:
    results: list[Any] = [None] * len(chunks)
    context = multiprocessing.get_context(START_METHOD)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        futures = {pool.submit(func, chunk): i for i, chunk in enumerate(chunks)}
        for done, future in enumerate(as_completed(futures), start=1):
            results[futures[future]] = future.result()
            if progress:
                progress(done, len(chunks))
    return results


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ClusterError("--scheduler needs Dask distributed: pip install 'search_planner[cluster]'") from None
    return distributed


def connect(scheduler: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``scheduler`` (a :class:`ClusterError` if none)."""
    distributed = _distributed()
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        protocol, location = parse_address(scheduler)
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as exc:
        raise ClusterError(f"scheduler = {scheduler!r}: not a Dask address like tcp://host:8786 ({exc})") from None
    try:
        return distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ClusterError(f"scheduler = {scheduler!r}: cannot connect to a Dask scheduler: {exc}") from None


def _on_cluster(func: Callable[[T], R], chunks: list[T], scheduler: str,
                progress: Callable[[int, int], None] | None) -> list[R]:
    distributed = _distributed()
    results: list[Any] = [None] * len(chunks)
    with connect(scheduler) as client:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError:
            raise ClusterError(f"scheduler = {scheduler!r}: no worker joined within {WORKER_WAIT_S:g} s") from None
        run = uuid.uuid4().hex[:8]
        name = getattr(func, "__name__", "chunk")
        futures = client.map(func, chunks, key=[f"{name}-{run}-{i}" for i in range(len(chunks))],
                             retries=RETRIES, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        try:
            for done, future in enumerate(distributed.as_completed(futures, loop=client.loop), start=1):
                results[index[future.key]] = future.result()
                if progress:
                    progress(done, len(chunks))
        except distributed.KilledWorker as exc:
            raise ClusterError(f"scheduler = {scheduler!r}: a chunk's workers kept dying: {exc}") from None
    return results
