"""Controllers as plug-ins of ``phri-bench``: what a suite runs on the env it made.

A *controller* is everything between the scenario and the robot: a policy, a shield around
it, a detector inside the shield. Each suite makes the base env of every episode (its robot,
scenario, faults and seed chosen by the suite) and hands it to each listed controller's
factory, so every controller meets the same scenarios and seeds, and is scored by the suite
from the same ground truth.

The protocol (:class:`ControllerFactory`)::

    def factory(env: gym.Env) -> tuple[gym.Env, Policy]: ...

- ``env``: the base env the suite made (a phri_envs robot env, perhaps inside the suite's
  own wrappers: a ``TimeLimit``, a ``FaultInjection``); the factory reads what it needs
  from it (``env.unwrapped.robot_spec``, ``env.unwrapped.dt``, the spaces) and must not reset
  it: the suite resets it with its seed.
- returns ``(stepped, policy)``: the env the suite steps, ``env`` itself or a wrapper built
  on it (a shield; its ``unwrapped`` must be ``env.unwrapped``: a new env would not play the
  suite's scenario), and the policy ``obs -> action`` that drives it. A policy with a
  ``reset()`` method has it called after every ``env.reset``. The suites make a fresh env
  and call the factory once per episode.
- a controller reads only what the observation gives (no ground truth: the house rule for
  every detector and controller); the suites score it from the base env's ground-truth
  ``info`` keys, which no controller can change, and from what it reports in ``info``:
  ``detection`` (each step: the contact class it detected, one of
  ``phri_envs.metrics.detection_scoring.CLASSES``, or ``"none"``; missing means "none"),
  ``supervisor_mode`` (a mode of ``control.supervisor.STOP_MODES`` while a detection holds
  the robot: the red-team scoring then does not blame the robot), ``shield_qp_status``
  (anything but ``"optimal"`` counts as a braking step).

Optional attributes of the factory:

- ``robots``: the registered robot names it applies to (``("kr5",)``). Without it, the
  factory is tried on each robot's env (:func:`check_controllers`): one that raises
  :class:`~phri_envs.robots.registry.WrongRobotError` (what ``DetectorShield``,
  ``EnergyShield`` and ``paper_policy`` raise on a robot they do not fit; raise it in your
  own factory too) does not apply to that robot, and the suites skip it there, saying so;
  any other exception is a failure of the controller.
- ``detects_collisions``: True when it reports collision detections in ``info["detection"]``
  (as ``DetectorShield``'s class attribute); the red-team search's detection objectives need
  it.

Built in (:data:`BUILTIN_CONTROLLERS`): ``paper``, the papers' full systems (each robot's
paper shield, the first of its ``RobotSpec.adversary_controllers``, around its
``paper_policy``: ``DetectorShield`` on the KR5, ``EnergyShield`` on the LWR4). Every run
has ``paper`` first; on the command line others are ``--controller NAME=module:factory``
(:func:`parse_controller`), a built-in by its name.

For suites (``phri_envs.bench.suite``): ``options.controllers_for(robot)`` lists the
controllers to run on a robot, :func:`run_episode` plays one episode of one controller,
:func:`run_jobs` maps a suite's episode function over its jobs like
``phri_envs.bench.parallel.parallel_map``, and a plug-in's failure drops that controller's
results (not the suite's) and is reported (:func:`collect_failures`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import inspect
import re
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from phri_envs.robots.registry import (
    RobotSpec,
    WrongRobotError,
    get_robot,
    load_entry_point,
    robot_names,
)

if TYPE_CHECKING:  # annotations only: gymnasium is imported where an env is made
    import gymnasium as gym

__all__ = [
    "BUILTIN_CONTROLLERS",
    "PAPER",
    "Controller",
    "ControllerError",
    "ControllerFactory",
    "ControllerFailure",
    "EpisodeRun",
    "JobResults",
    "Policy",
    "check_controllers",
    "collect_failures",
    "paper",
    "parse_controller",
    "report_failure",
    "resolve_controllers",
    "run_episode",
    "run_jobs",
]

Observation = dict[str, NDArray[Any]]
#: A policy: ``obs -> action`` (optionally with ``reset()``).
Policy = Callable[[Observation], NDArray[Any]]
#: How a controller's name may be spelt (it becomes a column, a JSON key, a file name part).
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,39}")


@runtime_checkable
class ControllerFactory(Protocol):
    """``factory(env) -> (stepped env, policy)`` (module docstring); optional attributes
    ``robots: tuple[str, ...]`` and ``detects_collisions: bool``."""

    def __call__(self, env: gym.Env) -> tuple[gym.Env, Policy]: ...


class ControllerError(ValueError):
    """A controller could not be loaded, built or run: ``controller`` names it, the message
    says what was wrong (one line)."""

    def __init__(self, controller: str, message: str) -> None:
        super().__init__(f"controller {controller!r}: {message}")
        self.controller = controller
        self.reason = message


@dataclass(frozen=True)
class ControllerFailure:
    """A controller that failed: its name, where (a suite, or "" for the checks before the
    run), the one-line message and the traceback (for the summary, not the terminal)."""

    controller: str
    message: str
    suite: str = ""
    traceback: str = ""

    def line(self) -> str:
        """``--controller NAME: [suite SUITE: ]message``: the command line's one line."""
        where = f"suite {self.suite}: " if self.suite else ""
        return f"--controller {self.controller}: {where}{self.message}"


