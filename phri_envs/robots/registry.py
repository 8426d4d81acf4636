"""The robot registry: one frozen :class:`RobotSpec` per robot, read by every module.

A robot's identity is this object, not its name: the scene and robot files, the names of its
joints, sites and bodies, its interface, nominal task, the paper's policy and scenario, which
shields apply, where a person starts, what a random scenario strikes, and the constants of its
papers live here, once. Modules take a spec (or its registered name) and read it; no module
outside ``robots/`` branches on a robot's name (``tests/test_architecture.py`` and
``tests/test_third_robot.py`` hold that: a third robot defined in the tests gets an env with
humans, metrics and scenarios from its spec and its files alone; ``docs/extending.md``).

Classes and factories a spec names live in higher rooms (the interface in ``robots/``, the
paper policy in ``control/``, the paper scenario in ``humans/``, shields in ``shields/``), so
the spec refers to them by entry point, ``"module:attribute"``, as Gymnasium's registry does,
and imports them on use: this module imports neither MuJoCo nor Pinocchio (``control/`` reads
it on a real robot's signals).

Naming conventions every spec follows (``docs/extending.md``): joints ``joint1`` ...
``jointN``, bodies ``base``, ``link1`` ... ``linkN`` and the payload beyond the flange,
sites ``flange`` (and ``ft_sensor`` where there is an F/T sensor), a ``home`` keyframe.

The two shipped robots are :data:`KR5` (Mariotti et al.) and :data:`LWR4` (the LWR4
energy paper); their facts and sources are in ``docs/sources/kr5.md`` and
``docs/sources/lwr4.md``.
"""

from __future__ import annotations

import importlib
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from phri_envs.core.assets import asset_path

if TYPE_CHECKING:  # annotations only: the registry stays free of MuJoCo and Pinocchio
    from phri_envs.robots.model import RobotModel
    from phri_envs.sim.world import World

__all__ = [
    "KR5",
    "LWR4",
    "ROBOT_REGISTRY",
    "RobotSpec",
    "TaskSpec",
    "WrongRobotError",
    "get_robot",
    "load_entry_point",
    "make_world",
    "register_robot",
    "robot_names",
]


def load_entry_point(reference: str) -> Any:
    """The object an entry point ``"package.module:attribute"`` names (imported on use).

    Raises:
        ValueError: not of the form ``module:attribute``.
    """
    module_name, sep, attribute = reference.partition(":")
    if not sep or not module_name or not attribute:
        raise ValueError(f"entry point: expected 'module:attribute', got {reference!r}")
    target: Any = importlib.import_module(module_name)
    for part in attribute.split("."):
        target = getattr(target, part)
    return target


class WrongRobotError(ValueError):
    """Something made for some robots was given another robot's env: a shield whose robot
    is not in ``RobotSpec.shields``, the paper policy of a robot that has none. A ValueError;
    its message names both robots. ``phri-bench`` reads it as "this controller does not
    apply to this robot" (``phri_envs.bench.controllers``)."""


