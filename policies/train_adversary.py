"""Train an adversarial human with stable-baselines3 (PPO or SAC) on an adversary env.

Usage (from the repository root)::

    python -m policies.train_adversary --arm kr5 --objective missed_detection --algo ppo \
        --steps 200000 --seed 0 --out policies/checkpoints/kr5_missed_detection/model.zip \
        [--robot paper_supervisor] [--n-envs 2] [--tensorboard runs/] [--move-base] \
        [--approach-shaping 1.0] [--gamma 0.995]

The envs run in a ``SubprocVecEnv`` over the available cores (``--n-envs``, default the
cores this process may use; ``--vec dummy`` steps them in this process instead, which wins
when other work keeps the cores busy: the workers of a ``SubprocVecEnv`` step in
lockstep; ``--vec batch`` makes them the adversary id's vector env, ``policies.vector_env``:
the sub-envs' physics on ``mujoco.batch``, sharded over ``--workers`` processes, by default
one per core), wrapped as
``policies.common.make_wrapped_env`` (flattened observation, action rescaled to [-1, 1]).
A progress bar shows the steps (tqdm/rich).

The env is trained with its potential-based ``approach`` shaping term (``--approach-shaping``,
beta in 1/m; the env's ``approach_shaping_per_m``): without it the objectives' rewards are
sparse (a contact event with the moving robot, settled 0.5 s after it), and the first
recipe (beta 0, 57k-73k steps) learned to keep the hand away. The shaping sums to at most
beta x 1 m per episode and is never part of a score (the env's docstring, Rewards); its
discount is the learner's per control step, so it changes no optimal policy. (The shipped
checkpoints were trained before that, with the shaping's discount 1: their learners were
also paid a little for staying near the robot.) The discount is 0.995 by default (a horizon
of about 200 decisions, 2.4-3 s without action repeat, ``--action-repeat`` times longer
with it): a contact's reward comes at least 0.5 s after the approach that earned it.
The checkpoint gets a ``.json`` sidecar with the env's id and arguments, the command, the
steps, the wall and CPU time and the throughput (env steps per wall-clock second, all
workers together).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from policies.common import ENV_IDS, EnvFactory, save_record

ALGOS: tuple[str, ...] = ("ppo", "sac")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm", choices=sorted(ENV_IDS), required=True)
    parser.add_argument("--objective", required=True,
                        help="missed_detection, false_alarm, impact_energy, iso_violation")
    parser.add_argument("--robot", default=None, help="controller (default: the arm's)")
    parser.add_argument("--algo", choices=ALGOS, default="ppo")
    parser.add_argument("--steps", type=int, default=200_000, help="total env steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--vec", choices=("subproc", "dummy", "batch"), default="subproc",
                        help="SubprocVecEnv (one process per env), DummyVecEnv (all in "
                             "this process: better on a machine whose cores are busy) or "
                             "batch (the id's vector env: physics on mujoco.batch, "
                             "sub-envs sharded over --workers processes)")
    parser.add_argument("--workers", type=int, default=None,
                        help="--vec batch: worker processes (default: one per core, at most "
                             "--n-envs)")
    parser.add_argument("--n-steps", type=int, default=512,
                        help="PPO rollout length per env")
    parser.add_argument("--episode-duration-s", type=float, default=10.0)
    parser.add_argument("--move-base", action="store_true")
    parser.add_argument("--approach-shaping", type=float, default=1.0,
                        help="beta of the env's approach shaping term (1/m; 0: none)")
    parser.add_argument("--gamma", type=float, default=0.995, help="discount factor")
    parser.add_argument("--action-repeat", type=int, default=1,
                        help="hold each action for this many control steps (RepeatAction)")
    parser.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log dir")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint path (.zip)")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--log-every", type=int, default=5_000, help="print every N steps")
    parser.add_argument("--max-wall-min", type=float, default=float("inf"),
                        help="stop after this many minutes (wall clock)")
    args = parser.parse_args(argv)
    if args.steps <= 0 or args.n_envs <= 0 or args.n_steps <= 1 or args.log_every <= 0:
        parser.error("--steps, --n-envs and --log-every must be positive, --n-steps > 1")
    if args.action_repeat < 1:
        parser.error(f"--action-repeat must be >= 1, got {args.action_repeat}")
    if not 0.0 < args.gamma <= 1.0:
        parser.error(f"--gamma must be in (0, 1], got {args.gamma}")
    if not 0.0 <= args.approach_shaping <= 10.0:
        parser.error(f"--approach-shaping must be in [0, 10] (1/m), got {args.approach_shaping}")
    if args.tensorboard is not None and importlib.util.find_spec("tensorboard") is None:
        parser.error("--tensorboard needs the tensorboard package (pip install tensorboard)")
    return args


def env_kwargs_of(args: argparse.Namespace) -> dict[str, Any]:
    """The adversary env's keyword arguments from the command line."""
    kwargs: dict[str, Any] = {
        "objective": args.objective,
        "episode_duration_s": args.episode_duration_s,
        "move_base": bool(args.move_base),
    }
    if args.approach_shaping > 0.0:
        kwargs["approach_shaping_per_m"] = float(args.approach_shaping)
        # The learner's discount per control step (exact without action repeat; with it the
        # learner discounts per decision and this spreads that over the repeated steps).
        kwargs["approach_shaping_discount"] = float(args.gamma ** (1.0 / args.action_repeat))
    if args.robot is not None:
        kwargs["robot"] = args.robot
    return kwargs


