"""Common base of every phri_envs environment: world, control period, humans, metrics.

As in Gymnasium's MuJoCo environments, one base class owns ``model``, ``data``, the number
of physics substeps per control step and ``dt``. It also plays the episode's scenario (the
humans' timeline, ``phri_envs.humans``) and keeps the ground-truth safety metrics
(``phri_envs.metrics.safety_info``); each environment wires its robot interface and task on
top. The order of events in a step, in one place:

1. the robot interface takes the command (``send``);
2. the scenario moves the humans' targets for the step (``before_step``);
3. the physics runs ``frame_skip`` steps in one MuJoCo call, MuJoCo's sensors recording
   every substep (``phri_envs.sim.substeps``); then the robot interface (the F/T samples),
   the contact monitor and the scenario read the 1 kHz signals from that record;
4. the interface latches its readings (``read``); the metrics close the step into ``info``;
5. the episode is truncated when the scenario's duration is reached or the simulation
   became untrustworthy (``info["sim_unstable"]``).
"""

from __future__ import annotations

import copy
import os
import sys
import time
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from phri_envs.core.seeding import spawn_generators
from phri_envs.humans.body import HumanHandles
from phri_envs.humans.scenario import Scenario, ScenarioRunner
from phri_envs.humans.scenarios import make_scenario
from phri_envs.metrics.safety_info import SafetyMetrics
from phri_envs.robots.registry import RobotSpec, get_robot


class PhriEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """A Gymnasium env over one ``World``, stepping ``frame_skip`` physics steps per action.

    Args:
        robot: the robot, a :class:`~phri_envs.robots.registry.RobotSpec` or its registered
            name (``phri_envs.robots.robot_names()``).
        control_dt_s: control period (s); a positive multiple of the 1 ms physics step.
        scenario: a name of ``phri_envs.humans.SCENARIOS`` or a ``Scenario``; ``None`` for
            no scenario (humans idle out of reach, episodes end by a TimeLimit only).
        render_mode: ``None``, ``"rgb_array"`` (offscreen, works headless with
            ``MUJOCO_GL=egl``) or ``"human"`` (MuJoCo's passive viewer, synced after every
            step; needs a display, else ``render``/``step`` raise a RuntimeError saying so).
        width, height: rendered image size in pixels (``rgb_array``).

    Rendering attributes (may be changed between steps): ``render_camera`` (a camera name,
    id, ``mujoco.MjvCamera``, or -1 for the free camera) and ``render_scene_option`` (a
    ``mujoco.MjvOption``: e.g. ``flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True`` shows
    contact forces), used in ``rgb_array`` mode and copied into the viewer in ``human`` mode.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"],
                                          "render_fps": 30}

    def __init__(
        self,
        robot: str | RobotSpec,
        control_dt_s: float,
        scenario: str | Scenario | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: unknown {render_mode!r}; valid choices: "
                f"{[None, *self.metadata['render_modes']]}"
            )
        self.robot_spec = get_robot(robot)
        self.world = self.robot_spec.make_world(sleep=True, control_dt_s=control_dt_s)
        self.frame_skip = self.world.frame_skip
        self._dt = self.frame_skip * self.world.timestep_s
        if scenario is not None:
            # Validate the name and the events against this model now (fail at make: an
            # unknown target or person); random scenarios are drawn per reset.
            # The robot at its start pose, as at every reset (feasibility is judged there).
            self.world.reset()
            probe = ScenarioRunner(
                make_scenario(scenario, self.robot_spec.name, np.random.default_rng(0)),
                robot=self.robot_spec)
            probe.reset(self.world.model, self.world.data, np.random.default_rng(0))
            self.world.reset()
        self.scenario_spec = scenario
        self.scenario: Scenario | None = None
        self.runner: ScenarioRunner | None = None
        self.metrics = SafetyMetrics(self.world.model, robot=self.robot_spec)
        self.robot: Any = None  # the robot interface; the subclass sets it
        self._last_step = False
        self.render_mode = render_mode
        self._width, self._height = width, height
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None
        self._viewer_clock = (0.0, 0.0)  # (wall s, simulated s) when the viewer opened
        self.render_camera: int | str | mujoco.MjvCamera = -1
        self.render_scene_option = mujoco.MjvOption()

    # -- the step's common part -----------------------------------------------------------

    #: The components that draw random numbers, one stream each (:meth:`_reset_world`).
    RANDOM_STREAMS: ClassVar[tuple[str, ...]] = ("scenario", "interface", "sensing")

    def _reset_world(self, options: dict[str, Any] | None = None) -> None:
        """Robot to ``home``, humans to rest, the episode's random streams, a new scenario.

        The streams (``self.streams``, one generator per name of :data:`RANDOM_STREAMS`) are
        spawned from ``np_random`` (``phri_envs.core.seeding``): the scenario draws from
        ``streams["scenario"]``, the interface from ``streams["interface"]``, the sensing
        from ``streams["sensing"]``, so no component's draws shift another's and an
        episode's streams do not depend on how much the previous episode drew.

        ``options`` (``reset``'s): ``{"human_base_xy_m": {k: (x, y)}}`` stands person ``k``
        at rest on that base position (world, m) before anything is sensed or measured (a
        scenario's own placement, if any, comes after it). Other keys are a ValueError.
        """
        self.streams = spawn_generators(self.np_random, self.RANDOM_STREAMS)
        self.world.reset()
        self._place_humans(options)
        if self.scenario_spec is not None:
            self.scenario = make_scenario(self.scenario_spec, self.robot_spec.name,
                                          self.streams["scenario"])
            self.runner = ScenarioRunner(self.scenario, robot=self.robot_spec)
            self.runner.reset(self.model, self.data, self.streams["scenario"])
            intent, behaviours = self.runner.contact_intent, self.runner.behaviour_summary
        else:
            self.scenario, self.runner, intent, behaviours = None, None, None, None
        self.metrics.reset(self.model, self.data, intent_of=intent, behaviours=behaviours)

    def _place_humans(self, options: dict[str, Any] | None) -> None:
        if not options:
            return
        unknown = sorted(set(options) - {"human_base_xy_m"})
        if unknown:
            raise ValueError(f"options: unknown keys {unknown}; valid choices: ['human_base_xy_m']")
        n_humans = self.world.n_humans
        for k, xy in dict(options["human_base_xy_m"]).items():
            base = np.asarray(xy, dtype=float).ravel()
            if isinstance(k, bool) or not (isinstance(k, (int, np.integer))
                                           and 0 <= k < n_humans):
                raise ValueError(
                    f"options['human_base_xy_m']: unknown person {k!r}; valid choices: "
                    f"{list(range(n_humans))}"
                )
            if base.shape != (2,) or not np.all(np.isfinite(base)):
                raise ValueError(
                    f"options['human_base_xy_m'][{k}]: expected a finite (x, y) in m, got {xy!r}"
                )
            HumanHandles.from_model(self.model, int(k)).place_at_rest(
                self.data, np.append(base, 0.0)
            )
        mujoco.mj_forward(self.model, self.data)

    def _simulate(self) -> None:
        """Steps 2-3 of the module docstring: humans, then the physics (one MuJoCo call),
        then what MuJoCo recorded of its substeps."""
        t_s = float(self.data.time)
        if self.runner is not None:
            self.runner.before_step(self.model, self.data, t_s, self.dt)
        self.metrics.begin_step()
        self.world.step(self.frame_skip)
        self._observe_step()

    def _observe_step(self) -> None:
        """The control step's 1 kHz signals, from the substeps MuJoCo recorded."""
        substeps = self.world.substeps()
        observe = getattr(self.robot, "observe_substeps", None)
        if observe is not None:
            observe(substeps)
        self.metrics.observe_substeps(self.model, self.data, substeps)
        if self.runner is not None:
            self.runner.observe_substeps(self.model, self.data, substeps)

    def _close_step(self, info: dict[str, Any], desired_flange_pos_m: np.ndarray | None
                    ) -> bool:
        """Step 5, then the safety info; returns whether the episode is truncated."""
        trouble = self.physics_trouble()
        over = self.scenario is not None and self.data.time >= self.scenario.duration_s - 1e-9
        truncated = trouble is not None or over
        info.update(self.metrics.end_step(self.model, self.data,
                                          desired_flange_pos_m=desired_flange_pos_m,
                                          last_step=truncated))
        info["sim_unstable"] = trouble is not None
        info["sim_unstable_reason"] = trouble or ""
        if self.render_mode == "human":
            self.render()
        return truncated

    def _reset_info(self) -> dict[str, Any]:
        """The safety part of ``reset``'s info: the keys and types of a step's (no contact
        yet, the distance of the state as it is, a trustworthy simulation)."""
        info = self.metrics.reset_info(self.model, self.data)
        info["sim_unstable"] = False
        info["sim_unstable_reason"] = ""
        return info

    def physics_trouble(self) -> str | None:
        """Why the simulation can no longer be trusted, or None.

        A MuJoCo warning (bad or non-finite accelerations, constraint or contact buffers
        full) or a non-finite state: the env truncates the episode and reports it in
        ``info["sim_unstable"]`` / ``info["sim_unstable_reason"]`` rather than raising.
        """
        warnings = self.world.warnings()
        if warnings:
            return ", ".join(f"{name} x{count}" for name, count in sorted(warnings.items()))
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            return "non-finite state"
        return None

    def __getstate__(self) -> dict[str, Any]:
        """Picklable state (``pickle``, ``AsyncVectorEnv``): the renderer and the viewer are
        dropped (reopened on demand); MuJoCo's visual structs, which do not pickle, travel as
        their fields. ``MjModel`` and ``MjData`` pickle themselves."""
        state = self.__dict__.copy()
        for key in ("_renderer", "_viewer"):
            if key in state:
                state[key] = None
        for key, value in state.items():
            if isinstance(value, mujoco.MjvOption | mujoco.MjvCamera):
                fields = {n: copy.deepcopy(getattr(value, n)) for n in dir(value)
                          if not n.startswith("_")}
                state[key] = _VisualStruct(type(value).__name__, fields)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for key, value in state.items():
            if isinstance(value, _VisualStruct):
                state[key] = value.rebuild()
        self.__dict__.update(state)

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model."""
        return self.world.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data."""
        return self.world.data

    @property
    def dt(self) -> float:
        """Control period (s): ``frame_skip`` physics steps."""
        return self._dt

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """``rgb_array``: an RGB image (height, width, 3) of the scene. ``human``: sync the
        viewer (opened on first use) with the simulation and return None. Else None.

        Raises:
            RuntimeError: ``human`` mode without a display, or the viewer failed to open.
        """
        if self.render_mode == "human":
            self._sync_viewer()
            return None
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self._height, self._width)
        self._renderer.update_scene(self.data, camera=self.render_camera,
                                    scene_option=self.render_scene_option)
        return self._renderer.render()

    def _sync_viewer(self) -> None:
        """Open MuJoCo's passive viewer on first use, then push the current state to it,
        waiting so that the simulation runs no faster than real time in the window."""
        if self._viewer is None:
            self._viewer = open_passive_viewer(self.model, self.data)
            self._viewer_clock = (time.perf_counter(), float(self.data.time))
        if not self._viewer.is_running():
            return  # the user closed the window: keep simulating without it
        with self._viewer.lock():
            self._viewer.opt.flags[:] = self.render_scene_option.flags
        self._viewer.sync()
        wall0, sim0 = self._viewer_clock
        ahead_s = (float(self.data.time) - sim0) - (time.perf_counter() - wall0)
        if ahead_s > 0:
            time.sleep(min(ahead_s, 1.0))
        elif ahead_s < -0.5:  # slower than real time: do not try to catch up later
            self._viewer_clock = (time.perf_counter(), float(self.data.time))

    def close(self) -> None:
        """Release the renderer and close the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


def display_available() -> bool:
    """Whether a window can open: always on Windows and macOS, else X11 or Wayland is set."""
    if sys.platform in ("win32", "darwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_passive_viewer(model: mujoco.MjModel, data: mujoco.MjData) -> Any:
    """``mujoco.viewer.launch_passive(model, data)``, with a clear error where it cannot open.

    Raises:
        RuntimeError: no display (headless machine: use ``render_mode="rgb_array"`` with
            ``MUJOCO_GL=egl``), or the viewer failed to start (on macOS it needs
            ``mjpython``).
    """
    if not display_available():
        raise RuntimeError(
            "render_mode='human' needs a display (neither DISPLAY nor WAYLAND_DISPLAY is "
            "set); on a headless machine use render_mode='rgb_array' with MUJOCO_GL=egl"
        )
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(model, data, show_left_ui=False,
                                            show_right_ui=False)
    except Exception as error:  # GLFW, mjpython on macOS, ...
        raise RuntimeError(f"render_mode='human': MuJoCo's viewer did not open: {error}"
                           ) from error


class _VisualStruct:
    """A pickled ``mujoco.MjvOption`` or ``mujoco.MjvCamera``: its type name and fields."""

    def __init__(self, kind: str, fields: dict[str, Any]) -> None:
        self.kind, self.fields = kind, fields

    def rebuild(self) -> Any:
        struct = getattr(mujoco, self.kind)()
        for name, value in self.fields.items():
            if isinstance(value, np.ndarray):
                getattr(struct, name)[...] = value
            else:
                setattr(struct, name, value)
        return struct


def check_action(env: gym.Env, action: Any) -> np.ndarray:
    """``action`` as float64 of the shape of ``env.action_space``, or a ValueError naming the
    env (its id) and what is wrong: a non-numeric or complex dtype, the shape, or the
    non-finite entries (indices and values). Range is not checked: the robots clip."""
    name = env.spec.id if env.spec is not None else type(env).__name__
    shape = env.action_space.shape
    try:
        a = np.asarray(action)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} action: not an array of shape {shape}: {error}") from None
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{name} action: dtype {a.dtype} is not real numbers; expected "
                         f"{shape} floats")
    if a.shape != shape:
        raise ValueError(f"{name} action: shape {a.shape}, expected {shape}")
    a = a.astype(np.float64)
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{name} action: non-finite entries at {bad.tolist()}: "
                         f"{a.ravel()[bad].tolist()}")
    return a
