"""Ray as an execution backend: a local instance or an existing cluster, jobs as Ray tasks.

:func:`connect` starts a local Ray instance with ``workers`` CPUs (``address=None``) or joins
a running cluster (``address="auto"``, ``"host:port"``, ``"ray://host:10001"``, or the
environment variable ``RAY_ADDRESS``); :class:`RayExecutor` submits a module-level function
on one item as a Ray task needing one CPU and hands back a ``concurrent.futures.Future``, so
a caller waits on Ray tasks as on a process pool's.

A local instance listens on the loopback interface only: the environment variable
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` (Ray's single-node mode; :func:`import_ray` sets it
unless the caller did) makes Ray use 127.0.0.1 as the node address for the GCS, the raylet,
the workers and the runtime-env agent; no dashboard is started. Ray reads it when first
imported: a program that imported ``ray`` before gets Ray's default node address.

A cluster is used as it was started (``ray start --head`` on the head node,
``ray start --address=HEAD:6379`` on the others).

Shipping the package to a cluster's workers: install it there (the same versions), or pass
a runtime environment (``runtime_env={"py_modules": [...], "pip": [...]}``, Ray's
"runtime environments"), or submit the whole command as a Ray job, whose runtime
environment every task inherits::

    ray job submit --address http://HEAD:8265 --working-dir . \\
        --runtime-env-json '{"pip": ["-e ."]}' -- phri-redteam --address auto ...

Errors: :class:`BackendUnavailableError` (a ValueError naming ``address``) when Ray is not
installed or the address cannot be reached.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

#: Seconds to wait for a TCP connection to an explicit cluster address before giving up.
CONNECT_TIMEOUT_S = 5.0
#: Environment variable that keeps a local Ray instance on the loopback interface.
LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


class BackendUnavailableError(ValueError):
    """Ray cannot be used: not installed, or the cluster address is unreachable."""


def import_ray() -> Any:
    """``import ray`` (the ``scale`` extra), loopback-only for local instances."""
    os.environ.setdefault(LOOPBACK_ENV, "0")
    try:
        import ray
    except ImportError as error:
        raise BackendUnavailableError(
            f"backend: Ray is not installed ({error}); install the 'scale' extra: "
            "pip install 'phri_envs[scale]'"
        ) from None
    return ray


def _check_reachable(address: str) -> None:
    """A TCP connect to ``host:port`` of an explicit address (fail fast, not after Ray's
    own minutes of retries)."""
    host_port = address.removeprefix("ray://").removeprefix("http://").split("/")[0]
    host, sep, port = host_port.rpartition(":")
    if not sep or not port.isdigit():
        raise BackendUnavailableError(
            f"address: {address!r} is not 'auto', 'host:port' or 'ray://host:port'"
        )
    try:
        with socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S):
            pass
    except OSError as error:
        raise BackendUnavailableError(
            f"address: cannot reach a Ray cluster at {address!r} ({error.strerror or error})"
        ) from None


@dataclass
class RayCluster:
    """A connection to Ray (:func:`connect`); ``close()`` shuts down what it started.

    Attributes:
        address: what was asked for (None: a local instance).
        started_local: this connection started the instance (and stops it on close).
        cpus: CPUs the cluster offers.
        start_s: wall time of ``ray.init`` (s).
    """

    address: str | None
    started_local: bool
    cpus: float
    start_s: float
    _ray: Any = field(repr=False, default=None)

    def close(self) -> None:
        """Disconnect; a local instance this started is shut down."""
        if self._ray is not None and self._ray.is_initialized():
            self._ray.shutdown()

    def __enter__(self) -> RayCluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def connect(address: str | None = None, workers: int = 1,
            runtime_env: dict[str, Any] | None = None) -> RayCluster:
    """Connect to Ray: a new local instance of ``workers`` CPUs when ``address`` is None
    (and ``RAY_ADDRESS`` unset), else the cluster at ``address`` (module docstring).

    An already initialised Ray (``ray.init`` called by the caller) is used as it is.

    Raises:
        BackendUnavailableError: Ray missing, or the address unreachable.
        ValueError: ``workers`` < 1.
    """
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    ray = import_ray()
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address not in (None, "auto", "local"):
        _check_reachable(address)
    if ray.is_initialized():
        return RayCluster(address, False, float(ray.cluster_resources().get("CPU", 0)), 0.0)
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning",
                              "log_to_driver": False, "runtime_env": runtime_env}
    start = time.perf_counter()
    try:
        if address in (None, "local"):
            ray.init(address="local", num_cpus=int(workers), **kwargs)
        else:
            kwargs.pop("include_dashboard")
            ray.init(address=address, **kwargs)
    except (ConnectionError, RuntimeError, ValueError) as error:
        raise BackendUnavailableError(f"address: cannot connect to Ray at {address!r}: "
                                 f"{str(error).splitlines()[0] if str(error) else error!r}"
                                 ) from None
    cpus = float(ray.cluster_resources().get("CPU", 0))
    return RayCluster(address, address in (None, "local"), cpus, time.perf_counter() - start,
                      ray)


class RayExecutor:
    """``submit(fn, item) -> Future``: ``fn(item)`` as a Ray task of one CPU, on the Ray the
    caller connected (:func:`connect`)."""

    def __init__(self) -> None:
        self._ray = import_ray()
        if not self._ray.is_initialized():
            raise RuntimeError("RayExecutor: Ray is not connected (ray_backend.connect)")
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[[Any], Any], item: Any) -> Future[Any]:
        """Run ``fn(item)`` as a task; the future resolves to its result (or raises)."""
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._ray.remote(num_cpus=1, max_retries=0)(fn)
            self._remote[fn] = remote
        return remote.remote(item).future()

    def shutdown(self) -> None:
        """Nothing to release here (the cluster connection is the caller's)."""


def ray_available() -> bool:
    """Ray is importable."""
    if "ray" in sys.modules:
        return True
    try:
        import importlib.util

        return importlib.util.find_spec("ray") is not None
    except ValueError:
        return False