def paper(env: gym.Env) -> tuple[gym.Env, Policy]:
    """The papers' full systems: the robot's paper shield around ``env``, driven by its
    paper policy (``phri_envs.control.paper_policy``). The shield is the first robot side of
    ``RobotSpec.adversary_controllers`` (the KR5: ``DetectorShield``, Mariotti et al.'s
    supervisor; the LWR4: ``EnergyShield``, the energy paper's constraints, with its default
    ``EnergyQPParams``: on every segment); a robot whose first side is unshielded gets the
    policy alone.

    Raises:
        WrongRobotError: the robot has no paper policy.
    """
    from phri_envs.control.paper_policies import paper_policy

    shield = robot_spec(env).adversary_controllers[0][1]
    stepped = load_entry_point(shield)(env) if shield is not None else env
    return stepped, paper_policy(stepped)


def robot_spec(env: gym.Env) -> RobotSpec:
    """The robot spec of a phri_envs env (wrapped or not).

    Raises:
        ValueError: not a phri_envs robot env.
    """
    spec = getattr(env.unwrapped, "robot_spec", None)
    if not isinstance(spec, RobotSpec):
        raise ValueError(f"env: a phri_envs robot env is needed, got "
                         f"{type(env.unwrapped).__name__}")
    return spec


def _entry_point_of(factory: Any) -> str | None:
    """``module:qualname`` of an importable function or class, else None."""
    module, qualname = getattr(factory, "__module__", None), getattr(factory, "__qualname__", "")
    if not module or not qualname or "<" in qualname:
        return None
    return f"{module}:{qualname}"


