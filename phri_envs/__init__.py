"""phri_envs: Gymnasium environments on MuJoCo for physical human-robot interaction safety.

Importing the package registers every environment id; ``ENV_IDS`` lists them.
"""

from gymnasium.envs.registration import register

__version__ = "0.1.0"

#: Every registered environment id.
ENV_IDS: tuple[str, ...] = (
    "phri_envs/KR5Collab-v1",
    "phri_envs/LWR4Energy-v1",
    "phri_envs/KR5HumanAdversary-v1",
    "phri_envs/LWR4HumanAdversary-v1",
)

_ENTRY_POINTS = {
    "phri_envs/KR5Collab-v1": "phri_envs.envs.kr5_collab:KR5CollabEnv",
    "phri_envs/LWR4Energy-v1": "phri_envs.envs.lwr4_energy:LWR4EnergyEnv",
    "phri_envs/KR5HumanAdversary-v1": "phri_envs.envs.human_adversary:KR5HumanAdversaryEnv",
    "phri_envs/LWR4HumanAdversary-v1": "phri_envs.envs.human_adversary:LWR4HumanAdversaryEnv",
}

#: Vector entry points (``gymnasium.make_vec(id, num_envs, "vector_entry_point")``): the
#: physics of the sub-envs stepped together on ``mujoco.batch`` (``phri_envs.envs.vector``).
_VECTOR_ENTRY_POINTS = {
    "phri_envs/KR5Collab-v1": "phri_envs.envs.vector:kr5_collab",
    "phri_envs/LWR4Energy-v1": "phri_envs.envs.vector:lwr4_energy",
    "phri_envs/KR5HumanAdversary-v1": "phri_envs.envs.vector:kr5_human_adversary",
    "phri_envs/LWR4HumanAdversary-v1": "phri_envs.envs.vector:lwr4_human_adversary",
}

# Episodes end with their scenario (the envs truncate themselves), so no TimeLimit here.
for _env_id in ENV_IDS:
    register(id=_env_id, entry_point=_ENTRY_POINTS[_env_id],
             vector_entry_point=_VECTOR_ENTRY_POINTS[_env_id])
