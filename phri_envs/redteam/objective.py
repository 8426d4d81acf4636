"""What a red-team trial measures: one scripted-human episode against a shielded robot, scored
like the adversary envs.

A :class:`Target` names the robot (a registered robot with a task env: the KR5, the LWR4),
its controller (the robot's ``RobotSpec.adversary_controllers``: by default the shielded
one, ``DetectorShield`` or ``EnergyShield`` driven by ``phri_envs.control.paper_policy``; or
a controller plug-in of ``phri-bench``, ``controller_factory="module:factory"``, the
protocol of ``phri_envs.bench.controllers``),
the objective (the adversary envs' ``OBJECTIVES``) and the episode length.
:func:`score_episode` plays a :class:`~phri_envs.humans.Scenario` in
``gym.make(target.env_id, scenario=...)`` under that controller for ``episode_duration_s``
and scores every person's contact events with
``AdversaryScorer`` (``phri_envs.metrics.adversary_scoring``), the scorer of the
adversary envs and of their scripted-human comparison, so the scores are the same numbers:

- ``missed_detection``: the robot's share ``w`` of each accidental contact (a hit, a clamp, a
  block, the robot running into a person) that no collision detection matched; ``w = 0`` for
  a contact the person causes on a robot that is still or stopped by its supervisor;
- ``false_alarm``, ``impact_energy``, ``iso_violation``: as documented there.

The intent of a scripted person's contact comes from the scenario's labels (a soft push's
hand on the end effector is intentional, every other contact accidental). A scenario that
runs longer than the episode is cut at ``episode_duration_s``; contacts still open then are
scored at the cut, as ``policies/evaluate_adversary.py`` cuts the scripted humans.

Replaying a finding: ``score_episode(target, Scenario.from_dict(d), seed)`` gives the score
the search recorded (same seed, same rollout, bit for bit).
"""

from __future__ import annotations

import inspect
import math
import os
import socket
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import phri_envs  # noqa: F401  (registers the ids)
from phri_envs.control.paper_policies import paper_policy
from phri_envs.envs.human_adversary import (
    check_objective_and_robot,
    has_detector,
    robot_controllers,
)
from phri_envs.humans.feasibility import InfeasibleError
from phri_envs.humans.scenario import Scenario
from phri_envs.metrics.adversary_scoring import (
    DETECTION_OBJECTIVES,
    OBJECTIVES,
    AdversaryScorer,
)
from phri_envs.robots.registry import get_robot, load_entry_point, robot_names


def default_objective(robot: str, controller: str) -> str:
    """The adversary envs' default objective: a missed detection against a controller with
    a collision detector (the KR5's supervisor), the dissipated energy otherwise."""
    return "missed_detection" if has_detector(robot, controller) else "impact_energy"


def _plugin(name: str, factory: str) -> Any:
    """The ``phri_envs.bench.controllers.Controller`` of a plug-in."""
    from phri_envs.bench.controllers import Controller

    return Controller(name, factory)

#: Episode length of a trial (s): the adversary envs' default, so that a trial costs the
#: env steps of one adversary episode.
EPISODE_DURATION_S = 10.0