@dataclass(frozen=True)
class Controller:
    """One controller of a run: a name and its factory.

    Args:
        name: its name in tables, columns and JSON keys (letters, digits, ``_``, ``-``;
            starting with a letter; at most 40 characters).
        factory: ``"module:attribute"`` (imported on use, in whichever process runs the
            episode: the module must be importable there, e.g. on ``PYTHONPATH``), or the
            factory itself (a callable; with more than one worker it must pickle: a
            module-level function or class of an importable module).
        robots: the robot names it applies to (``()``: none of those checked); None: the
            factory's ``robots`` attribute, else every robot (then :func:`check_controllers`
            finds them by trying).
        builtin: the papers' own system (``paper``, and the suites' variants of it): its
            failures are a suite's failures, and it is not probed before the run.

    Raises:
        ValueError: a bad name, factory or robot name, naming the argument.
    """

    name: str
    factory: str | ControllerFactory
    robots: tuple[str, ...] | None = None
    builtin: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            raise ValueError(f"name: {self.name!r} is not a controller name (letters, digits, "
                             "'_' and '-', starting with a letter, at most 40 characters)")
        if isinstance(self.factory, str):
            module, sep, attribute = self.factory.partition(":")
            if not (sep and module and attribute):
                raise ValueError(f"factory: expected 'module:factory', got {self.factory!r}")
        elif not callable(self.factory):
            raise ValueError(f"factory: expected 'module:factory' or a callable, got "
                             f"{type(self.factory).__name__}")
        if self.robots is not None:
            robots = (self.robots,) if isinstance(self.robots, str) else tuple(self.robots)
            _check_robot_names(robots, "robots", allow_empty=True)
            object.__setattr__(self, "robots", robots)

    @property
    def entry_point(self) -> str | None:
        """``module:attribute`` of the factory (None for a callable that has none)."""
        return self.factory if isinstance(self.factory, str) else _entry_point_of(self.factory)

    def load(self) -> ControllerFactory:
        """The factory (imported for an entry point).

        Raises:
            ControllerError: it does not import, or is not callable.
        """
        if not isinstance(self.factory, str):
            return self.factory
        module = self.factory.partition(":")[0]
        try:
            factory = load_entry_point(self.factory)
        except ModuleNotFoundError as error:
            hint = (" (is its folder on PYTHONPATH?)" if error.name and
                    module.startswith(error.name) else "")
            raise ControllerError(self.name, f"cannot import {self.factory!r}: "
                                  f"{_one_line(error, False)}{hint}") from None
        except AttributeError as error:
            raise ControllerError(self.name, f"cannot import {self.factory!r}: "
                                  f"{_one_line(error, False)}") from None
        except Exception as error:  # the module itself raised on import
            raise ControllerError(self.name, f"cannot import {self.factory!r}: the module "
                                  f"raised {_one_line(error)}") from None
        if not callable(factory):
            raise ControllerError(self.name, f"{self.factory!r} is a "
                                  f"{type(factory).__name__}, not a factory (a callable "
                                  "env -> (env, policy))")
        return factory

    def declared_robots(self) -> tuple[str, ...] | None:
        """The robots it declares (``robots`` here, else the factory's ``robots``
        attribute), or None.

        Raises:
            ControllerError: the factory does not load, or declares unknown robots.
        """
        if self.robots is not None:
            return self.robots
        declared = getattr(self.load(), "robots", None)
        if declared is None:
            return None
        robots = (declared,) if isinstance(declared, str) else tuple(declared)
        try:
            _check_robot_names(robots, "robots")
        except ValueError as error:
            raise ControllerError(self.name, f"the factory's {error}") from None
        return robots

    def applies_to(self, robot: str) -> bool:
        """Whether it is run on ``robot`` (declared or found robots; None: every robot)."""
        declared = self.robots if self.robots is not None else getattr(
            self.load(), "robots", None)
        if declared is None:
            return True
        return robot in ((declared,) if isinstance(declared, str) else tuple(declared))

    @property
    def detects_collisions(self) -> bool:
        """The factory's ``detects_collisions`` attribute (False without one; ``paper``'s
        depends on the robot: its shield's)."""
        return bool(getattr(self.load(), "detects_collisions", False))

    def build(self, env: gym.Env) -> tuple[gym.Env, Policy]:
        """``factory(env)``, checked (module docstring).

        Raises:
            WrongRobotError: the factory does not apply to ``env``'s robot (passed through).
            ControllerError: it raised anything else, or returned something else than an env
                built on ``env`` and a callable.
        """
        import gymnasium as gym

        factory = self.load()
        try:
            built = factory(env)
        except WrongRobotError:
            raise
        except Exception as error:
            if self.builtin:
                raise
            raise ControllerError(self.name, f"the factory raised {_one_line(error)}"
                                  ) from error
        if not (isinstance(built, tuple) and len(built) == 2):
            got = (f"a tuple of {len(built)}" if isinstance(built, tuple)
                   else type(built).__name__)
            raise ControllerError(self.name, f"the factory returned {got}, expected "
                                  "(env, policy)")
        stepped, policy = built
        if not isinstance(stepped, gym.Env):
            raise ControllerError(self.name, f"the factory returned ({type(stepped).__name__}, "
                                  "...), expected a gymnasium.Env first: the env to step")
        if stepped.unwrapped is not env.unwrapped:
            raise ControllerError(self.name, "the factory returned an env that is not built "
                                  "on the one it was given (its unwrapped differs): wrap the "
                                  "given env, do not make another")
        if not callable(policy):
            raise ControllerError(self.name, f"the factory returned (env, "
                                  f"{type(policy).__name__}), expected a callable policy "
                                  "obs -> action second")
        return stepped, policy

    def __call__(self, env: gym.Env) -> tuple[gym.Env, Policy]:
        """:meth:`build`: a controller is a :class:`ControllerFactory` itself (what the
        adversary envs' ``controller`` argument takes)."""
        return self.build(env)

    def describe(self) -> dict[str, Any]:
        """Plain data for a result file: name, factory (entry point), robots."""
        return {"name": self.name, "factory": self.entry_point or repr(self.factory),
                "robots": list(self.robots) if self.robots is not None else None}