def make_model(algo: str, env: Any, seed: int, n_steps: int, tensorboard: Path | None,
               gamma: float = 0.995) -> Any:
    """PPO or SAC with small MLPs (checkpoints of a few hundred kB).

    Exploration is state-dependent (gSDE, noise resampled every 8 steps for PPO): white
    noise on a hand velocity at 83 Hz only jitters the hand in place, a persistent one
    moves it across the workspace, where the contacts are.
    """
    from stable_baselines3 import PPO, SAC

    log = str(tensorboard) if tensorboard is not None else None
    if algo == "ppo":
        return PPO(
            "MlpPolicy", env, n_steps=n_steps, batch_size=256, n_epochs=10, gamma=gamma,
            gae_lambda=0.95, learning_rate=3e-4, ent_coef=0.0, use_sde=True, sde_sample_freq=8,
            policy_kwargs={"net_arch": [64, 64]}, seed=seed, tensorboard_log=log,
            device="cpu", verbose=0,
        )
    return SAC(
        "MlpPolicy", env, learning_rate=3e-4, buffer_size=200_000, batch_size=256,
        learning_starts=2_000, train_freq=8, gradient_steps=2, gamma=gamma, use_sde=True,
        policy_kwargs={"net_arch": [64, 64]}, seed=seed, tensorboard_log=log, device="cpu",
        verbose=0,
    )


class ProgressLog:
    """An SB3 callback printing steps, throughput and the mean episode return every
    ``every`` env steps (one line, flushed: readable in a log file, unlike the bar); the
    lines are kept in ``rows`` for the sidecar (the learning curve). Training stops once
    ``max_wall_s`` has passed (the steps done are recorded). Env steps are the learner's
    steps times ``action_repeat`` (to within one repeat per episode end)."""

    def __new__(cls, every: int, max_wall_s: float = float("inf"), action_repeat: int = 1
                ) -> Any:
        from stable_baselines3.common.callbacks import BaseCallback

        class _Log(BaseCallback):
            def __init__(self) -> None:
                super().__init__()
                self.rows: list[dict[str, float]] = []
                self._next = every
                self._t0 = time.perf_counter()

            def _on_step(self) -> bool:
                steps = self.num_timesteps * action_repeat
                if steps >= self._next:
                    self._next += every
                    infos = list(self.model.ep_info_buffer)
                    ret = float(sum(e["r"] for e in infos) / len(infos)) if infos else 0.0
                    wall = time.perf_counter() - self._t0
                    row = {"steps": float(steps), "wall_s": wall,
                           "env_steps_per_s": steps / wall,
                           "mean_episode_return": ret}
                    self.rows.append(row)
                    print(f"steps {steps} wall {wall:.0f} s "
                          f"{row['env_steps_per_s']:.0f} steps/s return {ret:.3f}", flush=True)
                return time.perf_counter() - self._t0 < max_wall_s

        return _Log()


def train(args: argparse.Namespace) -> dict[str, Any]:
    """Train, save the checkpoint and its sidecar; returns the record (``args.argv``: the
    command line to record)."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    torch.set_num_threads(1)
    env_id = ENV_IDS[args.arm]
    kwargs = env_kwargs_of(args)
    factory = EnvFactory(env_id, kwargs, args.action_repeat)
    factory()  # validate the arguments here, before forking
    if args.vec == "batch":
        from policies.vector_env import make_vec_env

        workers = args.workers or min(args.n_envs, len(os.sched_getaffinity(0)))
        venv = make_vec_env(env_id, args.n_envs, kwargs, action_repeat=args.action_repeat,
                            num_workers=workers)
        vec_name = f"PhriVectorEnv ({workers} worker(s))"
    else:
        vec_cls = SubprocVecEnv if args.n_envs > 1 and args.vec == "subproc" else DummyVecEnv
        venv = vec_cls([factory] * args.n_envs)
        vec_name = vec_cls.__name__
    venv.seed(args.seed)
    model = make_model(args.algo, venv, args.seed, args.n_steps, args.tensorboard, args.gamma)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    log = ProgressLog(args.log_every, 60.0 * args.max_wall_min, args.action_repeat)
    model.learn(total_timesteps=-(-args.steps // args.action_repeat),
                progress_bar=not args.no_progress, callback=log,
                tb_log_name=f"{args.arm}_{args.objective}_{args.algo}")
    wall_s = time.perf_counter() - wall0
    cpu_main_s = time.process_time() - cpu0
    venv.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    model.save(str(args.out))
    decisions = int(model.num_timesteps)
    steps = decisions * args.action_repeat
    record = {
        "env_id": env_id,
        "env_kwargs": kwargs,
        "algo": args.algo,
        "seed": args.seed,
        "n_envs": args.n_envs,
        "vec_env": vec_name,
        "n_steps_per_env": args.n_steps if args.algo == "ppo" else None,
        "gamma": args.gamma,
        "action_repeat": args.action_repeat,
        "steps": steps,  # env (control) steps: decisions x action_repeat
        "decisions": decisions,
        "wall_time_s": wall_s,
        "learner_cpu_time_s": cpu_main_s,
        "throughput_env_steps_per_s": steps / wall_s,
        "command": "python -m policies.train_adversary " + shlex.join(args.argv),
        "checkpoint_bytes": args.out.stat().st_size,
        "learning_curve": log.rows,
    }
    save_record(args.out, record)
    return record


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    args = parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    record = train(args)
    print(f"{record['steps']} steps in {record['wall_time_s']:.0f} s wall "
          f"({record['throughput_env_steps_per_s']:.0f} env steps/s over {record['n_envs']} "
          f"envs); saved with its sidecar")


if __name__ == "__main__":
    main()
