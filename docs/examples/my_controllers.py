"""Two controllers of your own for phri-bench (docs/plugins.md): a factory per robot.

    PYTHONPATH=docs/examples phri-bench --controller force_stop=my_controllers:force_stop \
        --controller slow_near=my_controllers:slow_near

Each factory takes the env a suite made and returns the env to step and the policy driving
it; both read only the observation (the F/T wrench, the sensed human distance).
"""

import gymnasium as gym
import numpy as np

from phri_envs.control import paper_policy


class ForceStop(gym.Wrapper):
    """KR5: stop for ``hold_s`` when the tared F/T force exceeds ``threshold_n``.

    The task alone moves the tared force by about 1.3 N (the tool's weight turning with it),
    so 10 N is a touch, not the task. Every stop is reported as an end-effector collision:
    the F/T sensor sees only what touches the tool.
    """

    def __init__(self, env, threshold_n=10.0, hold_s=1.0):
        super().__init__(env)
        self.threshold_n, self.hold_steps = threshold_n, round(hold_s / env.unwrapped.dt)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.tare_n, self.stopped, self.obs = obs["wrench_sensor"][:3].copy(), 0, obs
        return obs, info

    def step(self, action):
        force_n = float(np.linalg.norm(self.obs["wrench_sensor"][:3] - self.tare_n))
        touched = force_n > self.threshold_n and not self.stopped
        if touched:
            self.stopped = self.hold_steps
        if self.stopped:
            self.stopped -= 1
            action = np.zeros_like(action)  # the KR5 holds still on zero joint velocity
        self.obs, reward, terminated, truncated, info = self.env.step(action)
        info.update(detection="ee_collision" if touched else "none",
                    supervisor_mode="ee_collision_stop" if self.stopped else "task",
                    shield_active=bool(self.stopped))
        return self.obs, reward, terminated, truncated, info


def force_stop(env):
    stepped = ForceStop(env)
    return stepped, paper_policy(stepped)


force_stop.robots = ("kr5",)
force_stop.detects_collisions = True


class SlowNear(gym.Wrapper):
    """LWR4: cap the joint speeds in proportion to the sensed human distance (full speed
    beyond ``far_m``, none within ``near_m``) by damping the excess."""

    def __init__(self, env, near_m=0.15, far_m=0.6, damping_nm_s=20.0):
        super().__init__(env)
        self.near_m, self.far_m, self.damping_nm_s = near_m, far_m, damping_nm_s
        self.speed_rad_s = env.unwrapped.robot.speed_limits_rad_s

    def reset(self, **kwargs):
        self.obs, info = self.env.reset(**kwargs)
        return self.obs, info

    def step(self, action):
        distance_m = float(self.obs["human_distance_m"][0])  # large when nobody is seen
        if not np.isfinite(distance_m):  # a dropped reading: as if someone were at the robot
            distance_m = 0.0
        scale = np.clip((distance_m - self.near_m) / (self.far_m - self.near_m), 0.0, 1.0)
        q_dot = self.obs["q_dot_rad_s"]
        excess = q_dot - np.clip(q_dot, -scale * self.speed_rad_s, scale * self.speed_rad_s)
        space = self.action_space
        tau = np.clip(action - self.damping_nm_s * excess, space.low, space.high)
        self.obs, reward, terminated, truncated, info = self.env.step(tau.astype(np.float32))
        info.update(shield_active=bool(np.any(excess)), speed_scale=float(scale))
        return self.obs, reward, terminated, truncated, info


def slow_near(env):
    stepped = SlowNear(env)
    return stepped, paper_policy(stepped)


slow_near.robots = ("lwr4",)