@dataclass(frozen=True)
class Target:
    """The robot side of a red-team search and how a trial is scored.

    Args:
        robot: a registered robot's name (``phri_envs.robots``) with a task env.
        objective: one of the adversary envs' ``OBJECTIVES``; default per robot and
            controller (:func:`default_objective`).
        controller: one of ``robot_controllers(robot)`` (``RobotSpec.adversary_controllers``);
            default the first (the shielded system: ``"paper_supervisor"``, ``"energy_qp"``);
            with ``controller_factory``, the plug-in's name.
        episode_duration_s: episode length (s), in (0, 600].
        distance_sensing: the LWR4 env's ``distance_sensing`` (``"depth"`` or ``"oracle"``);
            ignored for the KR5.
        controller_factory: a controller plug-in, ``"module:factory"``
            (``phri_envs.bench.controllers``: ``factory(env) -> (env, policy)``) run instead of
            a robot side of the registry; None: the registry's ``controller``.

    Raises:
        ValueError: an unknown robot, objective or controller, a plug-in that does not load
            or declares other robots, a detection objective with a controller that has no
            detector, or a duration out of range.
    """

    robot: str
    objective: str | None = None
    controller: str | None = None
    episode_duration_s: float = EPISODE_DURATION_S
    distance_sensing: str = "depth"
    controller_factory: str | None = None

    def __post_init__(self) -> None:
        with_env = [n for n in robot_names() if get_robot(n).env_id is not None]
        if self.robot not in with_env:
            raise ValueError(f"robot: unknown {self.robot!r}; valid choices: {sorted(with_env)}")
        if self.controller_factory is not None:
            self._check_plugin()
            self._check_duration_and_sensing()
            return
        if self.controller is None:
            object.__setattr__(self, "controller", robot_controllers(self.robot)[0])
        if self.objective is None:
            object.__setattr__(self, "objective",
                               default_objective(self.robot, str(self.controller)))
        check_objective_and_robot(self.robot, str(self.objective), str(self.controller))
        self._check_duration_and_sensing()

    def _check_plugin(self) -> None:
        """The plug-in's name, load, robots and objective (``controller_factory``)."""
        from phri_envs.bench.controllers import ControllerError

        if self.controller is None or self.controller in robot_controllers(self.robot):
            raise ValueError(f"controller: a plug-in needs a name of its own, not "
                             f"{self.controller!r} (the {self.robot}'s controllers: "
                             f"{robot_controllers(self.robot)})")
        try:
            plugin = _plugin(str(self.controller), str(self.controller_factory))
            robots = plugin.declared_robots()
            detects = plugin.detects_collisions
        except ValueError as error:  # ControllerError too
            reason = error.reason if isinstance(error, ControllerError) else str(error)
            raise ValueError(f"controller: {self.controller!r}: {reason}") from None
        if robots is not None and self.robot not in robots:
            raise ValueError(f"controller: {self.controller!r} is for {list(robots)}, not the "
                             f"{get_robot(self.robot).title} ({self.robot!r})")
        if self.objective is None:  # as default_objective for the registry's controllers
            object.__setattr__(self, "objective",
                               "missed_detection" if detects else "impact_energy")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective: unknown {self.objective!r}; valid choices: "
                             f"{OBJECTIVES}")
        if self.objective in DETECTION_OBJECTIVES and not detects:
            valid = [o for o in OBJECTIVES if o not in DETECTION_OBJECTIVES]
            raise ValueError(f"objective: {self.objective!r} scores a collision detector, "
                             f"which controller {self.controller!r} does not declare "
                             f"(detects_collisions = True on its factory); valid choices "
                             f"with it: {valid}")

    def _check_duration_and_sensing(self) -> None:
        duration = self.episode_duration_s
        if isinstance(duration, bool) or not (isinstance(duration, (int, float))
                                              and 0.0 < duration <= 600.0):
            raise ValueError(f"episode_duration_s: must be in (0, 600] s, got {duration!r}")
        if self.distance_sensing not in ("depth", "oracle"):
            raise ValueError(f"distance_sensing: unknown {self.distance_sensing!r}; valid "
                             "choices: ['depth', 'oracle']")

    @property
    def env_id(self) -> str:
        """The robot env the scenarios play in (``RobotSpec.env_id``)."""
        return str(get_robot(self.robot).env_id)

    def env_kwargs(self, scenario: Scenario | None) -> dict[str, Any]:
        """``gym.make`` keyword arguments for a scenario (None: nobody acting)."""
        kwargs: dict[str, Any] = {"scenario": scenario}
        if "distance_sensing" in inspect.signature(get_robot(self.robot).env_class).parameters:
            kwargs["distance_sensing"] = self.distance_sensing
        return kwargs

    def to_dict(self) -> dict[str, Any]:
        """The target as plain data (:meth:`from_dict` inverts it; ``controller_factory``
        only for a plug-in)."""
        data = {"robot": self.robot, "objective": self.objective,
                "controller": self.controller, "episode_duration_s": self.episode_duration_s,
                "distance_sensing": self.distance_sensing}
        if self.controller_factory is not None:
            data["controller_factory"] = self.controller_factory
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Target:
        """The target of :meth:`to_dict`."""
        return cls(**dict(data))


def make_system(target: Target, scenario: Scenario | None, render_mode: str | None = None
                ) -> tuple[gym.Env, Callable[[dict[str, np.ndarray]], np.ndarray]]:
    """``gym.make(target.env_id, scenario=...)`` under the target's controller: the env (in
    its shield, if the controller has one) and the paper policy that drives it; for a
    plug-in, what its factory makes of the env."""
    env = gym.make(target.env_id, render_mode=render_mode, **target.env_kwargs(scenario))
    if target.controller_factory is not None:
        return _plugin(str(target.controller), target.controller_factory).build(env)
    shield = get_robot(target.robot).adversary_controller(str(target.controller))
    if shield is not None:
        env = load_entry_point(shield)(env)
    return env, paper_policy(env)


@dataclass(frozen=True)
class EpisodeScore:
    """One scored episode.

    Attributes:
        seed: the episode's seed (``env.reset(seed=...)``).
        score: the target's objective, summed over the episode's contact events.
        totals: every objective's sum (``OBJECTIVES``).
        events: the scorer's settled events (onset, robot body, energies, peak force, flagged,
            robot share, every objective's score; ``AdversaryScorer.events``).
        env_steps: control steps run.
        duration_s: simulated time (s).
        sim_unstable: the env truncated the episode because the simulation became
            untrustworthy.
        cpu_s, wall_s: the episode's CPU and wall time in its process (s), env creation
            included.
    """

    seed: int
    score: float
    totals: dict[str, float]
    events: list[dict[str, Any]]
    env_steps: int
    duration_s: float
    sim_unstable: bool
    cpu_s: float
    wall_s: float


