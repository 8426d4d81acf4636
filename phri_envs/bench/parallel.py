"""Process parallelism with a progress bar, for the benchmark suites.

``parallel_map(fn, items, workers, desc)`` calls ``fn(item)`` for every item, in a pool of
``workers`` processes (or in this process when ``workers`` is 1 or there is one item), shows a
tqdm bar on stderr and returns the results in the order of ``items``. ``fn`` and the items
must be picklable (a module-level function and plain data). Processes are started with
``spawn`` (no fork of a process holding MuJoCo or OpenGL state) and each runs single-threaded
BLAS, so ``workers`` processes use ``workers`` cores.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: Environment variables that keep each worker on one thread.
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _bar(total: int, desc: str) -> Any:
    """A tqdm bar on stderr (off with the environment variable ``PHRI_BENCH_BAR=0``)."""
    from tqdm import tqdm

    disable = os.environ.get("PHRI_BENCH_BAR", "1") == "0"
    return tqdm(total=total, desc=desc, unit="job", leave=False, file=sys.stderr,
                disable=disable, dynamic_ncols=True)


def parallel_map(fn: Callable[[T], R], items: Sequence[T], workers: int, desc: str = ""
                 ) -> list[R]:
    """``[fn(item) for item in items]`` over ``workers`` processes, with a progress bar."""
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
        saved = {name: os.environ.get(name) for name in _ONE_THREAD}
        os.environ.update({name: "1" for name in _ONE_THREAD})
        try:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(min(workers, len(items)), mp_context=context) as pool:
                futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update(1)
        finally:
            for name, value in saved.items():
                if value is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = value
    return results
