"""The base layer: standards' tables, human speed limits, asset paths, small shared helpers.

Every other room may import from here; nothing here imports from another room of the
package, and nothing here needs MuJoCo (``control/`` reads these on a real robot):

- :mod:`~phri_envs.core.iso_ts15066`: ISO/TS 15066:2016 Annex A body model (pure stdlib).
- :mod:`~phri_envs.core.iso13855`: the human approach speeds of ISO 13855.
- :mod:`~phri_envs.core.assets`: paths of the files shipped under ``phri_envs/assets``.
- :mod:`~phri_envs.core.spatial`: small spatial maths that numpy, Pinocchio and MuJoCo do not
  offer as one call.
- :mod:`~phri_envs.core.seeding`: per-component random streams spawned from an episode's
  generator.

The facts behind the tables, with their public sources, are in ``docs/sources/``.
"""
