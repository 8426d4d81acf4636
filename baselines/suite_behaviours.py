"""phri-bench suite "behaviours": does every scripted behaviour do what it is asked, or refuse?

Three tables, over grids of requests, each request either refused before the first step
(``ValueError``: ``humans.feasibility``) or carried out and measured:

- **Pushes and holds** (``SoftPush``, a ``Hit`` with a hold) on a still robot (the KR5 on its
  servos; the LWR4 on a 4 Hz computed-torque hold): the force delivered along the requested
  direction on the plateau, at the contact (``mj_contactForce`` over the person's contacts
  with the robot) and at the robot's own sensors (the KR5's Mini45 F/T sensor; the LWR4's
  joint torque sensors, ``tau - g(q) = -J^T w``), mean and worst relative error, against the
  10 % target.
- **Braces** (``Block``): the KR5 drives its tool at 3 cm/s into the hand; the contact force
  once the brace is saturated, against ``max_force_n`` (10 %).
- **Strikes** (``Hit``) on the robot running its task under its paper controller
  (``KR5Collab-v1``, ``LWR4Energy-v1`` with oracle distance sensing), each seed moving the
  strike's nominal contact through the task's cycle: the share of strikes whose first
  contact is on the target body (target: >= 95 %), over (robot, person, target, speed,
  direction).

Refusals are rows too (``status`` "refused", the error's argument in ``refused_argument``).
Quick mode (about 30 s of CPU): a few directions per robot at one force, one brace, and a
small strike grid with 3 seeds; full mode: the whole grids (two forces, every feasible
target from both sides at three speeds, 20 seeds).

Rows: one per request (and seed), every key in every row (NaN or "" where it does not
apply).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from phri_envs.bench.parallel import parallel_map
from phri_envs.bench.suite import SuiteOptions, SuiteResult

FORCE_TOLERANCE = 0.10
"""The issue's target: delivered within 10 % of the request on the plateau."""

AIM_TARGET = 0.95
"""The issue's target: first contact on the target body in at least 95 % of strikes."""

LWR4_HOLD_HZ = 4.0

PUSH_DIRECTIONS: dict[str, dict[str, tuple[float, float, float]]] = {
    "kr5": {
        "toward": (-1.0, 0.0, 0.0),
        "down_45": (-1.0, 0.0, -1.0),
        "down": (0.0, 0.0, -1.0),
        "side_+y": (0.0, 1.0, 0.0),
        "side_-y": (0.0, -1.0, 0.0),
        "up": (0.0, 0.0, 1.0),
        "up_27": (-1.0, 0.0, 0.5),
        "away": (1.0, 0.0, 0.0),
    },
    "lwr4": {
        "toward": (-1.0, 0.0, 0.0),
        "down_45": (-1.0, 0.0, -1.0),
        "down": (0.0, 0.0, -1.0),
        "side_+y": (0.0, 1.0, 0.0),
        "side_-y": (0.0, -1.0, 0.0),
        "oblique": (-1.0, 1.0, 0.0),
        "up": (0.0, 0.0, 1.0),
        "up_27": (-1.0, 0.0, 0.5),
    },
}

STRIKE_TARGETS: dict[str, dict[int, tuple[str, ...]]] = {
    "kr5": {0: ("tool", "link3", "link5", "link6"), 1: ("tool", "link3", "link4", "link5")},
    "lwr4": {0: ("tool", "link4", "link6"), 1: ("tool", "link3", "link4", "link5")},
}


def _row(**values: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "kind": "", "robot": "", "human": -1, "target": "", "direction": "",
        "request": math.nan, "seed": -1, "status": "", "refused_argument": "",
        "delivered_contact_n": math.nan, "delivered_sensor_n": math.nan,
        "worst_error_contact": math.nan, "worst_error_sensor": math.nan,
        "first_bodies": "", "on_target": math.nan, "note": "",
    }
    row.update(values)
    return row


# -- a still robot, a person, the robot's sensors ------------------------------------------------


