"""What a scripted person sees of the robot: its links, where to aim, contacts and distance.

Ground truth read from MuJoCo (a person looks at the robot and feels their own hand; the
robot's controllers never see any of this). Robot elements follow the names of the robot's
spec (``phri_envs.robots.registry.RobotSpec``): the bodies of the subtree of ``base``
(``link1`` ... ``linkN`` and the payload) and the tool body ``tool``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.humans.body import HumanHandles
from phri_envs.robots.registry import RobotSpec, get_robot
from phri_envs.sim.world import robot_body_ids

FloatArray = NDArray[np.float64]

_RAY_START_M = 1.0


@dataclass(frozen=True)
class ContactReading:
    """The contacts between one person and the robot at an instant.

    Attributes:
        active: at least one contact exists.
        force_on_robot_n: the summed force the person applies to the robot (world, N).
        hand_active: whether each hand (by side) touches the robot.
        bodies: names of the robot bodies touched.
        human_geoms: the person's geoms that touch the robot.
    """

    active: bool = False
    force_on_robot_n: FloatArray = field(default_factory=lambda: np.zeros(3))
    hand_active: dict[str, bool] = field(
        default_factory=lambda: {"left": False, "right": False}, hash=False
    )
    bodies: frozenset[str] = frozenset()
    human_geoms: frozenset[int] = frozenset()


class RobotView:
    """The robot of a compiled scene as a person sees it.

    Args:
        model: the compiled scene.
        robot: the robot's spec (or registered name): its tool body and grasp site; None:
            the body ``tool`` and no grasp site (the KR5's T handle site coincides with the
            centre of its handle geom, the aim point then).

    Attributes:
        n_links: number of links ``link1`` ... ``linkN``.
        targets: valid hit targets: ``"tool"`` and ``"link1"`` ... ``"linkN"``.
        body_ids: body ids of the robot (base, links, payload).
        geom_ids: the robot's collision geoms.
        push_compliance_m_per_n: how far the tool gives way along a person's push, per
            newton (m/N; ``RobotSpec.push_compliance_m_per_n``, 0 without a spec).
    """

    def __init__(self, model: mujoco.MjModel, robot: str | RobotSpec | None = None) -> None:
        self.model = model
        spec = get_robot(robot) if robot is not None else None
        n = spec.n_joints if spec is not None else 0
        while spec is None and _body_id(model, f"link{n + 1}") >= 0:
            n += 1
        if n == 0:
            raise ValueError("model: no robot links link1 ... linkN found")
        self.n_links = n
        self.tool_body = spec.tool_body if spec is not None else "tool"
        grasp = spec.grasp_site if spec is not None else None
        self.push_compliance_m_per_n = spec.push_compliance_m_per_n if spec is not None else 0.0
        self._grasp_site = (-1 if grasp is None
                            else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, grasp))
        self.body_ids = np.array(robot_body_ids(model))
        self.body_names = tuple(model.body(int(b)).name for b in self.body_ids)
        self.targets: tuple[str, ...] = ("tool", *(f"link{i + 1}" for i in range(n)))
        collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        in_robot = np.isin(model.geom_bodyid, self.body_ids)
        self.geom_ids = np.flatnonzero(collides & in_robot)
        self.is_robot_geom = np.zeros(model.ngeom, dtype=bool)
        self.is_robot_geom[self.geom_ids] = True
        self._target_geoms: dict[str, FloatArray] = {}
        for target in self.targets:
            body = self._target_body(target)
            self._target_geoms[target] = self.geom_ids[model.geom_bodyid[self.geom_ids] == body]
        self._fromto = np.zeros(6)
        self._wrench = np.zeros(6)
        self._vel6 = np.zeros(6)

    def _target_body(self, target: str) -> int:
        if target == "tool":  # the tool body, or the last link of a robot without one
            tool = _body_id(self.model, self.tool_body)
            return tool if tool >= 0 else _body_id(self.model, f"link{self.n_links}")
        return _body_id(self.model, target)

    def target_body(self, target: str) -> int:
        """Body id of a target (the tool, or the last link of a robot without one)."""
        self.validate_target(target)
        return self._target_body(target)

    def validate_target(self, target: str) -> None:
        """Raise ValueError unless ``target`` names a part of this robot."""
        if target not in self.targets:
            raise ValueError(
                f"target: unknown {target!r} for this robot; valid choices: {list(self.targets)}"
            )

    def target_geoms(self, target: str) -> FloatArray:
        """Collision geom ids of a target."""
        self.validate_target(target)
        return self._target_geoms[target]

    def aim_point(self, data: mujoco.MjData, target: str) -> FloatArray:
        """Where a hand aims on ``target`` (world, m), a copy.

        The tool: the robot's grasp site (``RobotSpec.grasp_site``) if it has one, else the
        centre of the tool's largest collision geom. A link: the centre of its largest
        collision geom.
        """
        if target == "tool" and self._grasp_site >= 0:
            return data.site_xpos[self._grasp_site].copy()
        geoms = self.target_geoms(target)
        largest = geoms[int(np.argmax(self.model.geom_rbound[geoms]))]
        return data.geom_xpos[largest].copy()

    def main_axis(self, data: mujoco.MjData, target: str) -> FloatArray | None:
        """Axis (world unit vector) of a target's largest geom if it is a capsule or a
        cylinder (a link's long axis), else None."""
        geoms = self.target_geoms(target)
        largest = int(geoms[int(np.argmax(self.model.geom_rbound[geoms]))])
        kind = int(self.model.geom_type[largest])
        if kind not in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
            return None
        return data.geom_xmat[largest].reshape(3, 3)[:, 2].copy()

    def surface_depth(
        self, data: mujoco.MjData, target: str, point: FloatArray, direction: FloatArray
    ) -> float:
        """Distance from ``point`` back along ``-direction`` to the target's surface (m).

        A ray cast from ``point - direction * 1 m`` along ``direction`` against the target's
        own collision geoms; 0 if it misses them (the point is not inside the target's
        silhouette along that direction).
        """
        start = np.asarray(point) - _RAY_START_M * np.asarray(direction)
        best = -1.0
        for g in self.target_geoms(target):
            hit = mujoco.mju_rayGeom(
                data.geom_xpos[g],
                data.geom_xmat[g],
                self.model.geom_size[g],
                start,
                np.asarray(direction, dtype=np.float64),
                int(self.model.geom_type[g]),
            )
            if hit >= 0.0 and (best < 0.0 or hit < best):
                best = hit
        return 0.0 if best < 0.0 else max(0.0, _RAY_START_M - best)

    def touch_point(
        self,
        data: mujoco.MjData,
        target: str,
        direction: FloatArray,
        palm_depth_m: float,
        aim: FloatArray | None = None,
    ) -> FloatArray:
        """Where the hand's COM is when its palm, moving along ``direction``, meets ``target``.

        Args:
            direction: unit approach direction (world).
            palm_depth_m: the hand's COM-to-palm-surface depth (m).
            aim: the aim point; :meth:`aim_point` if None.
        """
        p = self.aim_point(data, target) if aim is None else np.asarray(aim)
        depth = self.surface_depth(data, target, p, direction)
        return p - np.asarray(direction) * (depth + palm_depth_m)

    def velocity_at(self, data: mujoco.MjData, target: str, point: FloatArray) -> FloatArray:
        """Velocity (world, m/s) of the target's material point now at ``point`` (world).

        The rigid-body velocity field of the target's body: what a palm resting on it at that
        point is carried along with.
        """
        body = self._target_body(target)
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY, body, self._vel6, 0)
        # mj_objectVelocity gives a body's velocity at its centre of mass (xipos).
        omega, v_com = self._vel6[:3], self._vel6[3:]
        return v_com + np.cross(omega, np.asarray(point) - data.xipos[body])

    def gap_m(self, data: mujoco.MjData, geom: int, target: str, distmax_m: float = 1.0) -> float:
        """Smallest distance from one geom (a hand) to a target's geoms (m, < 0 penetrating)."""
        best = distmax_m
        for g in self.target_geoms(target):
            best = min(
                best,
                mujoco.mj_geomDistance(self.model, data, int(geom), int(g), best, self._fromto),
            )
        return float(best)

    def base_pos(self, data: mujoco.MjData) -> FloatArray:
        """The robot's ``base`` body position (world, m)."""
        return data.xpos[self.body_ids[0]].copy()

    def distance_to(
        self, data: mujoco.MjData, handles: HumanHandles, distmax_m: float = 10.0
    ) -> float:
        """Smallest distance between the robot's and the person's collision geoms (m).

        MuJoCo's narrow phase (``mj_geomDistance``), pairs ordered by a bounding-sphere lower
        bound so that most of them are skipped; negative when penetrating, ``distmax_m`` when
        everything is farther.
        """
        model = self.model
        r_geoms, h_geoms = self.geom_ids, handles.geom_ids
        centres_r = data.geom_xpos[r_geoms]
        centres_h = data.geom_xpos[h_geoms]
        bound = (
            np.linalg.norm(centres_r[:, None, :] - centres_h[None, :, :], axis=2)
            - model.geom_rbound[r_geoms][:, None]
            - model.geom_rbound[h_geoms][None, :]
        )
        order = np.argsort(bound, axis=None)
        best = distmax_m
        n_h = len(h_geoms)
        for flat in order:
            i, j = divmod(int(flat), n_h)
            if bound[i, j] >= best:
                break
            dist = mujoco.mj_geomDistance(
                model, data, int(r_geoms[i]), int(h_geoms[j]), best, self._fromto
            )
            best = min(best, dist)
        return float(best)

    def contacts(
        self, data: mujoco.MjData, is_human: NDArray[np.bool_], hand_geoms: dict[str, int]
    ) -> ContactReading:
        """The person's contacts with the robot now (``mj_contactForce``).

        Args:
            is_human: mask over geoms, True for this person's collision geoms.
            hand_geoms: the person's hand geom per side.
        """
        ncon = data.ncon
        if ncon == 0:
            return ContactReading()
        g1 = data.contact.geom1[:ncon]
        g2 = data.contact.geom2[:ncon]
        human_first = is_human[g1] & self.is_robot_geom[g2]
        human_second = is_human[g2] & self.is_robot_geom[g1]
        idx = np.flatnonzero(human_first | human_second)
        if idx.size == 0:
            return ContactReading()
        total = np.zeros(3)
        hands = {side: False for side in hand_geoms}
        bodies: set[str] = set()
        geoms: set[int] = set()
        frames = data.contact.frame
        for i in idx:
            mujoco.mj_contactForce(self.model, data, int(i), self._wrench)
            # The force on geom2 is frame^T f (the normal points from geom1 to geom2).
            f_on_geom2 = frames[i].reshape(3, 3).T @ self._wrench[:3]
            if human_first[i]:  # the robot is geom2
                total += f_on_geom2
                human_geom, robot_geom = int(g1[i]), int(g2[i])
            else:  # the person is geom2: the robot gets the reaction
                total -= f_on_geom2
                human_geom, robot_geom = int(g2[i]), int(g1[i])
            geoms.add(human_geom)
            for side, g in hand_geoms.items():
                if human_geom == g:
                    hands[side] = True
            bodies.add(self.model.body(int(self.model.geom_bodyid[robot_geom])).name)
        return ContactReading(
            active=True, force_on_robot_n=total, hand_active=hands, bodies=frozenset(bodies),
            human_geoms=frozenset(geoms),
        )


def _body_id(model: mujoco.MjModel, name: str) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))
