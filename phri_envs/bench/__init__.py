"""The benchmark: ``phri-bench``'s suites (``suite``, ``cli``), controllers as plug-ins
(``controllers``) and the same as a Python call, :func:`run` (``api``)."""

from phri_envs.bench.api import BenchRun, run

__all__ = ["BenchRun", "run"]