class StillRobot:
    """A world with one scenario played on a robot held still (KR5: its servos at zero
    velocity reference; LWR4: a computed-torque hold), contacts and sensors read once per
    control step. ``drive(t) -> KR5 joint velocities`` moves the KR5 instead."""

    def __init__(self, robot: str, events: list[Any], duration_s: float,
                 drive: Any = None) -> None:
        from phri_envs.humans import Scenario, ScenarioRunner
        from phri_envs.robots.model import RobotModel
        from phri_envs.robots.registry import get_robot

        self.robot = robot
        spec = get_robot(robot)
        self.world = spec.make_world()
        self.world.reset()
        self.model, self.data = self.world.model, self.world.data
        self.runner = ScenarioRunner(Scenario(events=events, duration_s=duration_s),
                                     robot=spec)
        self.runner.reset(self.model, self.data)  # ValueError: refused
        self.duration_s = duration_s
        self.dt_s = spec.control_period_s
        self.n_sub = round(self.dt_s / self.world.timestep_s)
        self.pin = RobotModel.for_robot(robot)
        self.q0 = self.world.q_rad
        self.drive = drive
        m = self.model
        self.robot_geom = np.zeros(m.ngeom, dtype=bool)
        self.robot_geom[self.world.robot_geom_ids] = True
        self.human_of = np.full(m.ngeom, -1)
        for g in range(m.ngeom):
            name = m.geom(g).name
            if name.startswith("human") and m.geom_contype[g] != 0:
                self.human_of[g] = int(name[5:name.index("/")])
        if robot == "kr5":
            self.servos = [m.actuator(f"actuator{i + 1}").id for i in range(6)]
            self.dampers = [m.actuator(f"damping{i + 1}").id for i in range(6)
                            if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                 f"damping{i + 1}") >= 0]
        self._wrench = np.zeros(6)
        self.t: list[float] = []
        self.contact: list[np.ndarray] = []
        self.sensed: list[np.ndarray] = []

    def _control(self) -> None:
        d = self.data
        if self.robot == "kr5":
            qdot = np.zeros(6) if self.drive is None else self.drive(self, float(d.time))
            d.ctrl[:] = 0.0
            d.ctrl[self.servos] = qdot
            if self.dampers:
                d.ctrl[self.dampers] = qdot
            return
        q, v = self.world.q_rad, self.world.q_dot_rad_s
        w = 2.0 * np.pi * LWR4_HOLD_HZ
        d.ctrl[:] = self.pin.gravity(q) + self.pin.mass_matrix(q) @ (
            w * w * (self.q0 - q) - 1.4 * w * v)

    def contact_force_n(self, human: int) -> np.ndarray:
        """The force a person applies to the robot now (world, N; ``mj_contactForce``)."""
        m, d = self.model, self.data
        total = np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self.robot_geom[g1] and self.human_of[g2] == human:
                sign = -1.0
            elif self.robot_geom[g2] and self.human_of[g1] == human:
                sign = 1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, self._wrench)
            total += sign * (c.frame.reshape(3, 3).T @ self._wrench[:3])
        return total

    def sensed_force_n(self) -> np.ndarray:
        """The force the outside applies to the robot's end (world, N) from the robot's own
        sensors (module docstring), the tool's weight taken out."""
        m, d = self.model, self.data
        tool = m.body("tool").id
        if self.robot == "kr5":
            adr = m.sensor("ft_force").adr[0]
            R = d.site_xmat[m.site("ft_sensor").id].reshape(3, 3)
            return m.body_subtreemass[tool] * -m.opt.gravity - R @ d.sensordata[adr:adr + 3]
        tau = np.array([d.sensordata[m.sensor(f"joint{i + 1}_torque").adr[0] + 2]
                        for i in range(7)])
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, tool)
        J = np.vstack([jp, jr])[:, :7]
        wrench, *_ = np.linalg.lstsq(J.T, -(tau - self.pin.gravity(self.world.q_rad)),
                                     rcond=None)
        return wrench[:3]

    def run(self, human: int = 0) -> StillRobot:
        d = self.data
        while d.time < self.duration_s - 1e-9:
            self.runner.before_step(self.model, d, float(d.time), self.dt_s)
            self._control()
            self.world.step(self.n_sub)
            self.t.append(float(d.time))
            self.contact.append(self.contact_force_n(human))
            self.sensed.append(self.sensed_force_n())
        return self