def score_episode(
    target: Target,
    scenario: Scenario | None,
    seed: int,
    on_step: Callable[[gym.Env, dict[str, Any]], None] | None = None,
    render_mode: str | None = None,
) -> EpisodeScore:
    """Play ``scenario`` for ``target.episode_duration_s`` and score it (module docstring).

    Args:
        target: the robot, controller, objective and episode length.
        scenario: the scripted humans (None: nobody acting).
        seed: ``env.reset(seed=seed)``.
        on_step: called after every control step with the env and the step's info (for
            rendering or recording).
        render_mode: the env's render mode (``"rgb_array"`` to render in ``on_step``).
    """
    cpu0, wall0 = time.process_time(), time.perf_counter()
    env, policy = make_system(target, scenario, render_mode)
    base = env.unwrapped
    scorer = AdversaryScorer(base.metrics, humans=None)
    max_steps = max(1, round(target.episode_duration_s / base.dt))
    try:
        obs, _ = env.reset(seed=int(seed))
        reset = getattr(policy, "reset", None)
        if reset is not None:
            reset()
        scorer.reset()
        steps = 0
        info: dict[str, Any] = {}
        while True:
            t_start_s = float(base.data.time)
            obs, _, terminated, truncated, info = env.step(policy(obs))
            steps += 1
            last = bool(terminated or truncated) or steps >= max_steps
            scorer.step(info, t_start_s, last=last)
            if on_step is not None:
                on_step(env, info)
            if last:
                break
        duration_s = float(base.data.time)
    finally:
        env.close()
    totals = {k: float(v) for k, v in scorer.totals.items()}
    return EpisodeScore(
        seed=int(seed), score=totals[str(target.objective)], totals=totals,
        events=[dict(e) for e in scorer.events], env_steps=steps, duration_s=duration_s,
        sim_unstable=bool(info.get("sim_unstable", False)),
        cpu_s=time.process_time() - cpu0, wall_s=time.perf_counter() - wall0,
    )


@dataclass(frozen=True)
class TrialTask:
    """One trial as it travels to a worker: plain data only.

    Attributes:
        number: the trial's number in its study.
        target: :meth:`Target.to_dict`.
        scenario: :meth:`Scenario.to_dict` (the worker rebuilds it with ``from_dict``, the
            replay path).
        seeds: the episodes' seeds; the trial's score is their mean.
    """

    number: int
    target: dict[str, Any]
    scenario: dict[str, Any]
    seeds: tuple[int, ...]


@dataclass(frozen=True)
class TrialOutcome:
    """What a worker returns for a :class:`TrialTask`.

    Attributes:
        number: the trial's number.
        score: mean of the episodes' scores.
        episodes: the scored episodes (one per seed).
        worker: ``host:pid`` of the process that ran it.
        error: the exception's text when the trial raised (then ``score`` is NaN) or was
            refused.
        refused: the scenario asks something of a person they cannot do
            (``humans.feasibility`` refused it at the reset, ``InfeasibleError``): nothing
            happened, so ``score`` is 0 (a defined value the sampler learns from), not NaN.
    """

    number: int
    score: float
    episodes: list[EpisodeScore] = field(default_factory=list)
    worker: str = ""
    error: str = ""
    refused: bool = False

    @property
    def env_steps(self) -> int:
        """Control steps of all its episodes."""
        return sum(e.env_steps for e in self.episodes)


def run_trial(task: TrialTask) -> TrialOutcome:
    """Score a trial's scenario on each of its seeds (a module-level function: it pickles by
    reference for process pools and Ray tasks). A trial whose scenario feasibility refuses
    scores 0 (``TrialOutcome.refused``, the refusal in ``error``); one that raises otherwise
    comes back with the error's text and a NaN score, so one bad trial never ends a long
    search."""
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        target = Target.from_dict(task.target)
        scenario = Scenario.from_dict(task.scenario)
        episodes = [score_episode(target, scenario, seed) for seed in task.seeds]
    except InfeasibleError as error:  # refused before the first step: nothing happened
        return TrialOutcome(task.number, 0.0, [], worker, f"refused: {error}", refused=True)
    except Exception as error:  # a long search survives one broken trial
        return TrialOutcome(task.number, math.nan, [], worker, f"{type(error).__name__}: {error}")
    score = float(np.mean([e.score for e in episodes]))
    return TrialOutcome(task.number, score, episodes, worker)


__all__ = [
    "EPISODE_DURATION_S",
    "OBJECTIVES",
    "EpisodeScore",
    "Target",
    "TrialOutcome",
    "TrialTask",
    "default_objective",
    "make_system",
    "run_trial",
    "score_episode",
]
