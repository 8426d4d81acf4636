"""What training, evaluation and the benchmark suite share: the env recipe and checkpoint I/O.

A checkpoint is an SB3 ``.zip`` with a ``.json`` sidecar of the same stem holding the env's
id and keyword arguments and the training record (command, steps, wall and CPU time,
throughput), so that loading rebuilds exactly the env the policy was trained on.
The wrappers: ``FlattenObservation`` (the Dict of physical signals to one vector for an MLP)
and ``RescaleAction`` to [-1, 1] (SB3's recommendation; the env's bounds are 2.0 and 1.6 m/s),
and optionally ``RepeatAction`` (the sidecar's ``action_repeat``, 1 when absent).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import FlattenObservation, RepeatAction, RescaleAction

import phri_envs  # noqa: F401  (registers the ids)

#: The adversary env ids by arm.
ENV_IDS: dict[str, str] = {
    "kr5": "phri_envs/KR5HumanAdversary-v1",
    "lwr4": "phri_envs/LWR4HumanAdversary-v1",
}
#: Folder of the shipped checkpoints.
CHECKPOINT_DIR = Path(__file__).resolve().parent / "checkpoints"


def make_wrapped_env(env_id: str, env_kwargs: dict[str, Any], action_repeat: int = 1
                     ) -> gym.Env:
    """The adversary env as the learner sees it: flattened observation, action in [-1, 1],
    and each action held for ``action_repeat`` control steps (Gymnasium's ``RepeatAction``:
    rewards summed, the last step's observation and info)."""
    if not (isinstance(action_repeat, int) and action_repeat >= 1):
        raise ValueError(f"action_repeat: must be an integer >= 1, got {action_repeat!r}")
    env = gym.make(env_id, **env_kwargs)
    env = FlattenObservation(env)
    env = RescaleAction(env, np.float32(-1.0), np.float32(1.0))
    return RepeatAction(env, action_repeat) if action_repeat > 1 else env


class EnvFactory:
    """A picklable ``() -> env`` for ``SubprocVecEnv`` (Monitor-wrapped for episode stats)."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], action_repeat: int = 1) -> None:
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs)
        self.action_repeat = action_repeat

    def __call__(self) -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        return Monitor(make_wrapped_env(self.env_id, self.env_kwargs, self.action_repeat))


def sidecar_path(checkpoint: Path) -> Path:
    """The ``.json`` beside a checkpoint ``.zip``."""
    return Path(checkpoint).with_suffix(".json")


def save_record(checkpoint: Path, record: dict[str, Any]) -> None:
    """Write the sidecar (env id, env kwargs, training record)."""
    sidecar_path(checkpoint).write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")


def load_record(checkpoint: Path) -> dict[str, Any]:
    """Read the sidecar of a checkpoint."""
    path = sidecar_path(checkpoint)
    if not path.exists():
        raise ValueError(f"checkpoint: no sidecar {path.name} beside {checkpoint}")
    return dict(json.loads(path.read_text()))


def load_adversary(checkpoint: Path) -> tuple[Any, dict[str, Any]]:
    """The trained model (PPO or SAC, by the sidecar) and its record."""
    from stable_baselines3 import PPO, SAC

    record = load_record(checkpoint)
    algos = {"ppo": PPO, "sac": SAC}
    algo = record.get("algo")
    if algo not in algos:
        raise ValueError(
            f"checkpoint: algo {algo!r} in the sidecar; valid choices: {sorted(algos)}"
        )
    return algos[algo].load(str(checkpoint), device="cpu"), record


def shipped_checkpoints() -> list[Path]:
    """Every shipped checkpoint (``policies/checkpoints/*/*.zip``)."""
    return sorted(CHECKPOINT_DIR.glob("*/*.zip"))
