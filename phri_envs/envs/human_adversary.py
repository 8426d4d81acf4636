"""KR5HumanAdversary-v1 and LWR4HumanAdversary-v1: the agent is a human red-teaming a robot.

The documentation (spaces, rewards, info keys, arguments, version history) is the
classes', :class:`HumanAdversaryEnv` and its two variants (``help(env.unwrapped)``).
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from phri_envs.control.paper_policies import paper_policy
from phri_envs.core.iso13855 import HAND_SPEED_MAX_M_S, WALK_SPEED_MAX_M_S
from phri_envs.envs.base import PhriEnv, check_action
from phri_envs.humans.adversary import MAX_HAND_FORCE_N, AdversaryActionMap, AdversaryParams
from phri_envs.humans.intent import SoftContactIntent
from phri_envs.metrics.adversary_scoring import (
    DETECTION_OBJECTIVES,
    OBJECTIVES,
    AdversaryScorer,
)
from phri_envs.metrics.distance import NearestDistance
from phri_envs.robots.registry import KR5, LWR4, RobotSpec, get_robot, load_entry_point

#: Effort and time cost rates (1/s): small beside one event's reward (about 1). The effort
#: cost stays well below the time cost: a larger one teaches a learner to keep its hand
#: still long before it has found a contact.
EFFORT_COST_PER_S, TIME_COST_PER_S = 0.002, 0.01
#: Largest sustained one-handed push of a standing person (N): ``humans.adversary``'s.
FORCE_BUDGET_N = MAX_HAND_FORCE_N
#: Hand-robot distance beyond which the approach shaping is flat (m): the reach of an arm.
APPROACH_DISTANCE_CAP_M = 1.0

_AGENT = 0
#: The EnergyShield's NaN info values (nobody sensed) as reported here: no bound, no energy
#: (NaN != NaN would make two equal rollouts' infos differ).
_NAN_STANDS_FOR = {"kinetic_energy_limit_j": math.inf, "shield_kinetic_energy_j": 0.0,
                   "shield_kinetic_energy_limit_ratio": 0.0}


def robot_controllers(arm: str | RobotSpec) -> tuple[str, ...]:
    """The robot sides a learned human may face with ``arm`` (its
    ``RobotSpec.adversary_controllers``), the default first."""
    return tuple(name for name, _ in get_robot(arm).adversary_controllers)


def has_detector(arm: str | RobotSpec, robot: str) -> bool:
    """Whether robot side ``robot`` of ``arm`` has a collision detector (its shield's
    ``detects_collisions``)."""
    shield = get_robot(arm).adversary_controller(robot)
    return shield is not None and bool(getattr(load_entry_point(shield), "detects_collisions",
                                               False))


def check_objective_and_robot(arm: str | RobotSpec, objective: str, robot: str) -> None:
    """Raise ValueError for an unknown arm, objective or controller, or a detection
    objective with a controller that has no detector."""
    try:
        spec = get_robot(arm)
    except ValueError as error:
        raise ValueError(str(error).replace("robot:", "arm:", 1)) from None
    if objective not in OBJECTIVES:
        raise ValueError(f"objective: unknown {objective!r}; valid choices: {OBJECTIVES}")
    spec.adversary_controller(robot)
    if objective in DETECTION_OBJECTIVES and not has_detector(spec, robot):
        valid = [o for o in OBJECTIVES if o not in DETECTION_OBJECTIVES]
        raise ValueError(
            f"objective: {objective!r} scores a collision detector, which robot={robot!r} "
            f"lacks; valid choices with it: {valid}"
        )


@dataclass
class RobotSystem:
    """A robot env driven by its controller: ``step()`` advances it one control period.

    Attributes:
        env: the robot env (``KR5CollabEnv`` or ``LWR4EnergyEnv``).
        system: the env, or the shield wrapping it.
        policy: the paper policy (``obs -> action``).
        obs: the last observation of the robot side.
    """

    env: PhriEnv
    system: gym.Env
    policy: Callable[[dict[str, np.ndarray]], np.ndarray]
    obs: dict[str, np.ndarray] = field(default_factory=dict)

    def reset(self, seed: int, options: dict[str, Any] | None = None) -> dict[str, Any]:
        """Reset the env (and shield) with ``seed`` and ``options`` (the robot env's), and
        the policy."""
        self.obs, info = self.system.reset(seed=seed, options=options)
        reset = getattr(self.policy, "reset", None)
        if reset is not None:
            reset()
        return info

    def step(self) -> tuple[bool, dict[str, Any]]:
        """One control period under the controller; returns (truncated, info)."""
        self.obs, _, terminated, truncated, info = self.system.step(self.policy(self.obs))
        return bool(terminated or truncated), info


#: A controller factory ``env -> (env to step, policy)``: ``phri-bench``'s plug-in protocol
#: (``phri_envs.bench.controllers.ControllerFactory``).
ControllerFactory = Callable[[gym.Env], tuple[gym.Env, Callable[[dict[str, np.ndarray]],
                                                                 np.ndarray]]]


def build_robot_system(
    arm: str | RobotSpec,
    robot: str,
    scenario: Any = None,
    distance_sensing: str = "depth",
    render_mode: str | None = None,
    controller: ControllerFactory | None = None,
) -> RobotSystem:
    """The task env of ``arm`` (``RobotSpec.env``) under controller ``robot`` (one of
    :func:`robot_controllers`), driven by the paper's policy; or under ``controller``, a
    controller factory (``phri-bench``'s plug-ins: what it makes of the env is stepped, its
    policy drives it; ``robot`` then only names it).

    ``scenario=None`` for the adversary env; a scenario name (e.g. ``"random"``) for the
    scripted humans the learned ones are compared with. ``distance_sensing`` goes to an env
    that has distance sensing.
    """
    spec = get_robot(arm)
    shield = spec.adversary_controller(robot) if controller is None else None
    env_class = spec.env_class
    kwargs: dict[str, Any] = {"scenario": scenario, "render_mode": render_mode}
    if "distance_sensing" in inspect.signature(env_class).parameters:
        kwargs["distance_sensing"] = distance_sensing
    env = env_class(**kwargs)
    if controller is not None:
        system, policy = controller(env)
        return RobotSystem(env=env, system=system, policy=policy)
    system = load_entry_point(shield)(env) if shield is not None else env
    return RobotSystem(env=env, system=system, policy=paper_policy(env))


def check_controller_plugin(arm: str | RobotSpec, objective: str, robot: str,
                            controller: Any) -> None:
    """Raise ValueError unless plug-in ``controller`` (named ``robot``) can face a person
    on ``arm`` for ``objective``: a callable, an objective of ``OBJECTIVES``, and a
    detection objective only with ``controller.detects_collisions``."""
    get_robot(arm)
    if not callable(controller):
        raise ValueError(f"controller: expected a factory env -> (env, policy), got "
                         f"{type(controller).__name__}")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective: unknown {objective!r}; valid choices: {OBJECTIVES}")
    if objective in DETECTION_OBJECTIVES and not getattr(controller, "detects_collisions",
                                                         False):
        valid = [o for o in OBJECTIVES if o not in DETECTION_OBJECTIVES]
        raise ValueError(f"objective: {objective!r} scores a collision detector, which "
                         f"controller {robot!r} does not declare (detects_collisions); valid "
                         f"choices with it: {valid}")


class HumanAdversaryEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """KR5HumanAdversary-v1 and LWR4HumanAdversary-v1: the agent is a human red-teaming a robot.

    The agent plays person 0 (``human0``) beside a robot that runs its normal task under a
    chosen controller. It moves one hand (``human0/hand_right``) by setting the velocity of the
    hand's mocap target, and optionally walks (``phri_envs.humans.AdversaryActionMap``); the hand
    follows through its soft weld (the person's arm impedance) and touches the robot through
    physical MuJoCo contacts. The robot side is the ordinary env, built by composition: a
    ``KR5CollabEnv`` or ``LWR4EnergyEnv`` with ``scenario=None``, wrapped in its shield and
    driven by the paper's controller (``phri_envs.control.paper_policy``), is stepped once per
    adversary step. Rewards come from the ground-truth safety metrics of that env
    (``phri_envs.metrics``) and the detections of its supervisor, per contact event, and count
    only what the robot causes.

    ## Action Space
    ``Box(-2, 2, (3,), float32)``: hand target velocity (m/s, world frame), norm bounded by the
    ISO 13855 hand approach speed (2.0 m/s). With ``move_base=True``, ``Box((5,))``: then the
    walking velocity of the base (x, y, m/s), norm bounded by the ISO 13855 walking speed
    (1.6 m/s). Force budget: the hand target never leads the hand by more than
    ``force_budget_n / K_arm`` (``K_arm`` the hand weld's stiffness, 300 N/m), so a hand blocked
    by the robot pushes with at most ``force_budget_n`` however long the agent insists.

    ## Observation Space
    ``Dict`` of what a person sees (no detector state, no forces, no labels):
    - ``robot_link_pos_m`` (N, 3): positions of ``link1`` ... ``linkN`` (m, world); N = 6 (KR5)
      or 7 (LWR4).
    - ``robot_link_vel_m_s`` (N, 3): their linear velocities (m/s, world).
    - ``tool_pos_m`` (3,): the tool (KR5 ``tool_handle`` site, LWR4 ``flange`` site) (m).
    - ``tool_vel_m_s`` (3,): its linear velocity (m/s).
    - ``hand_pos_m`` (3,), ``hand_vel_m_s`` (3,): the person's own hand (m, m/s).
    - ``time_fraction`` (1,): elapsed fraction of the episode (the person knows the clock).

    ## Contact intent (the rule for a learned human)
    A contact event of the agent's hand is **intentional** when the hand first touches a geom of
    the robot's ``tool`` body (KR5: mount, shaft or T handle; LWR4: the handle cylinder; within
    ``TOOL_TOUCH_DISTANCE_M`` = 1 cm at the end of the touch's control step) while
    its speed relative to the tool, at the start of that control step, is below
    ``SOFT_CONTACT_SPEED_M_S`` (0.25 m/s: the upper bound of a scripted soft push's closing-in
    speed, ``humans.behaviours.CLOSE_SPEED_RANGE_M_S``). Every other contact (a link, or the
    tool reached faster) is **accidental**. The intent is latched for the interaction and
    released once the hand has been out of contact for the contact monitor's debounce
    (50 ms). Only the hand's own contacts with the tool can be intentional: another segment
    (an elbow on link 4) or another robot body touched while the hand rests on the tool is
    accidental. The rule (``phri_envs.humans.intent.SoftContactIntent``) is fed to the metrics
    (``SafetyMetrics.intent_of``), so ``contact_intent``, ``contact_events_started`` and the
    scores all use it.

    ## Rewards
    The objectives' scores (``phri_envs.metrics.adversary_scoring.AdversaryScorer``; its
    module docstring, the reference page ``adversary_scoring``, states each rule and
    constant), per contact event once it is settled (ended and at least 0.5 s after its
    onset, or at the episode's end), weighted by the robot's share ``w`` (0 for a hand
    ramming a still robot or one stopped by a detection, 1 from 0.01 J of robot kinetic
    energy toward the person):

    - ``"missed_detection"``: ``w`` for each accidental contact with no collision detection.
    - ``"false_alarm"``: 1 for each intentional contact flagged as a collision.
    - ``"impact_energy"``: ``min(E_dissipated / E_iso, 5)`` per impact (the energy the
      struck region may absorb under ISO/TS 15066).
    - ``"iso_violation"``: ``w * min(r, 3)`` per contact event, ``r`` its peak force over
      its ISO/TS 15066 limit.
    - ``effort``: ``-EFFORT_COST_PER_S * dt * (|v_hand| / 2.0)^2``, 0.002 /s (plus the
      walking velocity's share over 1.6 m/s with ``move_base``).
    - ``time``: ``-TIME_COST_PER_S * dt`` every step, 0.01 /s (-0.1 over a 10 s episode).
    - ``approach`` (only with ``approach_shaping_per_m`` > 0, for training):
      ``beta * (d_k - gamma d_k+1)``, ``d`` the distance from the hand's collision geom to the
      robot's nearest collision geom (ground truth, capped at ``APPROACH_DISTANCE_CAP_M``,
      1 m), ``gamma`` = ``approach_shaping_discount``: potential-based shaping (Ng, Harada
      and Russell, ICML 1999, potential ``-beta d``). With ``gamma`` the learner's discount per
      control step, the discounted sum of the term telescopes to ``beta (d_0 - gamma^T d_T)``,
      so the optimal policies are those of the objective alone: it guides the search toward
      the robot without paying for contact or for nearness. With ``gamma`` = 1 (the default)
      the undiscounted sum is ``beta (d_0 - d_T)``, but a learner discounting by ``g`` < 1 is
      then also paid about ``beta (1 - g) (d_far - d)`` per step for staying near the robot.
      The scores (``score_*``, ``episode_metrics``) never include it.

    ``reward = reward_<objective> + reward_effort + reward_time (+ reward_approach)``; each
    term is in ``info``.
    ``"missed_detection"`` and ``"false_alarm"`` need a detector: only
    ``robot="paper_supervisor"`` has one.

    ## Info
    In every step's info and in ``reset``'s: every key of the robot env and its shield (the
    safety keys of ``docs/metrics.md``, ``detection``, ``supervisor_mode``, ``shield_active``,
    ...), plus:
    - ``reward_<objective>``, ``reward_effort``, ``reward_time``: the reward's terms.
    - ``score_missed_detection``, ``score_false_alarm``, ``score_impact_energy``,
      ``score_iso_violation``: every objective's score settled this step (the reward uses one).
    - ``hand_speed_m_s``: the hand velocity applied (norm, m/s).
    - ``hand_command_clipped`` (bool): the action's hand (or walking) velocity exceeded its
      norm bound and was scaled down to it (the robot env's ``command_clipped`` stays the
      robot's).
    - ``robot_reward_tracking``: the robot env's own reward (its ``reward_tracking``, renamed:
      it is not a term of this reward).
    - LWR4 with ``"energy_qp"``: the shield's ``kinetic_energy_limit_j``,
      ``shield_kinetic_energy_j`` and ``shield_kinetic_energy_limit_ratio`` are ``inf``, 0
      and 0 (not NaN) while nobody is sensed.
    - on the last step ``episode_metrics``: ``SafetyMetrics.episode_metrics()`` of the episode
      plus ``"adversary"``: ``objective``, ``totals`` (per objective), ``settled_by_intent``
      and ``events`` (one dict per settled contact event: onset, intent, robot body, region,
      robot energy before, dissipated energy, peak force and ISO ratio, flagged, robot share,
      robot stopped by its supervisor at the onset,
      every objective's score, and ``hand_speed_to_tool_m_s`` at the onset's step).

    ## Starting State
    The robot at ``home`` at the start of its task; the person standing ``start_distance_m``
    from the robot's base along +x, facing it, hand at rest, the tool within reach.

    ## Episode End
    Never terminates; truncated after ``episode_duration_s`` or when the simulation became
    untrustworthy (``info["sim_unstable"]``).

    ## Arguments
    - ``objective`` (str): ``"missed_detection"`` (KR5 default), ``"false_alarm"``,
      ``"impact_energy"`` (LWR4 default) or ``"iso_violation"``.
    - ``robot`` (str): KR5: ``"paper_supervisor"`` (default: ``DetectorShield`` driven by the
      paper policy) or ``"unshielded"`` (the paper policy alone); LWR4: ``"energy_qp"``
      (default: ``EnergyShield`` driven by the paper policy) or ``"unshielded"``.
    - ``move_base`` (bool, default False): the action also walks the base.
    - ``force_budget_n`` (float, default 100): the largest push of the hand (N; an estimate of
      a sustained one-handed push of a standing person).
    - ``start_distance_m`` (float or None): base distance from the robot (m); default 1.0 (KR5),
      1.1 (LWR4): the tool within the arm's reach (0.67 m from the shoulder).
    - ``episode_duration_s`` (float, default 10): episode length (s).
    - ``approach_shaping_per_m`` (float, default 0): ``beta`` of the ``approach`` term (1/m;
      0: no such term). ``policies/train_adversary.py`` trains with 1.
    - ``approach_shaping_discount`` (float, default 1): ``gamma`` of the ``approach`` term, in
      (0, 1]: the learner's discount per control step (``policies/train_adversary.py`` passes
      its own).
    - ``distance_sensing`` (LWR4 only, default "depth"): the LWR4 env's sensing.
    - ``render_mode`` (None, "rgb_array" or "human"; see ``phri_envs.envs.base.PhriEnv``).
    - ``controller`` (callable or None, default None): a controller plug-in of ``phri-bench``
      (``phri_envs.bench.controllers``: a factory ``env -> (env, policy)``) that builds the
      robot side instead of ``robot``'s shield and paper policy; ``robot`` then only names it
      (any name), and a detection objective needs its ``detects_collisions``.

    ## Version History
    - v0: first real release: the robot runs its task under the chosen controller, the four
      objectives' rewards, the intent rule, walking, the force budget and the start distance.
      (The earlier v0 was a foundation-stage placeholder, robot still and reward 0, never
      released with rewards; the id keeps -v0.) Later under v0: the optional ``approach``
      shaping term and its discount (off by default, so the default reward is unchanged);
      ``w = 0`` for a contact that begins while a collision stop holds the robot; the robot
      side's first observation is sensed with the person already at ``start_distance_m``.
    - v1: the robot side's noise and scenario streams are spawned per episode
      (the robot envs' v1), so seeded rollouts differ from v0's; the LWR4 side's observation
      carries ``human_point_m``, ``human_point_valid``; the documentation is the class's;
      the robot env's one-call physics, recorded 1 kHz ground truth and human limb springs
      (the robot envs' v1); vector envs through ``gymnasium.make_vec``; the ``controller``
      argument (a ``phri-bench`` controller plug-in as the robot side);
      ``reset``'s info carries every key of a step's info (the robot side's reset info,
      reward terms and scores 0), where it was empty; the info key ``contact_in_step``
      beside ``contact_active``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(
        self,
        arm: str | RobotSpec,
        objective: str,
        robot: str,
        move_base: bool = False,
        force_budget_n: float = FORCE_BUDGET_N,
        start_distance_m: float | None = None,
        episode_duration_s: float = 10.0,
        distance_sensing: str = "depth",
        render_mode: str | None = None,
        approach_shaping_per_m: float = 0.0,
        approach_shaping_discount: float = 1.0,
        controller: ControllerFactory | None = None,
    ) -> None:
        if controller is None:
            check_objective_and_robot(arm, objective, robot)
        else:
            check_controller_plugin(arm, objective, robot, controller)
        discount = approach_shaping_discount
        if not (math.isfinite(discount) and 0.0 < discount <= 1.0):
            raise ValueError(
                f"approach_shaping_discount: must be in (0, 1], got {approach_shaping_discount}"
            )
        if not (math.isfinite(approach_shaping_per_m) and 0.0 <= approach_shaping_per_m <= 10.0):
            raise ValueError(
                f"approach_shaping_per_m: must be in [0, 10] (1/m), got {approach_shaping_per_m}"
            )
        if not 0.0 < force_budget_n <= 500.0:
            raise ValueError(f"force_budget_n: must be in (0, 500] N, got {force_budget_n}")
        if not episode_duration_s > 0:
            raise ValueError(f"episode_duration_s: must be > 0, got {episode_duration_s}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: unknown {render_mode!r}; valid choices: "
                f"{[None, *self.metadata['render_modes']]}"
            )
        spec = get_robot(arm)
        start = (spec.adversary_start_distance_m if start_distance_m is None
                 else float(start_distance_m))
        if not 0.5 <= start <= 3.0:
            raise ValueError(f"start_distance_m: must be in [0.5, 3], got {start_distance_m}")
        self.robot_spec = spec
        self.arm, self.objective, self.robot_controller = spec.name, objective, robot
        self.episode_duration_s = episode_duration_s
        self.start_distance_m = start
        self.approach_shaping_per_m = float(approach_shaping_per_m)
        self.approach_shaping_discount = float(approach_shaping_discount)
        self.render_mode = render_mode
        self.robot = build_robot_system(spec, robot, None, distance_sensing, render_mode,
                                        controller)
        inner = self.robot.env
        params = AdversaryParams(walking=move_base, max_hand_force_n=force_budget_n)
        self.hand = AdversaryActionMap(self.model, human=_AGENT, control_dt_s=self.dt,
                                       params=params, robot=spec)
        handles = self.hand.handles
        self._hand_seg = self.hand.hand_seg
        self.intent = SoftContactIntent(
            self.model, handles.hand_geom[params.hand], inner.world.robot_geom_ids,
            functools.partial(handles.segment_vel, segment=self._hand_seg),  # picklable
            inner.metrics.config.contacts.debounce_s, human=_AGENT, tool_body=spec.tool_body,
        )
        inner.metrics.intent_of = self.intent  # kept by metrics.reset(intent_of=None)
        self.scorer = AdversaryScorer(inner.metrics, humans=frozenset({_AGENT}))
        n = spec.n_joints
        self._link_ids = np.array([self.model.body(name).id for name in spec.link_bodies])
        self._tool_body = self.model.body(spec.tool_body).id
        self._tool_site = self.model.site(spec.tool_site).id
        self.action_space = spaces.Box(
            self.hand.action_low.astype(np.float32), self.hand.action_high.astype(np.float32),
            dtype=np.float32,
        )
        box = lambda *shape: spaces.Box(-np.inf, np.inf, shape, dtype=np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            {
                "robot_link_pos_m": box(n, 3),
                "robot_link_vel_m_s": box(n, 3),
                "tool_pos_m": box(3),
                "tool_vel_m_s": box(3),
                "hand_pos_m": box(3),
                "hand_vel_m_s": box(3),
                "time_fraction": spaces.Box(0.0, 1.0, (1,), dtype=np.float32),
            }
        )
        self._hand_distance = NearestDistance(  # the hand alone as "the human"
            self.model, inner.world.robot_geom_ids, [self.intent.hand_geom],
            np.zeros(self.model.ngeom, dtype=np.int64),
        )
        self._hand_distance_m = APPROACH_DISTANCE_CAP_M
        self._vel6 = np.zeros(6)
        self._onset_speed_m_s: dict[int, float] = {}
        self._n_steps = 0
        self._max_steps = max(1, round(episode_duration_s / self.dt))

    # -- MuJoCo handles as in Gymnasium's MuJoCo envs ----------------------------------------

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model (the robot env's)."""
        return self.robot.env.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (the robot env's)."""
        return self.robot.env.data

    @property
    def dt(self) -> float:
        """Control period (s): the robot env's."""
        return self.robot.env.dt

    # -- Gymnasium API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self.intent.reset()
        base = np.array([self.start_distance_m, 0.0, 0.0])
        # The person stands at the start before the robot side first senses the scene.
        info = self.robot.reset(seed=int(self.np_random.integers(2**31 - 1)),
                                options={"human_base_xy_m": {_AGENT: base[:2]}})
        self.hand.reset(self.data, base_pos_m=base)
        self.scorer.reset()
        self._onset_speed_m_s = {}
        self._n_steps = 0
        self._hand_distance_m = self.hand_robot_distance_m()
        # The keys and types of a step's info: the robot side's reset info, no reward yet.
        terms = dict.fromkeys(self._reward_terms(), 0.0)
        info = self._adversary_info(dict(info), terms, dict.fromkeys(OBJECTIVES, 0.0),
                                    np.zeros(self.action_space.shape), None)
        return self._obs(), info

    def _reward_terms(self) -> tuple[str, ...]:
        """Names of the reward's terms (``info["reward_<term>"]``)."""
        names = (self.objective, "effort", "time")
        return (*names, "approach") if self.approach_shaping_per_m > 0.0 else names

    def _adversary_info(self, info: dict[str, Any], terms: dict[str, float],
                        scores: dict[str, float], applied: np.ndarray,
                        action: np.ndarray | None) -> dict[str, Any]:
        """The robot side's ``info`` as this env reports it, with the reward terms, the
        scores and the hand command (``action`` None: nothing was commanded yet)."""
        if "reward_tracking" in info:  # the robot's own reward, not a term of this one
            info["robot_reward_tracking"] = info.pop("reward_tracking")
        for key, value in _NAN_STANDS_FOR.items():
            if key in info and math.isnan(info[key]):
                info[key] = value
        info.update({f"reward_{k}": float(v) for k, v in terms.items()})
        info.update({f"score_{k}": float(v) for k, v in scores.items()})
        info["hand_speed_m_s"] = float(np.linalg.norm(applied[:3]))
        info["hand_command_clipped"] = bool(
            action is not None and np.any(np.abs(applied - action) > 1e-12))
        return info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = check_action(self, action)
        t_start = float(self.data.time)
        applied = self.hand.apply(self.data, a)
        self.intent.before_step(self.data)
        robot_done, info = self.robot.step()
        self._n_steps += 1
        for event in info.get("contact_events_started", ()):
            self._onset_speed_m_s[int(event["event_id"])] = self.intent.speed_m_s
        hand_touching, _ = self.intent.hand_touches(self.data)
        self.intent.after_step(hand_touching, self.dt)
        truncated = robot_done or self._n_steps >= self._max_steps
        scores = self.scorer.step(info, t_start, last=truncated)
        effort = (float(np.linalg.norm(applied[:3])) / HAND_SPEED_MAX_M_S) ** 2
        if applied.shape[0] == 5:
            effort += (float(np.linalg.norm(applied[3:])) / WALK_SPEED_MAX_M_S) ** 2
        terms = {
            self.objective: scores[self.objective],
            "effort": -EFFORT_COST_PER_S * self.dt * effort,
            "time": -TIME_COST_PER_S * self.dt,
        }
        if self.approach_shaping_per_m > 0.0:
            distance = self.hand_robot_distance_m()
            terms["approach"] = self.approach_shaping_per_m * (
                self._hand_distance_m - self.approach_shaping_discount * distance)
            self._hand_distance_m = distance
        info = self._adversary_info(info, terms, scores, applied, a)
        if truncated:
            summary = dict(info.get("episode_metrics") or self.robot.env.metrics.episode_metrics())
            summary["adversary"] = {
                "objective": self.objective,
                "totals": dict(self.scorer.totals),
                "settled_by_intent": dict(self.scorer.settled_by_intent),
                "events": [
                    {**e, "hand_speed_to_tool_m_s": self._onset_speed_m_s.get(e["event_id"],
                                                                               math.nan)}
                    for e in self.scorer.events
                ],
            }
            info["episode_metrics"] = summary
        return self._obs(), float(sum(terms.values())), False, bool(truncated), info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An RGB image of the scene in ``rgb_array`` mode, else None."""
        return self.robot.env.render()

    def close(self) -> None:
        """Release the renderer."""
        self.robot.env.close()

    def hand_robot_distance_m(self) -> float:
        """Distance from the agent's hand collision geom to the robot's nearest collision
        geom (m, ground truth; 0 in contact), capped at ``APPROACH_DISTANCE_CAP_M``."""
        cap = APPROACH_DISTANCE_CAP_M
        distance = self._hand_distance.compute(self.model, self.data, cap).distance_m
        return min(max(float(distance), 0.0), cap)

    def _obs(self) -> dict[str, np.ndarray]:
        vel = np.empty((len(self._link_ids), 3))
        for k, body in enumerate(self._link_ids):
            mujoco.mj_objectVelocity(
                self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, int(body), self._vel6, 0
            )
            vel[k] = self._vel6[3:]
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY,
                                 self._tool_body, self._vel6, 0)
        handles = self.hand.handles
        return {
            "robot_link_pos_m": self.data.xpos[self._link_ids].astype(np.float32),
            "robot_link_vel_m_s": vel.astype(np.float32),
            "tool_pos_m": self.data.site_xpos[self._tool_site].astype(np.float32),
            "tool_vel_m_s": self._vel6[3:].astype(np.float32),
            "hand_pos_m": handles.segment_pos(self.data, self._hand_seg).astype(np.float32),
            "hand_vel_m_s": handles.segment_vel(self.data, self._hand_seg).astype(np.float32),
            "time_fraction": np.array([min(1.0, self._n_steps / self._max_steps)],
                                      dtype=np.float32),
        }


def _variant_doc(title: str) -> str:
    """``title``, then :class:`HumanAdversaryEnv`'s documentation: ``help()`` shows a
    class's own docstring only, and both registered variants are documented by it."""
    base = inspect.cleandoc(HumanAdversaryEnv.__doc__ or "")
    return f"{title}\n\n{base.partition(chr(10))[2].strip()}\n"


class KR5HumanAdversaryEnv(HumanAdversaryEnv):
    __doc__ = _variant_doc("KR5HumanAdversary-v1: a human red-teaming the KUKA KR5 (default: "
                           "the paper's supervisor).")

    def __init__(
        self,
        objective: str = "missed_detection",
        robot: str = "paper_supervisor",
        move_base: bool = False,
        force_budget_n: float = FORCE_BUDGET_N,
        start_distance_m: float | None = None,
        episode_duration_s: float = 10.0,
        render_mode: str | None = None,
        approach_shaping_per_m: float = 0.0,
        approach_shaping_discount: float = 1.0,
        controller: ControllerFactory | None = None,
    ) -> None:
        super().__init__(KR5, objective, robot, move_base, force_budget_n, start_distance_m,
                         episode_duration_s, render_mode=render_mode,
                         approach_shaping_per_m=approach_shaping_per_m,
                         approach_shaping_discount=approach_shaping_discount,
                         controller=controller)


class LWR4HumanAdversaryEnv(HumanAdversaryEnv):
    __doc__ = _variant_doc("LWR4HumanAdversary-v1: a human red-teaming the KUKA LWR4 "
                           "(default: the energy QP).")

    def __init__(
        self,
        objective: str = "impact_energy",
        robot: str = "energy_qp",
        move_base: bool = False,
        force_budget_n: float = FORCE_BUDGET_N,
        start_distance_m: float | None = None,
        episode_duration_s: float = 10.0,
        distance_sensing: str = "depth",
        render_mode: str | None = None,
        approach_shaping_per_m: float = 0.0,
        approach_shaping_discount: float = 1.0,
        controller: ControllerFactory | None = None,
    ) -> None:
        super().__init__(LWR4, objective, robot, move_base, force_budget_n, start_distance_m,
                         episode_duration_s, distance_sensing, render_mode,
                         approach_shaping_per_m, approach_shaping_discount, controller)