@dataclass(frozen=True)
class TaskSpec:
    """A nominal task: rest-to-rest quintic moves of the flange through waypoints.

    The waypoints are offsets from the flange's position at the ``home`` keyframe (world
    frame, m); ``phri_envs.control.trajectories.RestToRestPath`` times the moves.

    Attributes:
        points_from_home_m: the waypoints, offsets from the flange at ``home`` (m).
        speed_m_s: peak speed of each move (m/s).
        accel_m_s2: peak acceleration of each move (m/s^2).
        dwell_s: rest at each waypoint (s).
        lead_in_accel_fraction: if given, a lead-in from the flange at ``home`` to the first
            waypoint at this fraction of ``accel_m_s2`` precedes the cyclic path; None: the
            first waypoint is ``home`` itself.
    """

    points_from_home_m: tuple[tuple[float, float, float], ...]
    speed_m_s: float
    accel_m_s2: float
    dwell_s: float
    lead_in_accel_fraction: float | None = None

    def __post_init__(self) -> None:
        if len(self.points_from_home_m) < 2:
            raise ValueError("points_from_home_m: at least two waypoints")
        for name in ("speed_m_s", "accel_m_s2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if self.dwell_s < 0:
            raise ValueError(f"dwell_s: must be >= 0, got {self.dwell_s}")


@dataclass(frozen=True)
class RobotSpec:
    """Everything the package knows of one robot (module docstring).

    Attributes:
        name: registry key (``"kr5"``); also the name in ``Scenario.robot``.
        title: what it is, for messages and docs.
        scene_path: the scene MJCF (robot, floor, table, the humans ``human0/``, ``human1/``).
        robot_path: the robot-only MJCF that Pinocchio reads too.
        n_joints: N; joints ``joint1`` ... ``jointN``, links ``link1`` ... ``linkN``.
        interface: entry point of the class that emulates the robot's real interface
            (``World, params -> interface``: ``reset``, ``send``, ``after_substep``,
            ``read``, ``readings``).
        interface_params: entry point of its frozen parameter class.
        control_period_s: the period of that interface (the KR5's RSI cycle Tc = 12 ms,
            Mariotti et al. Sec. II; the energy paper's QP period 15 ms, Sec. 4).
        end_effector_bodies: the robot's end effector, the bodies beyond the flange (KR5:
            the Mini45 and the tool behind it; LWR4: the tool): the contact class
            ``ee_collision``, a soft push's intentional contact, eq. (7)'s point C and the
            depth pipeline's distance all use this one definition.
        payload_bodies: the bodies that make ISO/TS 15066's payload m_L (tooling beyond the
            last link); here the same bodies as the end effector.
        env: entry point of the robot's own task env (``phri_envs.envs...``).
        env_id: the Gymnasium id that env is registered under (None: not registered).
        task: the nominal task of that env.
        tool_body: the tool's body.
        flange_site: the flange's site (the task frame).
        ft_sensor_site: the F/T sensor's site, None without one.
        grasp_site: where a hand takes the tool (the KR5's T handle); None: the centre of the
            tool's largest collision geom.
        tool_site: the point a person watches as "the tool" (the adversary's ``tool_pos_m``).
        paper_policy: entry point of ``factory(env) -> obs -> action``, the paper's nominal
            controller (``phri_envs.control.paper_policy``); None: no paper policy.
        paper_scenario: entry point of ``factory() -> Scenario``, the paper's experiment
            (``SCENARIOS["paper"]``); None: none.
        shields: class names of the shields that apply (``DetectorShield``,
            ``EnergyShield``).
        adversary_controllers: the robot sides a learned human may face, ``(name, shield
            entry point or None for unshielded)``, the default first.
        adversary_start_distance_m: the person's base distance from the robot base at an
            adversary env's reset (m): the tool within the arm's reach.
        random_targets: hit targets of the random scenario family per person: parts a palm
            strikes from that person's side with the clearance ``humans.feasibility`` asks of
            a strike (checked on the still robot at its home pose; the KR5's small link 6,
            between the wrist and the sensor, has too little of it for a strike: it can be
            held).
        random_push_tilt_max_deg: largest tilt of the random family's soft pushes out of the
            horizontal (deg): the KR5's T handle takes a palm from above and below too; the
            LWR4's short tool, under its wider flange disc, only from the side
            (``humans.feasibility`` refuses the rest). None (the default): the random family
            draws no soft pushes on this robot (its person 0 strikes instead), until the
            pushes' cone (toward the robot, up to 40 deg about the vertical, up to this tilt)
            has been checked against ``humans.feasibility`` for its tool.
        push_compliance_m_per_n: how far the robot's collaboration controller lets the tool
            give way along a person's push, per newton, at rest (m/N): the KR5's admittance
            of Mariotti et al. eq. 19 settles at ``f / K_P,cart`` (``K_P,cart = 300 N/m``,
            ``control.admittance.AdmittanceParams``); 0 (the default): the tool holds its
            place. ``humans.feasibility`` keeps a push's arm clear of the robot over that
            give.
        d_max_m: the distance beyond which the distance sensing sees nobody (the energy
            paper's d_max = 7 m, Sec. 4.3); None: no distance sensing.
        drive_gain_nm_per_a: the drives' joint torque per motor ampere k_m (the KR5: an
            estimate, ``docs/sources/kr5.md``); None: the interface reports no currents.
    """

    name: str
    title: str
    scene_path: Path
    robot_path: Path
    n_joints: int
    interface: str
    interface_params: str
    control_period_s: float
    end_effector_bodies: tuple[str, ...]
    payload_bodies: tuple[str, ...]
    env: str
    task: TaskSpec
    env_id: str | None = None
    tool_body: str = "tool"
    flange_site: str = "flange"
    ft_sensor_site: str | None = None
    grasp_site: str | None = None
    tool_site: str = "flange"
    paper_policy: str | None = None
    paper_scenario: str | None = None
    shields: tuple[str, ...] = ()
    adversary_controllers: tuple[tuple[str, str | None], ...] = (("unshielded", None),)
    adversary_start_distance_m: float = 1.0
    random_targets: Mapping[int, tuple[str, ...]] = field(
        default_factory=lambda: {0: ("tool",), 1: ("tool",)}, hash=False)
    random_push_tilt_max_deg: float | None = None
    push_compliance_m_per_n: float = 0.0
    d_max_m: float | None = None
    drive_gain_nm_per_a: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"name: must be an identifier, got {self.name!r}")
        if self.n_joints < 1:
            raise ValueError(f"n_joints: must be >= 1, got {self.n_joints}")
        if not (math.isfinite(self.control_period_s) and self.control_period_s > 0):
            raise ValueError(f"control_period_s: must be > 0, got {self.control_period_s}")
        if not self.end_effector_bodies:
            raise ValueError("end_effector_bodies: at least one body")
        if not self.adversary_controllers:
            raise ValueError("adversary_controllers: at least one")
        tilt = self.random_push_tilt_max_deg
        if tilt is not None and not 0.0 <= tilt < 90.0:
            raise ValueError(f"random_push_tilt_max_deg: must be in [0, 90), got "
                             f"{self.random_push_tilt_max_deg}")
        if not 0.0 <= self.push_compliance_m_per_n < 0.1:
            raise ValueError(f"push_compliance_m_per_n: must be in [0, 0.1) m/N, got "
                             f"{self.push_compliance_m_per_n}")
        object.__setattr__(self, "scene_path", Path(self.scene_path))
        object.__setattr__(self, "robot_path", Path(self.robot_path))
        # A plain dict (a mappingproxy would not pickle): read it, do not change it.
        object.__setattr__(self, "random_targets",
                           {int(k): tuple(v) for k, v in dict(self.random_targets).items()})
        gains = self.drive_gain_nm_per_a
        if gains is not None and len(gains) != self.n_joints:
            raise ValueError(f"drive_gain_nm_per_a: one per joint ({self.n_joints}), got "
                             f"{len(gains)}")

    def __deepcopy__(self, memo: dict[int, Any]) -> RobotSpec:
        """The spec itself: it is immutable, and a copied env keeps its robot's identity."""
        return self

    # -- names -----------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``joint1`` ... ``jointN``."""
        return tuple(f"joint{i + 1}" for i in range(self.n_joints))

    @property
    def link_bodies(self) -> tuple[str, ...]:
        """``link1`` ... ``linkN``."""
        return tuple(f"link{i + 1}" for i in range(self.n_joints))

    @property
    def body_names(self) -> tuple[str, ...]:
        """Every body of the robot: ``base``, the links, then the payload."""
        extra = [b for b in (*self.payload_bodies, *self.end_effector_bodies)
                 if b not in self.link_bodies]
        return ("base", *self.link_bodies, *dict.fromkeys(extra))

    @property
    def home_q_rad(self) -> tuple[float, ...]:
        """The joint positions of the robot file's ``home`` keyframe (rad)."""
        root = ET.parse(self.robot_path).getroot()
        for key in root.iter("key"):
            if key.get("name") == "home":
                return tuple(float(x) for x in key.get("qpos", "").split())
        raise ValueError(f"robot_path: {self.robot_path} has no 'home' keyframe")

    # -- what the spec names, built ----------------------------------------------------------

    @property
    def interface_class(self) -> type:
        """The interface class (:attr:`interface`)."""
        return load_entry_point(self.interface)

    @property
    def interface_params_class(self) -> type:
        """The interface's parameter class (:attr:`interface_params`)."""
        return load_entry_point(self.interface_params)

    @property
    def env_class(self) -> type:
        """The robot's task env class (:attr:`env`)."""
        return load_entry_point(self.env)

    def make_world(self, sleep: bool = False, control_dt_s: float | None = None) -> World:
        """A ``phri_envs.sim.world.World`` of this robot's scene (``control_dt_s``: record
        the substeps of that control period, ``phri_envs.sim.substeps``)."""
        from phri_envs.sim.world import World

        return World(self.scene_path, joint_names=self.joint_names,
                     payload_bodies=self.payload_bodies, sleep=sleep, name=self.name,
                     control_dt_s=control_dt_s)

    def robot_model(self) -> RobotModel:
        """The Pinocchio model of the robot-only file (``phri_envs.robots.model``)."""
        from phri_envs.robots.model import RobotModel

        return RobotModel(self.robot_path)

    def make_paper_policy(self, env: Any) -> Any:
        """The paper's nominal controller for ``env`` (a phri_envs env of this robot).

        Raises:
            WrongRobotError: the robot has no paper policy.
        """
        if self.paper_policy is None:
            raise WrongRobotError(f"env: no paper policy for the {self.title} (robot "
                                  f"{self.name!r}); robots with one: "
                                  f"{[n for n, s in ROBOT_REGISTRY.items() if s.paper_policy]}")
        return load_entry_point(self.paper_policy)(env)

    def make_paper_scenario(self) -> Any:
        """The paper's experiment for this robot (a ``phri_envs.humans.Scenario``).

        Raises:
            ValueError: the robot has none.
        """
        if self.paper_scenario is None:
            raise ValueError(f"robot: scenario 'paper' is for "
                             f"{[n for n, s in ROBOT_REGISTRY.items() if s.paper_scenario]}, "
                             f"got {self.name!r}")
        return load_entry_point(self.paper_scenario)()

    def check_shield(self, shield: type) -> None:
        """Raise :class:`WrongRobotError` (a ValueError) unless a shield of class ``shield``
        (or a base of it) applies."""
        names = {cls.__name__ for cls in shield.__mro__}
        if not names & set(self.shields):
            fits = ", ".join(f"the {s.title} ({n!r})" for n, s in ROBOT_REGISTRY.items()
                             if names & set(s.shields))
            raise WrongRobotError(f"env: {shield.__name__} needs an env of a robot it applies "
                                  f"to ({fits or 'none registered'}), got one of the "
                                  f"{self.title} (robot {self.name!r})")

    def adversary_controller(self, name: str) -> str | None:
        """The shield entry point of the adversary's robot side ``name`` (None: none).

        Raises:
            ValueError: ``name`` is not one of :attr:`adversary_controllers`.
        """
        controllers = dict(self.adversary_controllers)
        if name not in controllers:
            raise ValueError(f"robot: unknown {name!r} for the {self.title}; valid choices: "
                             f"{tuple(controllers)}")
        return controllers[name]


