"""Every Python snippet of README.md and of the docs' hand-written pages runs on its own.

Each ```` ```python ```` block is run as written, in a fresh interpreter, in an empty
folder (so a snippet cannot lean on another one's imports, nor write into the checkout).
At full length the snippets take minutes (an 80 s episode is 6667 steps; the adversary
example trains PPO for 100k steps), so the interpreter first sets a budget, the only thing
added to a snippet (``PRELUDE``):

- every env made by ``gymnasium.make`` ends after at most ``SNIPPET_MAX_STEPS`` steps, as
  if its scenario ended there: the step is truncated and its ``info`` carries the env's
  ``episode_metrics`` (``SafetyMetrics.episode_metrics()``, what the env gives on its own
  last step; the shields add theirs on top, as they do at a natural end);
- stable-baselines3's ``learn`` trains at most ``SNIPPET_MAX_LEARN_STEPS`` steps (SB3 still
  collects one whole rollout: ``n_steps`` per env for PPO).

The snippets run two at a time (one process each; about 85 s of CPU in all). Budgets by the
environment variables ``PHRI_SNIPPET_MAX_STEPS`` and ``PHRI_SNIPPET_MAX_LEARN_STEPS``;
``0`` runs the snippets at full length.
"""

from __future__ import annotations

import functools
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
SNIPPET_MAX_STEPS = int(os.environ.get("PHRI_SNIPPET_MAX_STEPS", "150"))
SNIPPET_MAX_LEARN_STEPS = int(os.environ.get("PHRI_SNIPPET_MAX_LEARN_STEPS", "256"))

#: Run before each snippet: the step budgets of the module docstring.
PRELUDE = '''
import functools, os
import gymnasium

_steps = int(os.environ["PHRI_SNIPPET_MAX_STEPS"])


class _StepBudget(gymnasium.Wrapper):
    """Truncates after the budget, with the env's own episode summary."""

    def __init__(self, env, steps):
        super().__init__(env)
        self._budget, self._done = steps, 0

    def reset(self, **kwargs):
        self._done = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._done += 1
        if self._done >= self._budget and not (terminated or truncated):
            truncated = True
            metrics = getattr(self.env.unwrapped, "metrics", None)
            if metrics is not None:
                info["episode_metrics"] = metrics.episode_metrics()
        return obs, reward, terminated, truncated, info


if _steps:
    _make = gymnasium.make

    @functools.wraps(_make)
    def _budget_make(*args, **kwargs):
        env = _make(*args, **kwargs)
        return env if "max_episode_steps" in kwargs else _StepBudget(env, _steps)

    gymnasium.make = _budget_make

_learn_steps = int(os.environ["PHRI_SNIPPET_MAX_LEARN_STEPS"])
if _learn_steps and os.environ.get("PHRI_SNIPPET_USES_SB3") == "1":
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    def _budget(learn):
        @functools.wraps(learn)
        def budget_learn(self, total_timesteps, *args, **kwargs):
            return learn(self, min(int(total_timesteps), _learn_steps), *args, **kwargs)
        return budget_learn

    # Every algorithm's learn() ends in one of these two (PPO, A2C; SAC, TD3, DQN).
    OnPolicyAlgorithm.learn = _budget(OnPolicyAlgorithm.learn)
    OffPolicyAlgorithm.learn = _budget(OffPolicyAlgorithm.learn)
del functools, os, gymnasium
'''

_BLOCK = re.compile(r"^```python[^\n]*\n(.*?)^```", re.M | re.S)


def snippets() -> list[tuple[str, str]]:
    """``(page:line, code)`` of every Python block of the pages."""
    out = []
    for page in PAGES:
        text = page.read_text()
        for match in _BLOCK.finditer(text):
            line = text[:match.start()].count("\n") + 1
            out.append((f"{page.relative_to(ROOT).as_posix()}:{line}", match.group(1)))
    return out


SNIPPETS = snippets()


@functools.cache
def _gl_error() -> str | None:
    """Why offscreen rendering is impossible here, or None (as ``tests/test_render.py``)."""
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/>"
                                               "</worldbody></mujoco>")
        with mujoco.Renderer(model, 16, 16) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as error:  # no EGL / OSMesa / GLFW context
        return f"{type(error).__name__}: {error}"
    return None


def test_the_pages_have_snippets() -> None:
    where = {w.split(":")[0] for w, _ in SNIPPETS}
    assert {"README.md", "docs/getting-started.md", "docs/shields.md",
            "docs/first-policy.md"} <= where
    assert len(SNIPPETS) >= 8


def _run(code: str, folder: Path) -> subprocess.CompletedProcess[str]:
    """``code`` after the budget prelude, in a fresh interpreter, in ``folder``."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "PHRI_SNIPPET_MAX_STEPS": str(SNIPPET_MAX_STEPS),
           "PHRI_SNIPPET_MAX_LEARN_STEPS": str(SNIPPET_MAX_LEARN_STEPS),
           "PHRI_SNIPPET_USES_SB3": "1" if "stable_baselines3" in code else "0"}
    return subprocess.run([sys.executable, "-c", PRELUDE + "\n" + code], cwd=folder,
                          capture_output=True, text=True, timeout=900, env=env)


@pytest.fixture(scope="module")
def ran(tmp_path_factory: pytest.TempPathFactory) -> dict[str, subprocess.CompletedProcess[str]]:
    """Every snippet's run, two at a time (each one process; slowest first)."""
    todo = sorted(SNIPPETS, key=lambda s: "stable_baselines3" not in s[1])
    todo = [(w, c) for w, c in todo if not ("render()" in c and _gl_error() is not None)]
    workers = max(1, min(os.cpu_count() or 1, 2))
    with ThreadPoolExecutor(workers) as pool:
        futures = {w: pool.submit(_run, c, tmp_path_factory.mktemp("snippet")) for w, c in todo}
    return {w: f.result() for w, f in futures.items()}


@pytest.mark.parametrize("where, code", SNIPPETS, ids=[w for w, _ in SNIPPETS])
def test_snippet_runs_on_its_own(where: str, code: str,
                                 ran: dict[str, subprocess.CompletedProcess[str]]) -> None:
    if where not in ran:
        pytest.skip(f"{where} renders and no OpenGL context exists here ({_gl_error()})")
    done = ran[where]
    assert done.returncode == 0, f"{where} failed:\n{code}\n{done.stderr[-3000:]}"
