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

    Sleeping humans (``sleep=True``, what the envs use). A person at rest out of reach
    costs as much physics as one at work: 9 free segments, each held by a 6-row weld to its
    mocap target, about 60 % of a KR5 physics step. With MuJoCo's body sleeping enabled, a
    human segment whose velocity has stayed below :data:`SLEEP_TOLERANCE` for
    ``mujoco.mjMINAWAKE`` steps is put to sleep by MuJoCo (its velocity zeroed, its dynamics
    skipped). A weld to a mocap body would wake it at the next step, so ``World.step``
    deactivates the weld of a sleeping segment (it carries no force at rest: gravity is
    compensated and the segment sits on its target) and reactivates it when the segment
    wakes. A segment wakes (a) by MuJoCo, when an awake body (the robot) touches it, or when
    ``qvel``/``xfrc_applied`` of it are written; (b) by ``World.step``, when its mocap
    target or its ``qpos`` changed since it fell asleep (its ``qvel`` is then nudged by
    ``mujoco.mjMINVAL``, MuJoCo's own wake-on-perturbation). With sleep, advance the
    physics through :meth:`step` (a bare ``mj_step`` would not wake a segment whose target
    moved); :meth:`wake_all` restores every weld. The robot never sleeps (actuated trees
    are excluded by MuJoCo).

    Args:
        scene_path: the scene file (a robot's: ``RobotSpec.scene_path``).
        joint_names: the robot's joints; None: every joint named ``joint<i>``.
        payload_bodies: the bodies of ISO/TS 15066's payload m_L; None: the bodies beyond
            the flange (:func:`bodies_beyond_site`).
        sleep: let resting human segments sleep (above).
        name: the robot's registry name, for messages.

    Attributes:
        model, data: the MuJoCo model and data.
        name: the robot's name (as given).
        joint_names: robot joints ``joint1`` ... ``jointN``.
        n_humans: humans attached to the scene (bodies with prefix ``human<k>/``).
        masses: the robot's moving mass and payload.
    """

    def __init__(self, scene_path: str | Path, *, joint_names: Sequence[str] | None = None,
                 payload_bodies: Sequence[str] | None = None, sleep: bool = False,
                 name: str = "") -> None:
        path = Path(scene_path)
        if not path.is_file():
            raise ValueError(f"scene_path: no such file {path}")
        self.name = name
        self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)
        if joint_names is None:
            joint_names = [name for i in range(self.model.njnt)
                           if (name := self.model.joint(i).name).startswith("joint")]
        self.joint_names = tuple(joint_names)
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
        self.sleep = sleep
        self._init_sleep()
        self._torque_index: np.ndarray | None = None

    # -- lifecycle ----------------------------------------------------------------------

    def reset(self) -> None:
        """Reset to the ``home`` keyframe (robot) and the humans' rest poses."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.home_key)
        self._asleep[:] = False  # the reset wakes every tree and restores every weld
        self._n_awake = -1
        mujoco.mj_forward(self.model, self.data)

    def step(
        self,
        n_substeps: int = 1,
        after_substep: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    ) -> None:
        """Advance the physics by ``n_substeps`` steps of ``model.opt.timestep``.

        Args:
            n_substeps: physics steps to take.
            after_substep: called with (model, data) after every physics step, for observers
                that need the 1 kHz signal (contact ground truth); they must not write to
                ``data``. Without one the steps run in a single MuJoCo call.
        """
        model, data = self.model, self.data
        if not self.sleep:
            if after_substep is None:
                mujoco.mj_step(model, data, nstep=n_substeps)
                return
            for _ in range(n_substeps):
                mujoco.mj_step(model, data)
                after_substep(model, data)
            return
        self.prepare_physics()
        for _ in range(n_substeps):
            mujoco.mj_step(model, data)
            if data.ncon or data.ntree_awake != self._n_awake:
                self._sync_sleep()
            if after_substep is not None:
                after_substep(model, data)

    def __setstate__(self, state: dict) -> None:
        """Unpickle, then restore the sleep counters ``MjData``'s pickle drops."""
        self.__dict__.update(state)
        restore_sleep_counters(self.model, self.data)

    # -- sleeping humans (class docstring) -------------------------------------------------

    def _init_sleep(self) -> None:
        m = self.model
        welds = [
            i for i in range(m.neq)
            if m.eq_type[i] == mujoco.mjtEq.mjEQ_WELD
            and m.eq_objtype[i] == mujoco.mjtObj.mjOBJ_BODY
            and m.body_mocapid[m.eq_obj2id[i]] >= 0
            and m.body_treeid[m.eq_obj1id[i]] >= 0
            and m.body_dofnum[m.eq_obj1id[i]] == 6
        ]
        segments = m.eq_obj1id[welds]
        self._weld_eq = np.array(welds, dtype=np.int64)
        self._weld_tree = m.body_treeid[segments].astype(np.int64)
        self._weld_mocap = m.body_mocapid[m.eq_obj2id[welds]].astype(np.int64)
        self._weld_dof = m.body_dofadr[segments].astype(np.int64)
        qpos_adr = m.jnt_qposadr[m.body_jntadr[segments]]
        self._weld_qpos = (qpos_adr[:, None] + np.arange(7)).astype(np.int64)
        self._asleep = np.zeros(len(welds), dtype=bool)
        self._anchor = np.zeros((len(welds), 14))
        self._n_awake = -1
        if self.sleep:
            m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
            m.opt.sleep_tolerance = SLEEP_TOLERANCE

    def _weld_state(self, rows: np.ndarray) -> np.ndarray:
        """Mocap target pose and segment qpos of the given welds, one row of 14 each."""
        d = self.data
        mocap = self._weld_mocap[rows]
        return np.hstack([d.mocap_pos[mocap], d.mocap_quat[mocap],
                          d.qpos[self._weld_qpos[rows]]])

    def _sync_sleep(self) -> None:
        """Welds off for the segments MuJoCo put to sleep, on for those it woke."""
        d = self.data
        self._n_awake = d.ntree_awake
        asleep = d.tree_asleep[self._weld_tree] >= 0
        changed = asleep != self._asleep
        if not changed.any():
            return
        fell = np.flatnonzero(changed & asleep)
        if fell.size:
            self._anchor[fell] = self._weld_state(fell)
        d.eq_active[self._weld_eq[changed]] = ~asleep[changed]
        self._asleep = asleep

    def prepare_physics(self) -> None:
        """Wake the sleeping segments whose target or pose changed (``step`` calls it)."""
        if not self.sleep:
            return
        self._sync_sleep()
        rows = np.flatnonzero(self._asleep)
        if not rows.size:
            return
        moved = np.any(self._weld_state(rows) != self._anchor[rows], axis=1)
        if not moved.any():
            return
        wake = rows[moved]
        d = self.data
        d.eq_active[self._weld_eq[wake]] = 1
        # MuJoCo wakes a sleeping tree whose velocity is not exactly zero.
        d.qvel[self._weld_dof[wake]] = mujoco.mjMINVAL
        self._asleep[wake] = False
        self._n_awake = -1

    def wake_all(self) -> None:
        """Every weld on, every sleeping segment nudged awake (before a bare ``mj_step``)."""
        rows = np.flatnonzero(self._asleep)
        if rows.size:
            self.data.eq_active[self._weld_eq[rows]] = 1
            self.data.qvel[self._weld_dof[rows]] = mujoco.mjMINVAL
            self._asleep[rows] = False
            self._n_awake = -1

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
