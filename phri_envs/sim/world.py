"""The simulated world: one MuJoCo model and data, stepped at the physics rate.

A ``World`` loads a robot scene (robot, table, floor and humans attached with prefixes
``human0/``, ``human1/``), tunes each human contact to the robot it meets, and offers named
handles to the robot's joints, actuators and sensors. It knows nothing of policies, scenarios
or metrics, nor of which robot it holds beyond the file and the names it is given
(``phri_envs.robots.registry.RobotSpec.make_world`` gives them); robots/ reads and writes
through it, humans/ moves its mocap targets, metrics/ reads its contacts.

Contact stiffness. The human model carries, per geom, the stiffness of its ISO/TS 15066
region against a rigid, fixed link (MuJoCo's ``solref`` stiffness is per unit effective
mass, k = K / m_eff; ``sim/contact_model.py``). Against a moving robot the ISO two-body
model uses the reduced mass mu = (1/m_H + 1/m_R)^-1 with the robot's effective mass
m_R = M/2 + m_L (M its moving mass, m_L its payload). ``World`` recomputes every human
geom's ``solref`` with that mu, taking M and m_L from the compiled robot, so a transient
contact on a region transfers the region's ISO energy at the region's ISO spring constant.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from phri_envs.core import iso_ts15066
from phri_envs.sim.contact_model import contact_solref
from phri_envs.sim.limb_springs import LimbSprings
from phri_envs.sim.substeps import SubstepRecord, Substeps, add_substep_sensors

#: The robot's root body in every scene (its subtree is the robot).
ROBOT_ROOT_BODY = "base"
#: The flange site: the bodies beyond its body are the robot's payload and end effector.
FLANGE_SITE = "flange"


@dataclass(frozen=True)
class RobotMasses:
    """Masses that set ISO/TS 15066's robot effective mass m_R = M/2 + m_L.

    Attributes:
        moving_mass_kg: M, the links that move (``link1`` ... ``linkN``).
        payload_kg: m_L, sensor and tool carried by the last link.
    """

    moving_mass_kg: float
    payload_kg: float

    @property
    def effective_mass_kg(self) -> float:
        """m_R = M/2 + m_L (ISO/TS 15066 Annex A)."""
        return iso_ts15066.robot_effective_mass_kg(self.moving_mass_kg, self.payload_kg)


SLEEP_TOLERANCE = 1e-4
"""Velocity below which MuJoCo may put a resting human segment to sleep (m/s, rad/s times
the dof's length scale): a tenth of MuJoCo's default, so a segment sleeps only when it has
settled (an estimate; ``assets/human/README.md`` gives the measured effect)."""


class World:
    """One MuJoCo model and its data, built from a robot scene.

    Human segments hang on joint springs toward their mocap targets
    (``phri_envs.sim.limb_springs``): :meth:`step` (and :meth:`prepare_physics`) sets the
    springs' rest pose on the targets once, before the physics substeps, which then run in
    one MuJoCo call.

    Sleeping humans (``sleep=True``, what the envs use). A person at rest out of reach
    costs physics too (9 segments, 54 dofs). With MuJoCo's body sleeping enabled, a segment
    whose velocity has stayed below :data:`SLEEP_TOLERANCE` for ``mujoco.mjMINAWAKE`` steps
    is put to sleep by MuJoCo (its velocity zeroed, its dynamics skipped) and woken by
    MuJoCo when an awake body (the robot) touches it or when its ``qpos``, ``qvel`` or
    ``xfrc_applied`` are written, and by the spring sync when its target moved (its
    ``qvel`` nudged by ``mujoco.mjMINVAL``, MuJoCo's own wake-on-perturbation). Nothing of
    this runs per substep. The robot never sleeps (actuated trees are excluded by MuJoCo).

    Recorded substeps (``control_dt_s`` given, what the envs use): the scene gets the sensors
    of ``phri_envs.sim.substeps`` with a history of ``frame_skip`` samples, so that the 1 kHz
    ground truth of a control step (contacts, impacts, the F/T samples) is recorded by MuJoCo
    during the step's single ``mj_step`` call; :meth:`substeps` reads it back.

    Args:
        scene_path: the scene file (a robot's: ``RobotSpec.scene_path``).
        joint_names: the robot's joints; None: every joint named ``joint<i>``.
        payload_bodies: the bodies of ISO/TS 15066's payload m_L; None: the bodies beyond
            the flange (:func:`bodies_beyond_site`).
        sleep: let resting human segments sleep (above).
        control_dt_s: the control period (s), a positive multiple of the physics step:
            record its substeps (above). None: no recording.
        name: the robot's registry name, for messages.

    Attributes:
        model, data: the MuJoCo model and data.
        name: the robot's name (as given).
        joint_names: robot joints ``joint1`` ... ``jointN``.
        n_humans: humans attached to the scene (bodies with prefix ``human<k>/``).
        masses: the robot's moving mass and payload.
        springs: the human segments' limb springs.
        frame_skip: physics steps per control period (1 without ``control_dt_s``).
        record: the substeps' reader, or None without recording.
    """

    def __init__(self, scene_path: str | Path, *, joint_names: Sequence[str] | None = None,
                 payload_bodies: Sequence[str] | None = None, sleep: bool = False,
                 name: str = "", control_dt_s: float | None = None) -> None:
        path = Path(scene_path)
        if not path.is_file():
            raise ValueError(f"scene_path: no such file {path}")
        self.name = name
        spec = mujoco.MjSpec.from_file(str(path))
        self.model = spec.compile()
        if joint_names is None:
            joint_names = [name for i in range(self.model.njnt)
                           if (name := self.model.joint(i).name).startswith("joint")]
        self.joint_names = tuple(joint_names)
        self.frame_skip = 1
        if control_dt_s is not None:
            physics_dt = float(self.model.opt.timestep)
            frame_skip = round(control_dt_s / physics_dt)
            if frame_skip < 1 or abs(frame_skip * physics_dt - control_dt_s) > 1e-9:
                raise ValueError(
                    f"control_dt_s: must be a positive multiple of the physics step "
                    f"{physics_dt} s, got {control_dt_s}"
                )
            self.frame_skip = frame_skip
            add_substep_sensors(spec, ROBOT_ROOT_BODY, self._collision_bodies(),
                                self._human_collision_geoms(), list(self.joint_names),
                                frame_skip)
            self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.payload_bodies = (bodies_beyond_site(self.model, FLANGE_SITE)
                               if payload_bodies is None else tuple(payload_bodies))
        self.qpos_adr = np.array([self.model.joint(n).qposadr[0] for n in self.joint_names])
        self.dof_adr = np.array([self.model.joint(n).dofadr[0] for n in self.joint_names])
        self.n_humans = sum(
            1 for k in range(8) if _has_body(self.model, f"human{k}/hand_right")
        )
        self.masses = self._robot_masses()
        self._tune_human_contacts()
        self.home_key = self.model.key("home").id
        collides = self.model.geom_contype != 0
        names = [self.model.geom(i).name for i in range(self.model.ngeom)]
        self.human_geom_ids = np.array(
            [i for i in range(self.model.ngeom) if collides[i] and names[i].startswith("human")]
        )
        robot_bodies = {self.model.body(n).id for n in self._robot_body_names()}
        self.robot_geom_ids = np.array(
            [
                i
                for i in range(self.model.ngeom)
                if collides[i] and self.model.geom_bodyid[i] in robot_bodies
            ]
        )
        self.springs = LimbSprings(self.model)
        self.sleep = sleep
        if sleep:
            self.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
            self.model.opt.sleep_tolerance = SLEEP_TOLERANCE
        self.record = (SubstepRecord(self.model, self.joint_names)
                       if control_dt_s is not None else None)
        self._last_n_substeps = 0
        self.step_hook: Callable[[World, int], None] | None = None
        """When set (``phri_envs.envs.vector``), :meth:`step` hands the substeps to it (after
        ``prepare_physics``) instead of calling ``mj_step``: ``hook(world, n_substeps)``."""
        self._torque_index: np.ndarray | None = None

    # -- lifecycle ----------------------------------------------------------------------

    def reset(self) -> None:
        """Reset to the ``home`` keyframe (robot) and the humans' rest poses."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.home_key)
        self.springs.forget()
        self.springs.sync(self.model, self.data, wake=False)
        mujoco.mj_forward(self.model, self.data)

    def step(
        self,
        n_substeps: int = 1,
        after_substep: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    ) -> None:
        """Advance the physics by ``n_substeps`` steps of ``model.opt.timestep``.

        The springs' rest pose is set on the targets first (:meth:`prepare_physics`); the
        substeps then run in one MuJoCo call.

        Args:
            n_substeps: physics steps to take.
            after_substep: for tests and diagnostics: called with (model, data) after every
                physics step (then the steps run one MuJoCo call each); it must not write to
                ``data``.
        """
        model, data = self.model, self.data
        self.prepare_physics()
        self._last_n_substeps = n_substeps
        if after_substep is None:
            if self.step_hook is not None:
                self.step_hook(self, n_substeps)
            else:
                mujoco.mj_step(model, data, nstep=n_substeps)
            return
        for _ in range(n_substeps):
            mujoco.mj_step(model, data)
            after_substep(model, data)

    def substeps(self) -> Substeps:
        """The substeps of the last :meth:`step` as MuJoCo recorded them.

        Raises:
            RuntimeError: the world does not record, no step was taken, or the last step
                was longer than the record (``frame_skip`` substeps).
        """
        if self.record is None:
            raise RuntimeError("World.substeps: this world does not record (control_dt_s)")
        n = self._last_n_substeps
        if not 1 <= n <= self.record.n_samples:
            raise RuntimeError(f"World.substeps: the last step took {n} substeps; the record "
                               f"holds 1 to {self.record.n_samples}")
        return self.record.read(self.data, n)

    def __getstate__(self) -> dict:
        """Pickled without its step hook (a vector env's, which stays behind)."""
        state = self.__dict__.copy()
        state["step_hook"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        """Unpickle, then restore the sleep counters ``MjData``'s pickle drops."""
        self.__dict__.update(state)
        restore_sleep_counters(self.model, self.data)

    # -- limb springs and sleeping humans (class docstring) -----------------------------

    def prepare_physics(self) -> None:
        """Set the limb springs on their targets and wake the sleeping segments whose target
        moved (``step`` calls it; call it before a bare ``mj_step``)."""
        self.springs.sync(self.model, self.data, wake=self.sleep)

    def wake_all(self) -> None:
        """Nudge every sleeping human segment awake."""
        data = self.data
        for frame in self.springs.frames:
            if data.tree_asleep[self.model.body_treeid[frame.body]] >= 0:
                data.qvel[frame.dof_adr] = mujoco.mjMINVAL

    @property
    def timestep_s(self) -> float:
        """Physics step (s)."""
        return float(self.model.opt.timestep)

    # -- robot state --------------------------------------------------------------------

    @property
    def q_rad(self) -> np.ndarray:
        """Robot joint positions (rad), a copy."""
        return self.data.qpos[self.qpos_adr].copy()

    @property
    def q_dot_rad_s(self) -> np.ndarray:
        """Robot joint velocities (rad/s), a copy."""
        return self.data.qvel[self.dof_adr].copy()

    def joint_torques_measured_nm(self) -> np.ndarray:
        """Readings of the joint torque sensors ``<joint>_torque`` along each joint axis (N m).

        A 3-axis MuJoCo ``torque`` sensor on a site whose z axis is the joint axis gives the
        torque the parent link exerts on the child about that axis (what a strain gauge in the
        joint output measures); a 1-axis sensor is read as is.
        """
        index = self._torque_index
        if index is None:
            # sensordata entry of each reading (z of a 3-axis sensor), found once by name.
            entries = []
            for joint in self.joint_names:
                sensor = self.model.sensor(f"{joint}_torque")
                entries.append(int(sensor.adr[0]) + (2 if int(sensor.dim[0]) == 3 else 0))
            index = self._torque_index = np.array(entries, dtype=np.int64)
        return self.data.sensordata[index]

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far, by warning type name (empty when there are none)."""
        numbers = self.data.warning.number  # one array read: iterating the structs is slow
        if not numbers.any():
            return {}
        return {mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(numbers) if n > 0}

    # -- construction -------------------------------------------------------------------

    def _robot_body_names(self) -> list[str]:
        """The robot's bodies: the subtree of ``base`` (links and payload)."""
        return [self.model.body(b).name for b in robot_body_ids(self.model)]

    def _collision_bodies(self) -> list[str]:
        """The robot's bodies that carry a collision geom."""
        m = self.model
        colliding = {int(m.geom_bodyid[g]) for g in range(m.ngeom) if m.geom_contype[g] != 0}
        return [m.body(b).name for b in robot_body_ids(m) if b in colliding]

    def _human_collision_geoms(self) -> list[str]:
        m = self.model
        return [name for g in range(m.ngeom)
                if (name := m.geom(g).name).startswith("human") and m.geom_contype[g] != 0]

    def _robot_masses(self) -> RobotMasses:
        """M: the bodies that carry the joints (the links); m_L: the payload bodies."""
        moving = sum(
            float(self.model.body(int(self.model.jnt_bodyid[self.model.joint(j).id])).mass[0])
            for j in self.joint_names
        )
        payload = sum(float(self.model.body(name).mass[0]) for name in self.payload_bodies)
        return RobotMasses(moving_mass_kg=moving, payload_kg=payload)

    def _tune_human_contacts(self) -> None:
        """Set every human collision geom's solref for the reduced mass against this robot."""
        m_r = self.masses.effective_mass_kg
        for i in range(self.model.ngeom):
            name = self.model.geom(i).name
            if not name.startswith("human") or self.model.geom_contype[i] == 0:
                continue
            region = iso_ts15066.BODY_REGIONS[iso_ts15066.region_of_geom(name)]
            mu = iso_ts15066.reduced_mass_kg(region.effective_mass_kg, m_r)
            self.model.geom_solref[i] = contact_solref(region, mu)


def restore_sleep_counters(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Recompute ``ntree_awake``, ``nbody_awake``, ``nparent_awake`` and ``nv_awake`` from
    the sleep arrays (``tree_awake``, ``body_awake``).

    MuJoCo 4.0.1's ``MjData`` pickle keeps the arrays but not these counts, and a copy with
    the counts of a fully awake model but sleeping trees would step differently from the
    original (``tests/test_determinism.py``).
    """
    asleep = int(mujoco.mjtSleepState.mjS_ASLEEP)
    awake = int(mujoco.mjtSleepState.mjS_AWAKE)
    body_awake = data.body_awake
    data.ntree_awake = int(np.count_nonzero(data.tree_awake))
    data.nbody_awake = int(np.count_nonzero(body_awake != asleep))
    data.nparent_awake = int(np.count_nonzero(body_awake[model.body_parentid[1:]] != asleep))
    dof_body = model.dof_bodyid
    data.nv_awake = int(np.count_nonzero(
        (model.body_treeid[dof_body] >= 0) & (body_awake[dof_body] == awake)))


def robot_body_ids(model: mujoco.MjModel, root: str = ROBOT_ROOT_BODY) -> list[int]:
    """Ids of the robot's bodies: ``root`` and every body below it (the robot's subtree;
    the humans and the scene's static geoms are other trees)."""
    root_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root)
    if root_id < 0:
        raise ValueError(f"model: no robot root body {root!r}")
    inside = {root_id}
    for body in range(root_id + 1, model.nbody):  # MuJoCo numbers parents before children
        if int(model.body_parentid[body]) in inside:
            inside.add(body)
    return sorted(inside)


def bodies_beyond_site(model: mujoco.MjModel, site: str = FLANGE_SITE) -> tuple[str, ...]:
    """Names of the bodies below the body that carries ``site``: beyond the flange, the
    robot's payload and end effector (``RobotSpec.end_effector_bodies`` is this set for the
    shipped robots: ``tests/test_robot_registry.py``). Empty without such a site."""
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        return ()
    holder = int(model.site_bodyid[site_id])
    inside = {holder}
    names = []
    for body in range(holder + 1, model.nbody):
        if int(model.body_parentid[body]) in inside:
            inside.add(body)
            names.append(model.body(body).name)
    return tuple(names)


def _has_body(model: mujoco.MjModel, name: str) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0