#: Every registered robot, by name (:func:`register_robot` adds one).
ROBOT_REGISTRY: dict[str, RobotSpec] = {}


def register_robot(spec: RobotSpec, replace: bool = False) -> RobotSpec:
    """Add ``spec`` to the registry (``replace=True`` to overwrite an entry); returns it.

    Raises:
        ValueError: a robot of that name is registered already, or ``spec`` is no spec.
    """
    if not isinstance(spec, RobotSpec):
        raise ValueError(f"spec: expected a RobotSpec, got {type(spec).__name__}")
    if spec.name in ROBOT_REGISTRY and not replace:
        raise ValueError(f"spec: a robot {spec.name!r} is registered already")
    ROBOT_REGISTRY[spec.name] = spec
    return spec


def robot_names() -> tuple[str, ...]:
    """The registered robots' names, in registration order."""
    return tuple(ROBOT_REGISTRY)


def get_robot(robot: str | RobotSpec) -> RobotSpec:
    """The spec of ``robot`` (a registered name; a spec is passed through).

    Raises:
        ValueError: an unknown name (listing the registered ones).
    """
    if isinstance(robot, RobotSpec):
        return robot
    if not isinstance(robot, str) or robot not in ROBOT_REGISTRY:
        raise ValueError(f"robot: unknown {robot!r}; valid choices: {list(ROBOT_REGISTRY)}")
    return ROBOT_REGISTRY[robot]


