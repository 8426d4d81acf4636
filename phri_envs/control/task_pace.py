"""The KR5 task at another pace, held still, or on a random path: policies, not env options.

The detection map (``baselines/suite_detection_map.py``) strikes the robot while it moves at
the task's speed, slowly, or stands still, and counts false alarms over random tasks. What
the robot does is the policy's business, as on the real robot the integrator's program
decides it; so these are policy wrappers around Mariotti et al.'s task control
(:class:`~phri_envs.control.paper_policies.KR5PaperPolicy`, eqs. 5, 6, 20), and the env,
its task and its reward stay as they are.

:class:`PacedTaskPolicy` tracks a path on its own clock: the env's task path
(``KR5CollabEnv.task_path``) or another one (:func:`random_task_path`), at ``pace`` times
its speed (the clock advances ``pace`` control periods per step; a path time-scaled by
``pace`` has its speeds scaled by ``pace`` and its accelerations by ``pace``^2). ``pace`` 0
holds the robot: the command is zero, the servos hold the pose (a program waiting). While
another controller drives the robot (a shield stopped it: the command received differs
from the one sent) the clock waits, as the env's own task clock does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_envs.control.paper_policies import KR5PaperPolicy, Observation
from phri_envs.control.trajectories import RestToRestPath

#: Box of the random task's waypoints around the flange at ``home`` (m, world frame): lower
#: and upper offsets per axis. Inside it the KR5 stays well within its joint limits and away
#: from singular configurations (checked by ``tests/test_task_pace.py`` with the task
#: control's tracking error); the env's own rectangle (0.2 m x 0.15 m in y, z) lies in it.
RANDOM_TASK_BOX_M = ((-0.10, -0.15, -0.20), (0.05, 0.25, 0.05))


def random_task_path(np_random: np.random.Generator, home_flange_m: NDArray[Any],
                     n_points: int = 4, speed_max_m_s: float = 0.25,
                     accel_max_m_s2: float = 1.0, dwell_s: float = 0.25) -> RestToRestPath:
    """A cyclic rest-to-rest path through ``n_points`` waypoints drawn in
    :data:`RANDOM_TASK_BOX_M` around ``home_flange_m``, the first at home.

    The speed and acceleration bounds default to the env's task (``KR5Collab-v1``: 0.25 m/s,
    1 m/s^2, 0.25 s dwell), so a random task is the same kind of motion as the task along
    other lines.
    """
    if n_points < 2:
        raise ValueError(f"n_points: must be >= 2, got {n_points}")
    low, high = (np.asarray(b, dtype=float) for b in RANDOM_TASK_BOX_M)
    home = np.asarray(home_flange_m, dtype=float)
    points = [home] + [home + np_random.uniform(low, high) for _ in range(n_points - 1)]
    return RestToRestPath.through(np.asarray(points), speed_max_m_s, accel_max_m_s2,
                                  dwell_s=dwell_s)


class PacedTaskPolicy:
    """Mariotti et al.'s task control on a path of its own, at ``pace`` times its speed.

    Args:
        env: a KR5 env (wrapped or not): its control period, action bounds and, when
            ``path`` is None, its task path.
        pace: clock rate, in [0, 1]: 1 the path's own speed, 0 hold still (zero command).
        path: the path to track; None: the env's task path (``env.unwrapped.task_path``).
    """

    def __init__(self, env: Any, pace: float = 1.0, path: RestToRestPath | None = None
                 ) -> None:
        if isinstance(pace, bool) or not isinstance(pace, (int, float)) or not 0.0 <= pace <= 1.0:
            raise ValueError(f"pace: must be a number in [0, 1], got {pace!r}")
        base = env.unwrapped
        self.path = path if path is not None else base.task_path
        if not isinstance(self.path, RestToRestPath):
            raise ValueError(f"path: expected a RestToRestPath, got {type(self.path).__name__}")
        self.pace = float(pace)
        self.dt_s = float(base.dt)
        self.inner = KR5PaperPolicy(base.dt, base.action_space.low, base.action_space.high)
        self.clock_s = 0.0
        self._last_action: NDArray[np.float32] | None = None

    def reset(self) -> None:
        """Forget the previous episode: the clock back to the path's start."""
        self.inner.reset()
        self.clock_s = 0.0
        self._last_action = None

    def __call__(self, obs: Observation) -> NDArray[np.float32]:
        if self.pace == 0.0:
            return np.zeros(6, dtype=np.float32)
        received = np.asarray(obs["q_ref_dot_rad_s"], dtype=float)
        # The clock runs while the robot takes this policy's commands: received exactly as
        # sent (the env passes a float32 action within its bounds through unchanged), so a
        # shield's zero is not mistaken for the policy's small restart command.
        if (self._last_action is not None and np.any(self._last_action != 0.0)
                and np.array_equal(received.astype(np.float32), self._last_action)):
            self.clock_s += self.pace * self.dt_s
        target = self.path.sample(self.clock_s)[0]
        action = self.inner({**obs, "task_target_m": target})
        self._last_action = action
        return action