def _plateau_errors(rig: StillRobot, direction: np.ndarray, force_n: float, t0: float,
                    t1: float) -> dict[str, float]:
    t = np.array(rig.t)
    sel = (t > t0) & (t < t1)
    along = np.array(rig.contact)[sel] @ direction
    sensed = np.array(rig.sensed)[sel] @ direction
    return {
        "delivered_contact_n": float(np.mean(along)),
        "delivered_sensor_n": float(np.mean(sensed)),
        "worst_error_contact": float(np.max(np.abs(along - force_n)) / force_n),
        "worst_error_sensor": float(np.max(np.abs(sensed - force_n)) / force_n),
    }


def _refusal(error: ValueError) -> dict[str, Any]:
    text = str(error)
    return {"status": "refused", "refused_argument": text.split(":", 1)[0],
            "note": text[:300]}


# -- the jobs -------------------------------------------------------------------------------------


def push_job(job: dict[str, Any]) -> dict[str, Any]:
    """A soft push (or a hit's hold) on a still robot (module docstring)."""
    from phri_envs.humans import Hit, SoftPush
    from phri_envs.humans.behaviours import HOLD_RAMP_S

    robot, name, force = job["robot"], job["direction"], float(job["force_n"])
    direction = PUSH_DIRECTIONS[robot].get(name)
    base = {"kind": job["kind"], "robot": robot, "human": 0, "direction": name,
            "request": force, "target": "tool"}
    if job["kind"] == "push":
        event: Any = SoftPush(t_start_s=0.0, duration_s=2.0, force_n=force,
                              direction=direction, ramp_s=0.4, walk_s=1.0, reach_s=0.8,
                              return_to_rest=False)
    else:
        event = Hit(t_start_s=0.0, target="tool", speed_m_s=0.5, direction=direction,
                    hold_s=2.0, hold_force_n=force, walk_s=1.0, reach_s=0.8,
                    return_to_rest=False)
    try:
        rig = StillRobot(robot, [event], event.nominal_end_s + 3.0)  # walks may run long
    except ValueError as error:
        return _row(**base, **_refusal(error))
    rig.run()
    label = rig.runner.labels()[0]
    if label.contact_start_s is None:
        return _row(**base, status="no_contact")
    d = np.asarray(label.direction)
    start = label.contact_start_s
    if job["kind"] == "push":
        t0, t1 = start + event.ramp_s + 0.1, start + event.duration_s - event.ramp_s - 0.1
    else:
        t0, t1 = start + HOLD_RAMP_S + 0.4, start + event.hold_s - HOLD_RAMP_S - 0.1
    errors = _plateau_errors(rig, d, force, t0, t1)
    return _row(**base, status="served", first_bodies=",".join(label.robot_bodies),
                on_target=float(not label.missed_target), note=label.plan_note, **errors)


def brace_job(job: dict[str, Any]) -> dict[str, Any]:
    """A block braced against the KR5 driving its tool into the hand (module docstring)."""
    from phri_envs.humans import Block

    max_force = float(job["force_n"])
    probe = StillRobot("kr5", [], 0.1)
    point = probe.data.site("tool_handle").xpos + np.array([0.06, 0.0, 0.0])
    block = Block(t_start_s=0.0, duration_s=6.0, point_m=tuple(point), max_force_n=max_force,
                  walk_s=1.0, reach_s=0.8, return_to_rest=False)
    state: dict[str, float] = {}

    def drive(rig: StillRobot, t: float) -> np.ndarray:
        runtime = rig.runner._people[0].current
        if runtime is None or runtime.phase != "contact":
            return np.zeros(6)
        state.setdefault("t0", t)
        speed = 0.03 if t - state["t0"] < 4.0 else 0.0
        J = rig.pin.frame_jacobian(rig.world.q_rad, "tool_handle")[:3]
        return np.linalg.pinv(J) @ np.array([speed, 0.0, 0.0])

    rig = StillRobot("kr5", [block], block.nominal_end_s + 1.0, drive=drive).run()
    t = np.array(rig.t)
    along = -np.array(rig.contact)[:, 0]
    late = (t > state["t0"] + 3.0) & (t < state["t0"] + 4.0)
    return _row(kind="brace", robot="kr5", human=0, target="path", direction="+x (robot)",
                request=max_force, status="served",
                delivered_contact_n=float(np.mean(along[late])),
                worst_error_contact=float(np.max(np.abs(along[late] - max_force)) / max_force),
                note="contact force once saturated; the peak while pushing: "
                     f"{float(np.max(along)):.1f} N")