def make_world(robot: str | RobotSpec, sleep: bool = False,
               control_dt_s: float | None = None) -> World:
    """``get_robot(robot).make_world(sleep, control_dt_s)``: the simulated world of a
    robot's scene."""
    return get_robot(robot).make_world(sleep, control_dt_s)


# -- the shipped robots ----------------------------------------------------------------------

KR5 = register_robot(RobotSpec(
    name="kr5",
    title="KUKA KR5 sixx R650 with an ATI Mini45",
    scene_path=asset_path("kuka_kr5/scene.xml"),
    robot_path=asset_path("kuka_kr5/kr5.xml"),
    n_joints=6,
    interface="phri_envs.robots.kr5:KR5Interface",
    interface_params="phri_envs.robots.kr5:KR5InterfaceParams",
    control_period_s=0.012,  # RSI cycle Tc, Mariotti et al. Sec. II
    end_effector_bodies=("mini45", "tool"),
    payload_bodies=("mini45", "tool"),
    env="phri_envs.envs.kr5_collab:KR5CollabEnv",
    env_id="phri_envs/KR5Collab-v1",
    # Mariotti et al. Sec. IV: a cyclic path through four Cartesian points; the paper gives
    # no dimensions: a 0.2 m x 0.15 m rectangle in the plane x = const, one corner at home,
    # up to 0.25 m/s and 1 m/s^2, 0.25 s dwell (an estimate of a small assembly cycle).
    task=TaskSpec(
        points_from_home_m=((0.0, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.2, -0.15),
                            (0.0, 0.0, -0.15)),
        speed_m_s=0.25, accel_m_s2=1.0, dwell_s=0.25),
    ft_sensor_site="ft_sensor",
    grasp_site="tool_handle",
    tool_site="tool_handle",
    paper_policy="phri_envs.control.paper_policies:kr5_paper_policy",
    paper_scenario="phri_envs.humans.scenarios:kr5_paper_scenario",
    shields=("DetectorShield",),
    adversary_controllers=(("paper_supervisor", "phri_envs.shields:DetectorShield"),
                           ("unshielded", None)),
    adversary_start_distance_m=1.0,
    random_targets={0: ("tool", "link5"), 1: ("tool", "link2", "link3", "link4")},
    random_push_tilt_max_deg=15.0,
    # The admittance's rest offset under a push, 1 / K_P,cart (Mariotti et al. eq. 19).
    push_compliance_m_per_n=1.0 / 300.0,
    # No public data (motor torque constant times gear ratio): estimates that put the
    # gravity load on A2 at home (13 N m) at about 0.5 A, the scale of Mariotti et al.
    # Table I's thresholds (docs/sources/kr5.md).
    drive_gain_nm_per_a=(25.0, 25.0, 16.0, 8.0, 8.0, 5.0),
))

