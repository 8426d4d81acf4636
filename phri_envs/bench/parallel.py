"""Process parallelism with a progress bar, for the benchmark suites, on a local pool or Ray.

``parallel_map(fn, items, workers, desc)`` calls ``fn(item)`` for every item, in a pool of
``workers`` processes (or in this process when ``workers`` is 1 or there is one item), shows a
tqdm bar on stderr and returns the results in the order of ``items``. ``fn`` and the items
must be picklable (a module-level function and plain data). Processes are started with
``spawn`` (no fork of a process holding MuJoCo or OpenGL state) and each runs single-threaded
BLAS, so ``workers`` processes use ``workers`` cores.

Backends: the local process pool is the default. Inside ``with use_backend("ray",
address=...)`` (what ``phri-bench --backend ray`` does) the same calls run as Ray tasks of
one CPU each (``phri_envs.bench.ray_backend``: a local Ray instance of ``workers`` CPUs, or
the cluster at ``address``), with the same results in the same order: every job is a
function of its item alone. ``workers`` = 1 still runs in this process on either backend.

``executor(workers)`` gives the same choice to code that submits jobs one at a time (a
search that asks for the next trial when one finishes): an object with ``submit(fn, item)
-> concurrent.futures.Future`` on the active backend.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: Environment variables that keep each worker on one thread.
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: Execution backends.
BACKENDS: tuple[str, ...] = ("local", "ray")


@dataclass(frozen=True)
class BackendChoice:
    """The active backend: ``name`` in :data:`BACKENDS`, the Ray ``address`` (None: a local
    instance), and the Ray runtime environment for a cluster."""

    name: str = "local"
    address: str | None = None
    runtime_env: dict[str, Any] | None = None


_ACTIVE = BackendChoice()


def active_backend() -> BackendChoice:
    """The backend ``parallel_map`` and ``executor`` use now."""
    return _ACTIVE


@contextlib.contextmanager
def use_backend(name: str, address: str | None = None, workers: int = 1,
                runtime_env: dict[str, Any] | None = None) -> Iterator[Any]:
    """Within the block, jobs run on backend ``name``; yields the Ray connection (None for
    the local pool). Ray is connected once for the block (a local instance of ``workers``
    CPUs is started and stopped with it).

    Raises:
        ValueError: an unknown backend, an address without the Ray backend, or
            ``ray_backend.BackendUnavailableError`` (Ray missing, address unreachable).
    """
    global _ACTIVE
    if name not in BACKENDS:
        raise ValueError(f"backend: unknown {name!r}; valid choices: {list(BACKENDS)}")
    if name == "local" and address is not None:
        raise ValueError("address: only with the 'ray' backend")
    saved = _ACTIVE
    cluster = None
    if name == "ray":
        from phri_envs.bench.ray_backend import connect

        cluster = connect(address, workers, runtime_env)
    _ACTIVE = BackendChoice(name, address, runtime_env)
    try:
        yield cluster
    finally:
        _ACTIVE = saved
        if cluster is not None:
            cluster.close()


def _bar(total: int, desc: str) -> Any:
    """A tqdm bar on stderr (off with the environment variable ``PHRI_BENCH_BAR=0``)."""
    from tqdm import tqdm

    disable = os.environ.get("PHRI_BENCH_BAR", "1") == "0"
    return tqdm(total=total, desc=desc, unit="job", leave=False, file=sys.stderr,
                disable=disable, dynamic_ncols=True)


class InlineExecutor:
    """``submit`` runs the job now, in this process (one worker)."""

    def submit(self, fn: Callable[[Any], Any], item: Any) -> Future[Any]:
        """``fn(item)`` now; a finished future."""
        future: Future[Any] = Future()
        try:
            future.set_result(fn(item))
        except Exception as error:  # delivered through the future, as a pool does
            future.set_exception(error)
        return future

    def shutdown(self) -> None:
        """Nothing to release."""


@contextlib.contextmanager
def _one_thread_env() -> Iterator[None]:
    saved = {name: os.environ.get(name) for name in _ONE_THREAD}
    os.environ.update({name: "1" for name in _ONE_THREAD})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@contextlib.contextmanager
def executor(workers: int) -> Iterator[Any]:
    """An executor on the active backend for up to ``workers`` jobs at once: in this process
    for 1 worker, else a spawn process pool (local) or Ray tasks (``use_backend("ray")``
    must be active: it holds the connection)."""
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    if _ACTIVE.name == "ray":
        from phri_envs.bench.ray_backend import RayExecutor

        yield RayExecutor()
        return
    if workers == 1:
        yield InlineExecutor()
        return
    with _one_thread_env():  # workers are spawned on demand, within the block
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(workers, mp_context=context)
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def parallel_map(fn: Callable[[T], R], items: Sequence[T], workers: int, desc: str = ""
                 ) -> list[R]:
    """``[fn(item) for item in items]`` over ``workers`` processes (or Ray tasks), with a
    progress bar."""
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    items = list(items)
    results: list[Any] = [None] * len(items)
    with _bar(len(items), desc) as bar:
        if workers == 1 or len(items) <= 1:
            for i, item in enumerate(items):
                results[i] = fn(item)
                bar.update(1)
            return results
        if _ACTIVE.name == "ray":
            with executor(workers) as pool:
                futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update(1)
            return results
        with _one_thread_env():
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(min(workers, len(items)), mp_context=context) as pool:
                futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update(1)
    return results