def _check_robot_names(robots: tuple[str, ...], argument: str, allow_empty: bool = False
                       ) -> None:
    unknown = [r for r in robots if not isinstance(r, str) or r not in robot_names()]
    if unknown or not (robots or allow_empty):
        raise ValueError(f"{argument}: unknown {unknown or 'empty'}; valid robots: "
                         f"{list(robot_names())}")


#: The papers' full systems (:func:`paper`).
PAPER = Controller("paper", "phri_envs.bench.controllers:paper", builtin=True)
#: Controllers known by name, ``paper`` first. A new built-in is one line here (its
#: factory's module imported only when it runs), without ``builtin=True`` (that is for
#: ``paper``, whose failure is the suite's): e.g. ``"learned": Controller("learned",
#: "phri_envs.shields.learned_detector:learned_controller", robots=("kr5",))``.
BUILTIN_CONTROLLERS: dict[str, Controller] = {
    "paper": PAPER,
    "learned": Controller("learned", "phri_envs.shields.learned_detector:learned_controller",
                          robots=("kr5",)),
}


def parse_controller(text: str, argument: str = "--controller") -> Controller:
    """``NAME=module:factory``, or the name of a built-in.

    Raises:
        ValueError: malformed (no ``=``, no ``:``, a bad name, a name that shadows a
            built-in), naming ``argument`` and what is allowed.
    """
    name, sep, target = str(text).partition("=")
    name, target = name.strip(), target.strip()
    builtins = ", ".join(BUILTIN_CONTROLLERS)
    if not sep:
        if name in BUILTIN_CONTROLLERS:
            return BUILTIN_CONTROLLERS[name]
        raise ValueError(f"{argument}: {text!r} is neither a built-in controller ({builtins}) "
                         "nor NAME=module:factory")
    if name in BUILTIN_CONTROLLERS:
        raise ValueError(f"{argument}: {name!r} is a built-in controller; name yours "
                         f"otherwise (built-ins: {builtins})")
    if not NAME_PATTERN.fullmatch(name):
        raise ValueError(f"{argument}: {name!r} in {text!r} is not a controller name "
                         "(letters, digits, '_' and '-', starting with a letter, at most 40 "
                         "characters)")
    module, colon, attribute = target.partition(":")
    if not (colon and module and attribute):
        raise ValueError(f"{argument}: {text!r}: expected NAME=module:factory (a module on "
                         "PYTHONPATH and a factory in it), got no 'module:factory' after "
                         "'='")
    return Controller(name, target)


def resolve_controllers(items: Iterable[str | Controller] | Mapping[str, Any] | None = None,
                        argument: str = "controllers") -> tuple[Controller, ...]:
    """The controllers of a run: ``paper`` first, then ``items`` in their order.

    ``items``: strings for :func:`parse_controller`, :class:`Controller` objects, or a
    mapping ``{name: factory}`` (an entry point string or a callable).

    Raises:
        ValueError: a malformed item, a duplicate name, or a name that shadows a built-in,
            naming ``argument``.
    """
    out: dict[str, Controller] = {"paper": PAPER}
    if items is None:
        return (PAPER,)
    if isinstance(items, Mapping):
        pairs: list[Any] = []
        for name, factory in items.items():
            if name in BUILTIN_CONTROLLERS:
                if factory is None or factory == BUILTIN_CONTROLLERS[name].factory:
                    pairs.append(BUILTIN_CONTROLLERS[name])
                    continue
                raise ValueError(f"{argument}: {name!r} is a built-in controller; name "
                                 "yours otherwise")
            try:
                pairs.append(Controller(str(name), factory))
            except ValueError as error:
                raise ValueError(f"{argument}: {name!r}: {error}") from None
        listed: Iterable[Any] = pairs
    elif isinstance(items, (str, Controller)):
        listed = [items]
    else:
        listed = items
    seen: set[str] = set()
    for item in listed:
        if isinstance(item, Controller):
            controller = item
            if controller.name in BUILTIN_CONTROLLERS and (
                    controller != BUILTIN_CONTROLLERS[controller.name]):
                raise ValueError(f"{argument}: {controller.name!r} is a built-in controller; "
                                 "name yours otherwise")
        elif isinstance(item, str):
            controller = parse_controller(item, argument)
        else:
            raise ValueError(f"{argument}: expected 'NAME=module:factory', a built-in's name "
                             f"or a Controller, got {type(item).__name__}")
        if controller.name in seen:
            raise ValueError(f"{argument}: {controller.name!r} is listed twice")
        seen.add(controller.name)
        out[controller.name] = controller
    return tuple(out.values())


