"""The physics of many ``World`` s stepped together on ``mujoco.batch.Batch``.

A :class:`BatchPhysics` holds a persistent batch (one ``MjData`` per simulation, required for
MuJoCo's sleep) of the worlds' model, simulation ``i`` being world ``i``. Each world keeps its
own ``MjData``, which every module reads and writes as before; around a batched step the
batch's simulation and the world's data are kept equal:

- before it, what Python may have written since the last step is copied into the batch's
  state rows (``qpos``, ``qvel``, ``act``, ``ctrl``, the mocap poses, ``time``) and the
  world model's ``qpos_spring`` (the human limb springs' rest pose,
  ``phri_envs.sim.limb_springs``) into the batch's per-simulation copy of that field; after a
  reset, :meth:`BatchPhysics.load` copies the whole state (the simulation is reset first,
  which also resets its sleep state);
- then ``Batch.step`` runs the simulations' substeps on the batch's threads (C++, the GIL
  released), bit for bit the physics of ``mj_step`` on each world's own data;
- after it, ``Batch.get_data`` copies each simulation's whole ``MjData`` (state, derived
  fields, contacts, sensors, the substeps' recorded history, sleep state) into its world's.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from phri_envs.sim.world import World

#: The state fields copied into the batch before every step.
STEP_INPUTS: tuple[str, ...] = ("qpos", "qvel", "act", "ctrl", "mocap_pos", "mocap_quat",
                                "time")
#: And those added after a reset (the whole integration state).
RESET_INPUTS: tuple[str, ...] = (*STEP_INPUTS, "qacc_warmstart", "qfrc_applied",
                                 "xfrc_applied", "eq_active", "history", "userdata",
                                 "plugin_state", "plastic")


class BatchPhysics:
    """Worlds of one scene stepped on a ``mujoco.batch.Batch`` (module docstring).

    Args:
        worlds: the worlds, all of the same scene and recording (their models compiled from
            the same files with the same arguments).
        nthread: the batch's threads (0: all CPUs).
    """

    def __init__(self, worlds: Sequence[World], nthread: int = 0) -> None:
        if not worlds:
            raise ValueError("worlds: need at least one World")
        sizes = {(w.model.nq, w.model.nv, w.model.nu, w.model.nsensordata, w.model.nhistory)
                 for w in worlds}
        if len(sizes) != 1:
            raise ValueError(f"worlds: models of different sizes {sorted(sizes)}")
        self.worlds = tuple(worlds)
        self.batch = mujoco.batch.Batch(worlds[0].model, nsim=len(worlds), nthread=nthread,
                                        persistent=True)
        self._fields = {name: self.batch.bind(name) for name in RESET_INPUTS}
        self._qpos_spring = self.batch.expand("qpos_spring")
        for i in range(len(worlds)):
            self.load(i)

    @property
    def nthread(self) -> int:
        """The batch's threads."""
        return int(self.batch.nthread)

    def load(self, i: int) -> None:
        """Make simulation ``i`` world ``i``'s data (its whole state), after a reset."""
        world = self.worlds[i]
        self.batch.reset(ids=np.array([i]), stage=int(mujoco.mjtStage.mjSTAGE_NONE))
        del world
        self._push(i, RESET_INPUTS)

    def _push(self, i: int, names: tuple[str, ...]) -> None:
        data = self.worlds[i].data
        for name in names:
            field = self._fields[name]
            if field.shape[1:] == () or field[i].size:
                field[i] = getattr(data, name)
        self._qpos_spring[i] = self.worlds[i].model.qpos_spring

    def step(self, ids: Sequence[int], n_substeps: int) -> None:
        """Step simulations ``ids`` by ``n_substeps`` (their worlds' ``prepare_physics``
        already done), then copy each one back into its world's data."""
        for i in ids:
            self._push(i, STEP_INPUTS)
        index = np.asarray(ids, dtype=np.int32)
        self.batch.step(ids=index, nstep=n_substeps)
        for i in ids:
            self.batch.get_data(int(i), self.worlds[int(i)].data)

    def close(self) -> None:
        """Release the batch."""
        del self.batch
