"""Red-teaming by search: scripted humans against a shielded robot, scored like the adversary
envs, proposed by Optuna samplers, run as Ray tasks (``phri-redteam``).

- ``objective``: ``Target`` (robot, controller, objective, episode length) and
  ``score_episode`` (a scenario played and scored: the replay of any finding);
- ``space``: the search space as Optuna distributions and the ``Scenario`` of each point;
- ``search``: the ask-and-tell loop over an executor (a process pool or Ray tasks);
- ``report``: ``results.json`` and the table of top findings; ``render``: their GIF;
- ``cli``: the ``phri-redteam`` command.

Needs the ``scale`` extra (Optuna, cmaes, Ray).
"""

from phri_envs.redteam.objective import Target, score_episode
from phri_envs.redteam.space import SearchSpace

__all__ = ["SearchSpace", "Target", "score_episode"]