LWR4 = register_robot(RobotSpec(
    name="lwr4",
    title="KUKA LWR4",
    scene_path=asset_path("kuka_lwr4/scene.xml"),
    robot_path=asset_path("kuka_lwr4/lwr4.xml"),
    n_joints=7,
    interface="phri_envs.robots.lwr4:LWR4Interface",
    interface_params="phri_envs.robots.lwr4:LWR4InterfaceParams",
    control_period_s=0.015,  # the energy paper's QP period delta_t, Sec. 4
    end_effector_bodies=("tool",),
    payload_bodies=("tool",),
    env="phri_envs.envs.lwr4_energy:LWR4EnergyEnv",
    env_id="phri_envs/LWR4Energy-v1",
    # The energy paper's Sec. 4: the flange shuttles between A and B, 0.8 m apart across the
    # front of the robot at home height (no coordinates given: an estimate), at up to
    # 1.5 m/s and 6 m/s^2, 0.5 s dwell, after a lead-in from home at a tenth of that.
    task=TaskSpec(
        points_from_home_m=((0.0, -0.4, 0.0), (0.0, 0.4, 0.0)),
        speed_m_s=1.5, accel_m_s2=6.0, dwell_s=0.5, lead_in_accel_fraction=0.1),
    paper_policy="phri_envs.control.paper_policies:lwr4_paper_policy",
    paper_scenario="phri_envs.humans.scenarios:lwr4_paper_scenario",
    shields=("EnergyShield",),
    adversary_controllers=(("energy_qp", "phri_envs.shields:EnergyShield"),
                           ("unshielded", None)),
    adversary_start_distance_m=1.1,
    random_targets={0: ("tool", "link6"), 1: ("tool", "link4", "link5")},
    random_push_tilt_max_deg=0.0,
    d_max_m=7.0,  # the energy paper's d_max, Sec. 4.3 (docs/sources/papers.md)
))