# -- checking before a run ---------------------------------------------------------------------


def _probe_env(robot: str) -> gym.Env:
    """A robot's task env with nobody acting (the oracle distance where it has sensing)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401  (registers the ids)

    spec = get_robot(robot)
    kwargs: dict[str, Any] = {"scenario": None}
    if "distance_sensing" in inspect.signature(spec.env_class).parameters:
        kwargs["distance_sensing"] = "oracle"
    return gym.make(str(spec.env_id), **kwargs)


def probe(controller: Controller, robot: str) -> str:
    """Try ``controller`` on ``robot``'s env for one step: "" when it runs, the refusal's
    message when the factory raises :class:`WrongRobotError`.

    Raises:
        ControllerError: it fails otherwise (does not import, returns the wrong thing, the
            factory, its env or its policy raises).
    """
    env = _probe_env(robot)
    try:
        try:
            stepped, policy = controller.build(env)
        except WrongRobotError as error:
            return str(error)
        try:
            obs, _ = stepped.reset(seed=0)
            reset = getattr(policy, "reset", None)
            if callable(reset):
                reset()
            stepped.step(policy(obs))
        except WrongRobotError as error:
            return str(error)
        except Exception as error:
            if controller.builtin:
                raise
            raise ControllerError(controller.name, f"its first step on the {robot} raised "
                                  f"{_one_line(error)}") from error
    finally:
        env.close()
    return ""


@dataclass(frozen=True)
class ControllerCheck:
    """What :func:`check_controllers` found.

    Attributes:
        controllers: the usable controllers, ``paper`` first, each with ``robots`` set to
            the robots (of those checked) it applies to.
        failures: the ones that failed, with why.
        refusals: ``{controller: {robot: message}}``: robots a controller does not apply to.
    """

    controllers: tuple[Controller, ...]
    failures: tuple[ControllerFailure, ...] = ()
    refusals: dict[str, dict[str, str]] = field(default_factory=dict)


def check_controllers(controllers: Sequence[Controller], robots: Iterable[str]
                      ) -> ControllerCheck:
    """Load every controller and find the robots (of ``robots``) it applies to: the ones it
    declares, else those on whose env one step runs (:func:`probe`). Built-ins are not
    probed (they apply where they declare, or everywhere).

    A controller that fails to load or to step is left out, with a failure; one that
    applies to none of ``robots`` is kept (with ``robots=()``) for the caller to judge.
    """
    robots = tuple(dict.fromkeys(robots))
    usable: list[Controller] = []
    failures: list[ControllerFailure] = []
    refusals: dict[str, dict[str, str]] = {}
    for controller in controllers:
        try:
            declared = controller.declared_robots()
            if controller.builtin:
                usable.append(controller if declared is None else
                              dataclasses.replace(controller, robots=declared))
                continue
            fits: list[str] = []
            for robot in robots:
                if declared is not None and robot not in declared:
                    refusals.setdefault(controller.name, {})[robot] = "it is for " + ", ".join(
                        f"the {get_robot(r).title} ({r})" for r in declared)
                    continue
                refusal = probe(controller, robot)
                if refusal:
                    refusals.setdefault(controller.name, {})[robot] = refusal
                else:
                    fits.append(robot)
        except ControllerError as error:
            failures.append(ControllerFailure(controller.name, error.reason,
                                              traceback=traceback.format_exc()))
            continue
        usable.append(dataclasses.replace(controller, robots=tuple(fits)))
    return ControllerCheck(tuple(usable), tuple(failures), refusals)


# -- running episodes --------------------------------------------------------------------------


@dataclass
class EpisodeRun:
    """One episode of one controller (:func:`run_episode`).

    Attributes:
        controller: the controller's name.
        seed: the episode's seed.
        steps: control steps run.
        info: the last step's info (``episode_metrics`` on the last step of an episode).
        detection: per class of ``metrics.detection_scoring``, the controller's detections
            (``info["detection"]``) scored against the ground truth
            (``EpisodeDetections.scores``), when asked for; else None.
        base: the base env (``unwrapped``; closed): its scenario, spec, ``dt``.
        detections: the controller's detections (``Detection``: time of the step's start,
            class), when scored.
    """

    controller: str
    seed: int
    steps: int
    info: dict[str, Any]
    detection: dict[str, dict[str, Any]] | None
    base: Any
    detections: list[Any] = field(default_factory=list)

    @property
    def sim_unstable(self) -> bool:
        """The env truncated the episode because the simulation became untrustworthy."""
        return bool(self.info.get("sim_unstable", False))


def run_episode(
    controller: Controller,
    make_env: Callable[[], gym.Env],
    seed: int,
    *,
    score_detections: bool = False,
    on_build: Callable[[gym.Env], None] | None = None,
    on_step: Callable[[Observation, dict[str, Any]], None] | None = None,
    max_steps: int | None = None,
) -> EpisodeRun:
    """One episode: ``make_env()`` (the suite's base env), the controller built on it, reset
    with ``seed``, stepped until terminated or truncated (or ``max_steps``).

    Args:
        controller: the controller.
        make_env: makes the base env (the suite's scenario, faults, time limit).
        seed: ``reset(seed=seed)``.
        score_detections: score the controller's ``info["detection"]`` per class
            (``EpisodeDetections``: what ``DetectorShield`` reports, for any controller).
        on_build: called with the stepped env before the reset (e.g. a fault schedule to
            attach).
        on_step: called after each step with the observation the policy acted on and the
            step's info.
        max_steps: cut the episode after this many steps.

    Raises:
        WrongRobotError, ControllerError: from :meth:`Controller.build`.
    """
    from phri_envs.metrics.detection_scoring import EpisodeDetections

    env = make_env()
    try:
        stepped, policy = controller.build(env)
        if on_build is not None:
            on_build(stepped)
        base = env.unwrapped
        scoring = EpisodeDetections(robot_spec(env).end_effector_bodies) \
            if score_detections else None
        obs, info = stepped.reset(seed=int(seed))
        reset = getattr(policy, "reset", None)
        if callable(reset):
            reset()
        steps, t_s = 0, 0.0
        while True:
            acted_on = obs
            obs, _, terminated, truncated, info = stepped.step(policy(obs))
            steps += 1
            if scoring is not None:
                scoring.record(t_s, str(info.get("detection", "none")), info)
            t_s += base.dt
            if on_step is not None:
                on_step(acted_on, info)
            if terminated or truncated or (max_steps is not None and steps >= max_steps):
                break
        detection = None
        if scoring is not None:
            runner = getattr(base, "runner", None)
            detection = scoring.scores(runner.labels() if runner is not None else [])
    finally:
        env.close()
    return EpisodeRun(controller.name, int(seed), steps, info, detection, base,
                      list(scoring.detections) if scoring is not None else [])


def _one_line(error: BaseException, where_raised: bool = True) -> str:
    """``Type: first line of the message (at file:line)``, the innermost frame (left out
    with ``where_raised=False``)."""
    text = str(error).strip().splitlines()
    where = ""
    frames = traceback.extract_tb(error.__traceback__) if error.__traceback__ else []
    if frames and where_raised:
        frame = frames[-1]
        where = f" (at {frame.filename.rsplit('/', 1)[-1]}:{frame.lineno})"
    return f"{type(error).__name__}: {text[0] if text else ''}".rstrip(": ") + where


def job_controller(job: Any) -> Controller | None:
    """The controller of a suite job: the first :class:`Controller` of a tuple or list, or
    a dict's ``"controller"``."""
    if isinstance(job, Controller):
        return job
    if isinstance(job, dict):
        value = job.get("controller")
        return value if isinstance(value, Controller) else None
    if isinstance(job, (tuple, list)):
        return next((x for x in job if isinstance(x, Controller)), None)
    return None


@dataclass(frozen=True)
class _JobFailed:
    message: str
    traceback: str


def _guarded(task: tuple[Callable[[Any], Any], Any]) -> Any:
    """``fn(job)``; a plug-in controller's exception comes back as a :class:`_JobFailed`
    (a built-in's, or one of a job without a controller, propagates: a suite's bug)."""
    fn, job = task
    try:
        return fn(job)
    except Exception as error:
        controller = job_controller(job)
        if controller is None or controller.builtin:
            raise
        reason = error.reason if isinstance(error, ControllerError) else _one_line(error)
        return _JobFailed(reason, traceback.format_exc())


@dataclass(frozen=True)
class JobResults:
    """What :func:`run_jobs` returns.

    Attributes:
        jobs: the jobs, in order.
        results: their results, None for every job of a controller that failed.
        failures: ``{controller: ControllerFailure}``: the first failure of each.
    """

    jobs: list[Any]
    results: list[Any]
    failures: dict[str, ControllerFailure]

    def ok(self) -> list[Any]:
        """The results of the controllers that did not fail, in job order."""
        return [r for r in self.results if r is not None]

    def ran(self, controllers: Iterable[Controller]) -> list[Controller]:
        """``controllers`` without those that failed."""
        return [c for c in controllers if c.name not in self.failures]


def run_jobs(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int, desc: str = "",
             suite: str = "") -> JobResults:
    """``parallel_map(fn, jobs, workers, desc)`` where each job carries a controller
    (:func:`job_controller`): a job of a plug-in controller that raises marks that
    controller failed (reported to :func:`collect_failures`, its results dropped from every
    job), and the others' results stand. ``fn`` must be a module-level function."""
    from phri_envs.bench.parallel import parallel_map

    jobs = list(jobs)
    raw = parallel_map(_guarded, [(fn, job) for job in jobs], workers, desc)
    failures: dict[str, ControllerFailure] = {}
    for job, result in zip(jobs, raw, strict=True):
        if isinstance(result, _JobFailed):
            name = job_controller(job).name  # type: ignore[union-attr]
            if name not in failures:
                failures[name] = report_failure(name, result.message, suite, result.traceback)
    results = [None if (c := job_controller(job)) is not None and c.name in failures else r
               for job, r in zip(jobs, raw, strict=True)]
    return JobResults(jobs, results, failures)


_COLLECTED: list[list[ControllerFailure]] = []


@contextlib.contextmanager
def collect_failures() -> Iterator[list[ControllerFailure]]:
    """Within the block, every :func:`report_failure` (and so every failure in
    :func:`run_jobs`) is appended to the yielded list (what ``phri-bench`` does around each
    suite)."""
    collected: list[ControllerFailure] = []
    _COLLECTED.append(collected)
    try:
        yield collected
    finally:
        _COLLECTED.remove(collected)


def report_failure(controller: str, message: str, suite: str = "", traceback_text: str = ""
                   ) -> ControllerFailure:
    """Record that ``controller`` failed in ``suite`` (for suites that find a failure other
    than through :func:`run_jobs`); returns the record."""
    failure = ControllerFailure(controller, message, suite, traceback_text)
    if _COLLECTED:
        _COLLECTED[-1].append(failure)
    return failure


def entry_point_module(controller: Controller) -> str | None:
    """The module a controller's factory lives in (None for a callable without one)."""
    entry = controller.entry_point
    return entry.partition(":")[0] if entry else None


def importable(controller: Controller) -> bool:
    """The factory can be found again by name in another process (an entry point, or a
    module-level callable of an importable module)."""
    module = entry_point_module(controller)
    if module is None or module == "__main__":
        return False
    try:
        importlib.import_module(module)
    except Exception:
        return False
    return True


def mean_or_nan(values: Sequence[float]) -> float:
    """The mean, NaN for none (a helper for per-controller tables)."""
    return float(np.mean(values)) if len(values) else float("nan")