def strike_job(job: dict[str, Any]) -> dict[str, Any]:
    """A hit on the robot running its task under its paper controller (module docstring):
    the episode runs to the strike's first contact (or the event's end)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401  (registers the ids)
    from phri_envs.control import paper_policy
    from phri_envs.humans import Hit, Scenario
    from phri_envs.robots.registry import get_robot

    robot, human, target = job["robot"], int(job["human"]), job["target"]
    speed, seed = float(job["speed_m_s"]), int(job["seed"])
    direction = job["direction"]
    base = {"kind": "strike", "robot": robot, "human": human, "target": target,
            "direction": "default" if direction is None else str(direction),
            "request": speed, "seed": seed}
    # The seed moves the contact through the robot's task cycle (about 4 s on both).
    t_contact = 2.6 + 4.0 * float(np.random.default_rng(seed).uniform())
    hit = Hit.striking_at(t_contact, target=target, speed_m_s=speed, human=human,
                          direction=direction, walk_s=1.0, reach_s=0.8, return_to_rest=False)
    # The walk may take longer than its nominal time (the stance moves with the robot).
    scenario = Scenario(events=[hit], duration_s=hit.nominal_end_s + 4.0, name="strike",
                        robot=robot)
    spec = get_robot(robot)
    # Distance sensing from the geometry (the depth pipeline's noise is not what is measured).
    kwargs = {"distance_sensing": "oracle"} if spec.d_max_m is not None else {}
    try:
        env = gym.make(spec.env_id, scenario=scenario, **kwargs)
        obs, _ = env.reset(seed=seed)
    except ValueError as error:
        return _row(**base, **_refusal(error))
    policy = paper_policy(env.unwrapped)
    runner = env.unwrapped.runner
    while True:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        label = runner.labels()[0]
        if label.contact_start_s is not None or label.finished or terminated or truncated:
            break
    env.close()
    missed = label.missed_target
    on_target = float(label.contact_start_s is not None and missed is False)
    return _row(**base, status="served" if label.contact_start_s is not None else "no_contact",
                first_bodies=",".join(sorted(runner._records[0].first_contact_bodies or ())),
                on_target=on_target, note=label.plan_note)


def jobs(options: SuiteOptions) -> list[dict[str, Any]]:
    """The grid (module docstring)."""
    out: list[dict[str, Any]] = []
    if options.quick:
        pushes = {"kr5": ("toward", "down", "up", "away"), "lwr4": ("toward", "down")}
        forces: tuple[float, ...] = (20.0,)
        holds: tuple[float, ...] = ()
        braces: tuple[float, ...] = (30.0,)
        strike_seeds = (0, 1, 2)
        strikes = [("kr5", 0, "tool", 1.0, None), ("kr5", 1, "link4", 1.0, None),
                   ("lwr4", 0, "tool", 1.0, None)]
    else:
        pushes = {robot: tuple(grid) for robot, grid in PUSH_DIRECTIONS.items()}
        forces = (10.0, 40.0)
        holds = (20.0, 40.0)
        braces = (20.0, 40.0)
        strike_seeds = tuple(options.seeds)
        strikes = [(robot, human, target, speed, None)
                   for robot, people in STRIKE_TARGETS.items()
                   for human, targets in people.items() for target in targets
                   for speed in (0.5, 1.0, 1.8)]
        strikes += [("kr5", 0, "tool", 1.0, (-1.0, 0.0, -0.3)),
                    ("kr5", 1, "link3", 1.0, (0.0, -1.0, 0.0)),
                    ("lwr4", 1, "link4", 1.0, (0.0, -1.0, 0.0))]
    for robot, names in pushes.items():
        for name in names:
            for force in forces:
                out.append({"fn": "push", "kind": "push", "robot": robot, "direction": name,
                            "force_n": force})
            for force in holds:
                out.append({"fn": "push", "kind": "hold", "robot": robot, "direction": name,
                            "force_n": force})
    for force in braces:
        out.append({"fn": "brace", "force_n": force})
    for robot, human, target, speed, direction in strikes:
        for seed in strike_seeds:
            out.append({"fn": "strike", "robot": robot, "human": human, "target": target,
                        "speed_m_s": speed, "direction": direction, "seed": seed})
    return out


def episode(job: dict[str, Any]) -> dict[str, Any]:
    """One job of :func:`jobs` (a process-pool worker's entry point)."""
    return {"push": push_job, "brace": brace_job, "strike": strike_job}[job["fn"]](job)


def _fmt(x: float, digits: int = 2) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def _summary(rows: list[dict[str, Any]]) -> str:
    lines = ["## behaviours: every scripted behaviour does what it is asked, or refuses", ""]
    forces = [r for r in rows if r["kind"] in ("push", "hold", "brace")]
    lines += ["Force requests (a still robot; delivered along the direction on the plateau, "
              f"target within {FORCE_TOLERANCE:.0%}):", "",
              "| kind | robot | direction | requested (N) | status | contact (N) | worst "
              "error | sensor (N) | worst error |", "|---|---|---|---|---|---|---|---|---|"]
    for r in forces:
        if r["status"] == "refused":
            lines.append(f"| {r['kind']} | {r['robot']} | {r['direction']} | "
                         f"{r['request']:g} | refused ({r['refused_argument']}) | | | | |")
            continue
        lines.append(
            f"| {r['kind']} | {r['robot']} | {r['direction']} | {r['request']:g} | "
            f"{r['status']} | {_fmt(r['delivered_contact_n'], 1)} | "
            f"{_fmt(100 * r['worst_error_contact'], 1)} % | "
            f"{_fmt(r['delivered_sensor_n'], 1)} | {_fmt(100 * r['worst_error_sensor'], 1)} % |")
    served = [r for r in forces if r["status"] == "served"]
    within = sum(1 for r in served if r["worst_error_contact"] < FORCE_TOLERANCE and (
        not math.isfinite(r["worst_error_sensor"]) or r["worst_error_sensor"] < FORCE_TOLERANCE))
    lines += ["", f"Served force requests within {FORCE_TOLERANCE:.0%} everywhere on the "
              f"plateau: {within} of {len(served)}; refused before the first step: "
              f"{sum(1 for r in forces if r['status'] == 'refused')}.", ""]
    strikes = [r for r in rows if r["kind"] == "strike"]
    if strikes:
        groups: dict[tuple, list[dict[str, Any]]] = {}
        for r in strikes:
            key = (r["robot"], r["human"], r["target"], r["request"], r["direction"])
            groups.setdefault(key, []).append(r)
        lines += [f"Strikes on the robot running its task (first contact on the target, target "
                  f">= {AIM_TARGET:.0%}):", "",
                  "| robot | human | target | speed (m/s) | direction | strikes | on target | "
                  "first contacts elsewhere |", "|---|---|---|---|---|---|---|---|"]
        total = hits = 0
        for (robot, human, target, speed, direction), group in groups.items():
            if group[0]["status"] == "refused":
                lines.append(f"| {robot} | {human} | {target} | {speed:g} | {direction} | "
                             f"refused ({group[0]['refused_argument']}) | | |")
                continue
            on = sum(1 for r in group if r["on_target"] == 1.0)
            total += len(group)
            hits += on
            elsewhere = sorted({r["first_bodies"] or "none" for r in group
                                if r["on_target"] != 1.0})
            lines.append(f"| {robot} | {human} | {target} | {speed:g} | {direction} | "
                         f"{len(group)} | {on / len(group):.0%} | {', '.join(elsewhere)} |")
        lines += ["", f"All strikes: {hits} of {total} on target "
                  f"({hits / max(total, 1):.1%})."]
    return "\n".join(lines) + "\n"


def run(options: SuiteOptions) -> SuiteResult:
    """Run the grid (module docstring) and tabulate it."""
    todo = jobs(options)
    rows = parallel_map(episode, todo, options.workers, desc="behaviours")
    return SuiteResult(name="behaviours", rows=rows, summary_md=_summary(rows),
                       figures=[], data={"force_tolerance": FORCE_TOLERANCE,
                                         "aim_target": AIM_TARGET})


__all__ = ["episode", "jobs", "run"]
