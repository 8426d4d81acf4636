"""DetectorShield: the KR5 supervisor of Mariotti et al. between any policy and the robot.

Each step the supervisor (``phri_envs.control.supervisor.KR5Supervisor``) reads the RSI
signals of the last observation (encoders, absolute motor currents, F/T wrench), decides, and
sends either the policy's joint velocity reference (mode ``task``) or its own (zero while
stopped, the admittance command while collaborating). It never sees ground truth. The shield
scores every detection against the ground truth (the scenario's labelled contacts and any
unlabelled contact event: ``phri_envs.metrics.detection_scoring``) and reports the totals in
``episode_metrics``.

Info keys added every step: ``detection`` (the event detected this step: "none",
"body_collision", "ee_collision", "intentional_contact", "collision_during_collaboration"),
``supervisor_mode`` (one of ``control.supervisor.MODES``), ``shield_active`` (the policy's
command was replaced), ``sensor_frame_held`` (a non-finite entry of the RSI signals, a lost
or corrupt frame, was replaced by its last finite value before the supervisor saw it: a NaN
in a recursive filter would stay there forever). On the episode's last step
``episode_metrics["detection"]`` holds per class true/false positives, false negatives and
delays, and
``episode_metrics["detection_window_s"]`` the matching window.

``detector``: the body-collision decision can come from another detector as well
(``phri_envs.shields.body_detector.BodyCollisionDetector``, e.g. ``LearnedDetector``):
the shield steps it every cycle on the RSI signals and the supervisor combines its verdict
with the currents' test by ``SupervisorParams.external_body_rule`` ("or" by default); the
rest of the supervisor (end effector, intentional contact, collaboration) is unchanged.
Without one (the default) the shield is the paper's system.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from phri_envs.control.supervisor import KR5Supervisor, SupervisorParams
from phri_envs.metrics.detection_scoring import DETECTION_WINDOW_S, EpisodeDetections
from phri_envs.shields.body_detector import BodyCollisionDetector

#: The observation entries the supervisor reads.
_SUPERVISOR_SIGNALS = ("q_rad", "motor_current_abs_a", "wrench_sensor")


class DetectorShield(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Wrap a KR5 env (``phri_envs/KR5Collab-v1``) with the paper's supervisor.

    Args:
        env: the KR5 env.
        params: supervisor thresholds and timings (calibrated defaults).
        window_s: detection matching window for the scores (s).
        detector: a body-collision detector taking part in the supervisor's body-collision
            decision (module docstring), or None: the paper's supervisor alone.
    """

    #: The shield has a collision detector (its ``detection`` info key names collisions).
    detects_collisions = True

    def __init__(self, env: gym.Env, params: SupervisorParams | None = None,
                 window_s: float = DETECTION_WINDOW_S,
                 detector: BodyCollisionDetector | None = None) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, params=params, window_s=window_s,
                                                 detector=detector)
        gym.Wrapper.__init__(self, env)
        spec = getattr(env.unwrapped, "robot_spec", None)
        if spec is None:
            raise ValueError("env: DetectorShield needs a phri_envs robot env "
                             "(phri_envs/KR5Collab-v1)")
        spec.check_shield(type(self))
        self.robot_spec = spec
        if detector is not None and not isinstance(detector, BodyCollisionDetector):
            raise ValueError(
                f"detector: expected a BodyCollisionDetector (name, reset(signals), "
                f"step(signals) -> bool) or None, got {type(detector).__name__}")
        self.detector = detector
        interface = env.unwrapped.robot
        # What the integrator knows of this robot: the cycle, the drives' nominal gains and
        # the tool's data sheet (mass, centre of mass in the sensor frame).
        params = dataclasses.replace(
            params if params is not None else SupervisorParams(),
            cycle_s=env.unwrapped.dt,
            drive_gain_nm_per_a=tuple(float(k) for k in interface.params.drive_gain_nm_per_a),
            tool_mass_kg=interface.tool_mass_kg,
            tool_com_sensor_m=tuple(float(x) for x in interface.tool_com_in_sensor_m),
        )
        self.supervisor = KR5Supervisor(spec.robot_model(), params)
        self.window_s = window_s
        self._scoring = EpisodeDetections(spec.end_effector_bodies, window_s)
        self._obs: dict[str, np.ndarray] | None = None
        self._t_s = 0.0
        self._last_finite: dict[str, np.ndarray] = {}

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_finite = {key: np.nan_to_num(np.asarray(obs[key], dtype=float), nan=0.0)
                             for key in _SUPERVISOR_SIGNALS}
        signals = self._finite_signals(obs)[0]
        self.supervisor.reset(*signals)
        if self.detector is not None:
            self.detector.reset(self._detector_signals(signals, obs))
        self._obs = obs
        self._t_s = 0.0
        self._scoring.reset()
        info.update(detection="none", supervisor_mode=self.supervisor.mode, shield_active=False,
                    sensor_frame_held=False)
        return obs, info

    def _finite_signals(self, obs: dict[str, np.ndarray]) -> tuple[list[np.ndarray], bool]:
        """The supervisor's inputs, each non-finite entry replaced by its last finite value;
        and whether any was."""
        held = False
        values = []
        for key in _SUPERVISOR_SIGNALS:
            x = np.asarray(obs[key], dtype=float)
            bad = ~np.isfinite(x)
            if bad.any():
                held = True
                x = np.where(bad, self._last_finite[key], x)
            self._last_finite[key] = x
            values.append(x)
        return values, held

    @staticmethod
    def _detector_signals(signals: list[np.ndarray], obs: dict[str, np.ndarray]
                          ) -> dict[str, np.ndarray]:
        """The RSI signals a detector gets: the held readings and the last command."""
        return {**dict(zip(_SUPERVISOR_SIGNALS, signals, strict=True)),
                "q_ref_dot_rad_s": np.asarray(obs["q_ref_dot_rad_s"], dtype=float)}

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                                 dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("DetectorShield: call reset() before step()")
        obs = self._obs
        signals, held = self._finite_signals(obs)
        body = (None if self.detector is None
                else bool(self.detector.step(self._detector_signals(signals, obs))))
        out = self.supervisor.step(*signals, np.asarray(action, dtype=float),
                                   body_collision=body)
        command = np.clip(out.command_rad_s, self.action_space.low, self.action_space.high)
        obs, reward, terminated, truncated, info = self.env.step(command.astype(np.float32))
        self._scoring.record(self._t_s, out.detection, info)
        self._t_s += self.env.unwrapped.dt
        self._obs = obs
        info.update(detection=out.detection, supervisor_mode=out.mode,
                    shield_active=out.overridden, sensor_frame_held=held)
        if terminated or truncated:
            runner = getattr(self.env.unwrapped, "runner", None)
            metrics = dict(info.get("episode_metrics", {}))
            metrics["detection"] = self._scoring.scores(runner.labels() if runner is not None
                                                        else [])
            metrics["detection_window_s"] = self.window_s
            info["episode_metrics"] = metrics
        return obs, reward, terminated, truncated, info
