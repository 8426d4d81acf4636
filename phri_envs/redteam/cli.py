"""``phri-redteam``: search the scripted humans for the ones a shielded robot handles worst.

Each trial is one episode (``--episodes-per-trial`` seeds, averaged) of the robot env
(``KR5Collab-v1``, ``LWR4Energy-v1``) under its controller with a scenario from the search
space (``phri_envs.redteam.space``), scored on ``--objective`` exactly as the adversary envs
score it (``phri_envs.redteam.objective``). An Optuna sampler (``--sampler``: TPE, CMA-ES
or random) proposes the scenarios (``phri_envs.redteam.search``); trials run as Ray tasks
on a local Ray instance of ``--workers`` CPUs, started and stopped by the command (the
default), or on the cluster at ``--address`` (``auto``, ``host:port``, ``ray://host:10001``,
or ``RAY_ADDRESS``); ``--backend local`` runs them in a process pool instead (no Ray).

Usage::

    phri-redteam --robot kr5 --objective missed_detection --sampler tpe --budget 120 \\
        --seed 0 --workers 2 --out out/redteam/kr5_tpe
    phri-redteam --robot lwr4 --objective impact_energy --sampler cmaes --budget 300
    phri-redteam --address auto ...          # on a running cluster (ray start --head)
    phri-redteam --robot kr5 --controller force_stop=my_controllers:force_stop   # your own

``--controller`` is one of the robot's controllers (the adversary envs' ``robot``) or a
controller plug-in ``NAME=module:factory`` (``phri-bench``'s: ``phri_envs.bench.controllers``;
the module on ``PYTHONPATH``, in the workers too): the factory is imported and tried for one
step on the robot before the search starts.

Output in ``--out``: ``results.json`` (every trial: score, scenario as
``Scenario.to_dict()``, seed, params, scored contact events, timing; ``report.py``),
``trials.jsonl`` (each trial as it finished, written during the search), ``top.md`` (the
top findings), ``map.png`` (every trial's score, and the best score per event kind and
target: the map of what it tried), ``best.gif`` (the best three replayed side by side,
offscreen: set ``MUJOCO_GL=egl`` on a headless machine; ``--no-gif`` to skip) and each top
finding's scenario as ``top_<rank>.json`` (``Scenario.load_json``).

SIGINT (Ctrl-C) or SIGTERM stops asking for trials: the running ones finish, the top
findings are rescored and every output is written for the trials done (a second signal
stops at once, writing nothing but ``trials.jsonl``).

``--rescore-seeds N`` replays the top ``--top`` findings on N fresh seeds after the search
(the ``rescored`` field): a trial's search score is one noisy draw, picked as a maximum.

Exit status: 0 on success; 2 on bad input (an unknown robot, objective, controller or
sampler, a plug-in that does not import, does not apply to the robot or fails its first step,
a budget < 1, an unreachable ``--address``, Ray or Optuna missing) with a one-line message
naming the argument.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import signal
import sys
import time
from pathlib import Path
from typing import Any, NoReturn

from phri_envs.redteam.search import SAMPLERS
from phri_envs.robots.registry import get_robot, robot_names

#: Execution backends of the command (the first is the default).
BACKENDS: tuple[str, ...] = ("ray", "local")
#: The robots a search can target: the registered ones with a task env.
ROBOTS: tuple[str, ...] = tuple(n for n in robot_names() if get_robot(n).env_id is not None)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage block) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="phri-redteam", description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--robot", default=ROBOTS[0], help=f"robot: {', '.join(ROBOTS)} (default {ROBOTS[0]})")
    add("--objective", default=None,
        help="missed_detection (KR5 default), false_alarm, impact_energy (LWR4 default), "
             "iso_violation")
    add("--controller", default=None,
        help="the robot's controller (the adversary envs' `robot`): KR5 paper_supervisor "
             "(default) or unshielded; LWR4 energy_qp (default) or unshielded; or a "
             "controller plug-in NAME=module:factory (phri-bench's, docs/plugins.md)")
    add("--sampler", default="tpe", help=f"{', '.join(SAMPLERS)} (default tpe)")
    add("--budget", type=int, default=120, help="trials (default 120)")
    add("--seed", type=int, default=0, help="seeds the sampler and the episodes (default 0)")
    add("--workers", type=int, default=None,
        help="trials at once, and the local Ray instance's CPUs (default: the CPU count, at "
             "most 2; on a cluster, the CPUs to use)")
    add("--backend", default="ray", help="ray (default) or local (a process pool, no Ray)")
    add("--address", default=None,
        help="a running Ray cluster: auto, host:port or ray://host:port (default: "
             "RAY_ADDRESS, else start a local instance)")
    add("--runtime-env", default=None, metavar="JSON",
        help="Ray runtime environment for the cluster's workers, JSON "
             "(e.g. '{\"pip\": [\"phri_envs[scale]\"]}')")
    add("--out", type=Path, default=Path("out/redteam"), help="output folder")
    add("--episode-duration-s", type=float, default=10.0,
        help="episode length (s; default 10, the adversary envs')")
    add("--episodes-per-trial", type=int, default=1, help="seeds per trial (default 1)")
    add("--max-events", type=int, default=2, help="events per episode, 1 or 2 (default 2)")
    add("--batch-size", type=int, default=0,
        help="0: asynchronous (default); B: generations of B trials, reproducible at any "
             "number of workers")
    add("--top", type=int, default=10, help="findings in top.md (default 10)")
    add("--rescore-seeds", type=int, default=2,
        help="fresh seeds to replay the top findings on (default 2; 0: none)")
    add("--distance-sensing", default="depth", help="LWR4: depth (default) or oracle")
    add("--no-gif", action="store_true", help="skip best.gif")
    add("--no-progress", action="store_true", help="no progress bar")
    return parser


def _fail(parser: argparse.ArgumentParser, message: str) -> NoReturn:
    parser.error(message.splitlines()[0] if message else "invalid input")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.robot not in ROBOTS:
        _fail(parser, f"--robot: unknown {args.robot!r}; valid choices: {list(ROBOTS)}")
    if args.sampler not in SAMPLERS:
        _fail(parser, f"--sampler: unknown {args.sampler!r}; valid choices: {list(SAMPLERS)}")
    if args.backend not in BACKENDS:
        _fail(parser, f"--backend: unknown {args.backend!r}; valid choices: {list(BACKENDS)}")
    for name in ("budget", "episodes_per_trial", "top"):
        if getattr(args, name) < 1:
            _fail(parser, f"--{name.replace('_', '-')}: must be >= 1, got {getattr(args, name)}")
    for name in ("rescore_seeds", "batch_size"):
        if getattr(args, name) < 0:
            _fail(parser, f"--{name.replace('_', '-')}: must be >= 0, got {getattr(args, name)}")
    if args.max_events not in (1, 2):
        _fail(parser, f"--max-events: must be 1 or 2, got {args.max_events}")
    workers = args.workers if args.workers is not None else max(1, min(os.cpu_count() or 1, 2))
    if workers < 1:
        _fail(parser, f"--workers: must be >= 1, got {workers}")
    if args.address is not None and args.backend != "ray":
        _fail(parser, "--address: only with --backend ray")
    runtime_env = None
    if args.runtime_env is not None:
        try:
            runtime_env = json.loads(args.runtime_env)
        except json.JSONDecodeError as error:
            _fail(parser, f"--runtime-env: not valid JSON ({error})")
        if not isinstance(runtime_env, dict):
            _fail(parser, "--runtime-env: must be a JSON object")
    try:
        import optuna  # noqa: F401
    except ImportError:
        _fail(parser, "--sampler: Optuna is not installed; install the 'scale' extra: "
                      "pip install 'phri_envs[scale]'")

    from phri_envs.redteam.objective import Target

    controller, factory = args.controller, None
    if controller is not None and "=" in controller:
        from phri_envs.bench.controllers import parse_controller

        try:
            plugin = parse_controller(controller, "--controller")
        except ValueError as error:
            _fail(parser, str(error))
        controller, factory = plugin.name, plugin.entry_point
    try:
        target = Target(args.robot, args.objective, controller, args.episode_duration_s,
                        args.distance_sensing, factory)
    except ValueError as error:
        _fail(parser, "--" + str(error).replace("robot: unknown", "controller: unknown", 1)
              .replace("episode_duration_s", "episode-duration-s", 1)
              .replace("distance_sensing", "distance-sensing", 1))
    if factory is not None:
        _check_plugin(parser, target)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        _fail(parser, f"--out: cannot create {str(args.out)!r}: {error.strerror}")
    command = "phri-redteam " + shlex.join(argv)
    return _run(parser, args, target, workers, runtime_env, command)


def _check_plugin(parser: argparse.ArgumentParser, target: Any) -> None:
    """Exit 2 unless the target's plug-in runs a step on its robot."""
    from phri_envs.bench.controllers import Controller, ControllerError, probe

    try:
        refusal = probe(Controller(str(target.controller), str(target.controller_factory)),
                        target.robot)
    except ControllerError as error:
        _fail(parser, f"--controller: {target.controller!r}: {error.reason}")
    if refusal:
        _fail(parser, f"--controller: {target.controller!r} does not apply to the "
                      f"{get_robot(target.robot).title} ({target.robot!r}): {refusal}")


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace, target: Any, workers: int,
         runtime_env: dict[str, Any] | None, command: str) -> int:
    from tqdm import tqdm

    from phri_envs.bench.parallel import executor, use_backend
    from phri_envs.bench.ray_backend import BackendUnavailableError
    from phri_envs.humans.scenario import Scenario
    from phri_envs.redteam.report import (
        jsonable,
        results_dict,
        top_table,
        trial_dict,
        write_results,
    )
    from phri_envs.redteam.search import rescore, search
    from phri_envs.redteam.space import SearchSpace

    backend = "local" if args.backend == "local" else "ray"
    bar = tqdm(total=args.budget, desc=f"phri-redteam {args.sampler}", unit="trial",
               file=sys.stderr, disable=args.no_progress or os.environ.get(
                   "PHRI_BENCH_BAR", "1") == "0", dynamic_ncols=True)
    best = [float("-inf")]
    log = (args.out / "trials.jsonl").open("w")

    def progress(record: Any) -> None:
        if not math.isnan(record.score):
            best[0] = max(best[0], record.score)
        log.write(json.dumps(jsonable(trial_dict(record)), allow_nan=False) + "\n")
        log.flush()
        bar.set_postfix_str(f"best {best[0]:.3f}")
        bar.update(1)

    interrupted = [False]

    def interrupt(signum: int, frame: Any) -> None:
        del frame
        if interrupted[0]:  # a second signal: stop now
            raise KeyboardInterrupt
        interrupted[0] = True
        tqdm.write(f"phri-redteam: {signal.Signals(signum).name}: no new trials; finishing "
                   "the running ones and writing the results (again to stop now)",
                   file=sys.stderr)

    previous: dict[int, Any] = {}
    try:
        t1 = time.perf_counter()
        with use_backend(backend, args.address, workers, runtime_env) as cluster:
            start_s = time.perf_counter() - t1
            # After Ray's start (its own handlers come with it).
            previous = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
            t0 = time.perf_counter()
            space = SearchSpace.for_target(target, args.max_events)
            sweep_s = time.perf_counter() - t0
            with executor(workers) as pool:
                result = search(target, space, args.sampler, args.budget, args.seed, pool,
                                workers, args.batch_size, args.episodes_per_trial, progress,
                                stop=lambda: interrupted[0])
                top = result.ranked()[: args.top]
                rescored = rescore(target, top, args.rescore_seeds,
                                   base_seed=1_000_000 + args.seed, pool=pool)
            cpus = cluster.cpus if cluster is not None else float(workers)
    except BackendUnavailableError as error:
        bar.close()
        log.close()
        _fail(parser, "--" + str(error))
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    bar.close()
    log.close()
    data = results_dict(result, backend, args.address, command, args.top, rescored,
                        {"backend_start_s": start_s, "sweep_s": sweep_s, "cluster_cpus": cpus})
    data["interrupted"] = interrupted[0]
    path = write_results(data, args.out)
    data = json.loads(path.read_text())
    (args.out / "top.md").write_text(top_table(data, args.top))
    by_number = {t["number"]: t for t in data["trials"]}
    for rank, number in enumerate(data["top"], start=1):
        Scenario.from_dict(by_number[number]["scenario"]).save_json(args.out / f"top_{rank}.json")
    from phri_envs.redteam.compare import map_plot

    map_plot(data, args.out / "map.png")
    gif = None
    if not args.no_gif:
        from phri_envs.redteam.render import findings_gif

        gif = findings_gif(data, args.out / "best.gif")
    best_trial = by_number[data["top"][0]] if data["top"] else None
    print(f"phri-redteam: {len(data['trials'])} trials, best {target.objective} "
          f"{best_trial['score'] if best_trial else float('nan'):.3f} (trial "
          f"{best_trial['number'] if best_trial else '-'}); wrote {path}, "
          f"{args.out / 'top.md'}" + (f", {gif}" if gif else ""))
    return 0


def console_main() -> None:
    """``sys.exit(main())``."""
    sys.exit(main())


if __name__ == "__main__":
    console_main()
