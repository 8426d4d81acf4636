"""The physics substeps of a control step, recorded by MuJoCo: the 1 kHz signals, no Python.

``World(..., control_dt_s=...)`` (``n`` substeps per control step) adds the sensors below
to its scene, each with a history of ``n`` samples (MJCF ``nsample``): every ``mj_step``
appends each sensor's reading to its
ring buffer (``MjData.history``), so after ``World.step(k)``, ``k <= n``, the last ``k``
samples of every one of them are that call's substeps, in order, taken in one MuJoCo call.
:class:`SubstepRecord` reads them back as arrays (:class:`Substeps`), lazily: a step
without a robot-human contact costs one small gather.

Sensors added (names, all of them with the history; a sensor reads the state at the start
of its substep, like ``MjData`` after ``mj_step``):

- ``gt/contact``: MuJoCo ``contact``, ``subtree1`` = the robot's root body, ``data="found"``:
  the number of the robot's contacts. The robot collides with people only (the scenes'
  collision bits), so it is the number of robot-human contact points.
- ``gt/contact/<human geom>`` for every human collision geom: ``geom1`` = that geom,
  ``subtree2`` = the robot's root, ``num="2"``, ``reduce="maxforce"``,
  ``data="found force pos normal linvel"``: its (up to) two strongest contact points with the
  robot: normal force (the first component of ``force``, contact frame), world position,
  normal from the human geom toward the robot, and the robot's velocity relative to the
  human at the point (contact frame; the first component is the separation speed).
- ``gt/contact/<robot body>`` for every robot body with a collision geom: ``body1`` = that
  body, ``num="2"``, ``reduce="maxforce"``, ``data="found pos"``: which robot body a contact
  point is on, matched by its position (bit for bit the same ``mjContact.pos``).
- ``gt/q/<joint>``, ``gt/qdot/<joint>``: the robot's joint positions and velocities (for the
  robot's kinematics at a substep: eq. (7) of an impact, the onset point in a link's frame).
- ``HISTORY_SENSORS`` of the robot file that exist (the KR5's ``ft_force``, ``ft_torque``).

A sensor of a sleeping segment is not evaluated and repeats its last value (MuJoCo's sleep):
a segment falls asleep only after ``mjMINAWAKE`` steps at rest, not in contact with the
awake robot, so that value is "no contact".

Cost (KR5 scene, MuJoCo 4.1, CPU time, interleaved): with both people awake a 12-substep step
took 320 us with these sensors and 285 without (+12 %), the 46 human geoms' contact sensors
nearly all of it (+30 us; the robot bodies', the joints' and the histories' lengths
did not register); with the people asleep their sensors are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

HISTORY_SENSORS: tuple[str, ...] = ("ft_force", "ft_torque")
"""Sensors of the robot files recorded at every substep when present (the KR5's F/T: the
RSI interface delivers the mean of the cycle's 1 kHz samples)."""

#: Numbers per slot of a human geom's contact sensor: found, force (3), pos (3), normal (3),
#: linvel (3); and of a robot body's: found, pos (3).
HUMAN_SLOT, ROBOT_SLOT = 13, 4
#: Slots (contact points) per human geom, and per robot body.
HUMAN_SLOTS, ROBOT_SLOTS = 2, 2
_BITS = {"found": 0, "force": 1, "pos": 4, "normal": 5, "linvel": 7}


def add_substep_sensors(
    spec: mujoco.MjSpec,
    robot_root: str,
    robot_bodies: list[str],
    human_geoms: list[str],
    robot_joints: list[str],
    n_substeps: int,
) -> None:
    """Add the module docstring's sensors to ``spec``, each with ``n_substeps`` samples."""
    if n_substeps < 1:
        raise ValueError(f"n_substeps: must be >= 1, got {n_substeps}")
    contact = mujoco.mjtSensor.mjSENS_CONTACT
    maxforce = 2  # mjtConDataReduce: none 0, mindist 1, maxforce 2, netforce 3

    def add(name: str, kind: mujoco.mjtSensor) -> mujoco.MjsSensor:
        sensor = spec.add_sensor()
        sensor.name, sensor.type, sensor.nsample = name, kind, n_substeps
        return sensor

    s = add("gt/contact", contact)
    s.objtype, s.objname = mujoco.mjtObj.mjOBJ_XBODY, robot_root
    s.intprm[:3] = [1 << _BITS["found"], 0, 1]
    human_data = sum(1 << _BITS[k] for k in ("found", "force", "pos", "normal", "linvel"))
    for geom in human_geoms:
        s = add(f"gt/contact/{geom}", contact)
        s.objtype, s.objname = mujoco.mjtObj.mjOBJ_GEOM, geom
        s.reftype, s.refname = mujoco.mjtObj.mjOBJ_XBODY, robot_root
        s.intprm[:3] = [human_data, maxforce, HUMAN_SLOTS]
    robot_data = (1 << _BITS["found"]) | (1 << _BITS["pos"])
    for body in robot_bodies:
        s = add(f"gt/contact/{body}", contact)
        s.objtype, s.objname = mujoco.mjtObj.mjOBJ_BODY, body
        s.intprm[:3] = [robot_data, maxforce, ROBOT_SLOTS]
    for joint in robot_joints:
        for prefix, kind in (("gt/q/", mujoco.mjtSensor.mjSENS_JOINTPOS),
                             ("gt/qdot/", mujoco.mjtSensor.mjSENS_JOINTVEL)):
            s = add(prefix + joint, kind)
            s.objtype, s.objname = mujoco.mjtObj.mjOBJ_JOINT, joint
    for sensor in spec.sensors:
        if sensor.name in HISTORY_SENSORS:
            sensor.nsample = n_substeps


@dataclass(frozen=True)
class _Block:
    """Where one sensor's ring buffer lies in ``MjData.history``."""

    times: int  # address of its sample times
    values: int  # address of its sample values
    dim: int


class SubstepRecord:
    """Reads the recorded substeps of a model built with :func:`add_substep_sensors`.

    Args:
        model: the compiled model.
        robot_joints: the robot's joint names (the order of :attr:`Substeps.robot_q`).

    Attributes:
        n_samples: the history's length (the most substeps one read covers).
        human_geoms: the human collision geoms with a sensor, in sensor order.
        robot_bodies: the robot bodies with a sensor, in sensor order.
    """

    def __init__(self, model: mujoco.MjModel, robot_joints: tuple[str, ...]) -> None:
        names = [model.sensor(i).name for i in range(model.nsensor)]
        if "gt/contact" not in names:
            raise ValueError("model: no substep sensors (build it with add_substep_sensors)")
        self.model = model
        self.n_samples = int(model.sensor_history[names.index("gt/contact"), 0])
        self._blocks = {n: self._block(model, i) for i, n in enumerate(names)
                        if model.sensor_history[i, 0] == self.n_samples}
        contact = [i for i, n in enumerate(names) if n.startswith("gt/contact/")]
        geom, body = int(mujoco.mjtObj.mjOBJ_GEOM), int(mujoco.mjtObj.mjOBJ_BODY)
        self.human_geoms = np.array(
            [model.sensor_objid[i] for i in contact if model.sensor_objtype[i] == geom],
            dtype=np.int64)
        self.robot_bodies = np.array(
            [model.sensor_objid[i] for i in contact if model.sensor_objtype[i] == body],
            dtype=np.int64)
        human = [self._blocks[f"gt/contact/{model.geom(g).name}"] for g in self.human_geoms]
        robot = [self._blocks[f"gt/contact/{model.body(b).name}"] for b in self.robot_bodies]
        self._human_values = np.array([b.values for b in human], dtype=np.int64)
        self._robot_values = np.array([b.values for b in robot], dtype=np.int64)
        self._any = self._blocks["gt/contact"]
        self.robot_joints = robot_joints
        self._q_values = np.array([self._blocks[f"gt/q/{j}"].values for j in robot_joints],
                                  dtype=np.int64)
        self._qdot_values = np.array([self._blocks[f"gt/qdot/{j}"].values for j in robot_joints],
                                     dtype=np.int64)
        self._robot_qpos = np.array([model.joint(j).qposadr[0] for j in robot_joints])
        self._robot_dof = np.array([model.joint(j).dofadr[0] for j in robot_joints])
        self._scratch: mujoco.MjData | None = None
        self._scratch_key: tuple[int, int] | None = None
        self._reads = 0
        # What every read needs, gathered at once: the sample times, the robot's contact
        # count and the HISTORY_SENSORS, by (cursor, substeps): one NumPy gather per step.
        self._prefetched = [n for n in HISTORY_SENSORS if n in self._blocks]
        self._fast: dict[tuple[int, int], IntArray] = {}

    @staticmethod
    def _block(model: mujoco.MjModel, sensor: int) -> _Block:
        n = int(model.sensor_history[sensor, 0])
        adr = int(model.sensor_historyadr[sensor])
        # MuJoCo's layout per sensor: [.., cursor, n sample times, n samples of dim values].
        return _Block(times=adr + 2, values=adr + 2 + n, dim=int(model.sensor_dim[sensor]))

    def read(self, data: mujoco.MjData, n_substeps: int) -> Substeps:
        """The last ``n_substeps`` substeps (at most :attr:`n_samples`), oldest first."""
        if not 1 <= n_substeps <= self.n_samples:
            raise ValueError(f"n_substeps: must be in [1, {self.n_samples}], got {n_substeps}")
        history = data.history
        cursor = int(history[self._any.times - 1])  # every ring advances together
        index = self._fast.get((cursor, n_substeps))
        if index is None:
            rows = (cursor - n_substeps + 1 + np.arange(n_substeps)) % self.n_samples
            parts = [self._any.times + rows, self._any.values + rows]
            for name in self._prefetched:
                block = self._blocks[name]
                parts.append((block.values + rows[:, None] * block.dim
                              + np.arange(block.dim)).ravel())
            parts.append(rows)  # the rows themselves (an index into nothing: kept here)
            index = self._fast[(cursor, n_substeps)] = np.concatenate(parts)
        n = n_substeps
        values = history[index[:-n]]
        self._reads += 1
        substeps = Substeps(self, history, index[-n:], float(self.model.opt.timestep),
                            self._reads, start_time_s=values[:n], counts=values[n:2 * n])
        offset = 2 * n
        for name in self._prefetched:
            dim = self._blocks[name].dim
            substeps._sensors[name] = values[offset:offset + n * dim].reshape(n, dim)
            offset += n * dim
        return substeps

    def sensor(self, history: FloatArray, rows: IntArray, name: str) -> FloatArray:
        """Samples of a recorded sensor at ``rows`` of its ring: (len(rows), dim)."""
        block = self._blocks[name]
        index = block.values + rows[:, None] * block.dim + np.arange(block.dim)
        return history[index]


@dataclass
class ContactPoints:
    """The robot-human contact points of the recorded substeps (one row each).

    Attributes:
        substep: index of the substep in the read (0 oldest).
        human_geom: the human collision geom.
        robot_body: the robot body it touches (-1 when no robot-body sensor reported a
            point at that position: more than two points on one body).
        force_n: normal force (N).
        force_contact_frame_n: the sensor's contact force (N) in its contact frame: the
            normal force, then the friction along the frame's two tangents (MuJoCo's
            ``data="force"``; the tangents are not recorded: rebuild them as
            ``mju_makeFrame`` does from the normal, see ``baselines.detection_trials``).
        pos_m: contact position (world, m).
        normal_robot_to_human: unit normal from the robot into the human (world).
        separation_m_s: ``n . (v_human - v_robot)`` at the point (negative: closing in).
    """

    substep: IntArray
    human_geom: IntArray
    robot_body: IntArray
    force_n: FloatArray
    force_contact_frame_n: FloatArray
    pos_m: FloatArray
    normal_robot_to_human: FloatArray
    separation_m_s: FloatArray


@dataclass
class Substeps:
    """The substeps of one ``World.step`` (:meth:`SubstepRecord.read`), oldest first."""

    record: SubstepRecord
    history: FloatArray
    rows: IntArray
    timestep_s: float
    read_id: int
    start_time_s: FloatArray
    """``data.time`` at the start of each substep (when its sensors read the state)."""
    counts: FloatArray
    """The number of robot-human contact points of each substep."""
    _points: dict[tuple[int, ...], ContactPoints] = field(default_factory=dict, repr=False)
    _sensors: dict[str, FloatArray] = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Substeps in the read."""
        return len(self.rows)

    @property
    def end_time_s(self) -> FloatArray:
        """``data.time`` after each substep's ``mj_step``."""
        return self.start_time_s + self.timestep_s

    def robot_contacts(self) -> FloatArray:
        """The number of robot-human contact points of each substep."""
        return self.counts

    def sensor(self, name: str) -> FloatArray:
        """Samples of a recorded sensor: (n, dim)."""
        samples = self._sensors.get(name)
        if samples is None:
            samples = self._sensors[name] = self.record.sensor(self.history, self.rows, name)
        return samples

    @property
    def robot_q(self) -> FloatArray:
        """Robot joint positions at the start of each substep: (n, joints)."""
        r = self.record
        return self.history[r._q_values[None, :] + self.rows[:, None]]

    @property
    def robot_qdot(self) -> FloatArray:
        """Robot joint velocities at the start of each substep: (n, joints)."""
        r = self.record
        return self.history[r._qdot_values[None, :] + self.rows[:, None]]

    def contact_points(self, substeps: IntArray | None = None) -> ContactPoints:
        """Every robot-human contact point of the given substeps (default all), ordered by
        substep, then human geom and slot (computed once per set of substeps)."""
        r = self.record
        if substeps is None:
            substeps = np.arange(self.n)
        key = tuple(np.asarray(substeps).tolist())
        cached = self._points.get(key)
        if cached is not None:
            return cached
        rows = np.asarray(self.rows[substeps])
        h = self.history
        # The "found" value of every human geom's slot at those substeps: (geom, step, slot).
        slot_start = (rows * HUMAN_SLOTS * HUMAN_SLOT)[None, :, None] + \
            (np.arange(HUMAN_SLOTS) * HUMAN_SLOT)[None, None, :]
        base = r._human_values[:, None, None] + slot_start
        geom_i, step_i, slot_i = np.nonzero(h[base] > 0.0)
        order = np.lexsort((slot_i, geom_i, step_i))  # by substep, then geom and slot
        geom_i, step_i, slot_i = geom_i[order], step_i[order], slot_i[order]
        # Then the slots found only.
        values = h[base[geom_i, step_i, slot_i][:, None] + np.arange(HUMAN_SLOT)]
        # The robot bodies' slots (found, pos) at the substeps with a point.
        steps = np.unique(step_i)
        robot = h[r._robot_values[:, None, None]
                  + (rows[steps] * ROBOT_SLOTS * ROBOT_SLOT)[None, :, None]
                  + np.arange(ROBOT_SLOTS * ROBOT_SLOT)[None, None, :]]
        robot = robot.reshape(len(r.robot_bodies), len(steps), ROBOT_SLOTS, ROBOT_SLOT)
        body = np.full(len(geom_i), -1, dtype=np.int64)
        for i, (k, pos) in enumerate(zip(np.searchsorted(steps, step_i).tolist(),
                                         values[:, 4:7], strict=True)):
            found = robot[:, k, :, 0] > 0.0
            same = found & np.all(robot[:, k, :, 1:4] == pos, axis=-1)
            hit = np.flatnonzero(same.any(axis=1))
            if hit.size:
                body[i] = r.robot_bodies[hit[0]]
        points = ContactPoints(
            substep=np.asarray(substeps)[step_i],
            human_geom=r.human_geoms[geom_i],
            robot_body=body,
            force_n=values[:, 1].copy(),
            force_contact_frame_n=values[:, 1:4].copy(),
            pos_m=values[:, 4:7].copy(),
            normal_robot_to_human=-values[:, 7:10],
            separation_m_s=values[:, 10].copy(),
        )
        self._points[key] = points
        return points

    def robot_data(self, substep: int) -> mujoco.MjData:
        """A scratch ``MjData`` with the robot's recorded state at the start of ``substep``:
        its kinematics, COM quantities and factorised mass matrix computed (the people
        stand at the model's rest pose in it; they do not enter the robot's M or J)."""
        r = self.record
        key = (self.read_id, int(substep))
        if r._scratch is None:
            # Made on first use, with the model's sleep flag as it is by then (an MjData made
            # before sleep was enabled would count no awake body).
            r._scratch = mujoco.MjData(r.model)
            mujoco.mj_resetData(r.model, r._scratch)
        data = r._scratch
        if r._scratch_key != key:
            data.qpos[r._robot_qpos] = self.robot_q[substep]
            data.qvel[:] = 0.0
            data.qvel[r._robot_dof] = self.robot_qdot[substep]
            mujoco.mj_kinematics(r.model, data)
            mujoco.mj_comPos(r.model, data)
            mujoco.mj_crb(r.model, data)
            mujoco.mj_factorM(r.model, data)
            mujoco.mj_comVel(r.model, data)
            r._scratch_key = key
        return data
