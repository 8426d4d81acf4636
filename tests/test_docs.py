"""The documentation says what the code does: ids, arguments, defaults, info keys, metrics.

The env pages are generated from the env classes' docstrings (``docs/hooks/generate.py``),
so these checks are on the docstrings and on the hand-written pages. The site is built with
``mkdocs build --strict`` when mkdocs and its material theme are installed (skipped else).
"""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import phri_envs

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "hooks" / "generate.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


gen = _generator()
PAGES = gen.generated_pages()


def _section(doc: str, title: str) -> str:
    """The text of the docstring's ``## <title>`` section."""
    match = re.search(rf"^## {re.escape(title)}\s*$(.*?)(?=^## |\Z)", doc, re.M | re.S)
    assert match, f"no '## {title}' section"
    return match.group(1)


def _documented_args(doc: str) -> dict[str, str]:
    """``{argument: its item's text}`` from the ``## Arguments`` list."""
    items = re.split(r"^- ", _section(doc, "Arguments"), flags=re.M)[1:]
    out = {}
    for item in items:
        names = re.findall(r"``(\w+)``", item.split(":")[0].split("(")[0])
        for name in names:
            out[name] = item
    return out


def _documented_default(item: str) -> Any:
    """The default stated in the item's type parenthesis, ``(float, default 0.012)``, or
    ``...`` when it states none there (a default described in words after it, "default
    1.0 (KR5), 1.1 (LWR4)", is a per-robot rule, not checked)."""
    head = re.match(r"[^(:]*\(([^)]*)\)", item)
    if not head:
        return ...
    match = re.search(r'default ``([^`]+)``|default ("[^"]*"|[-+0-9.eE]+|None|True|False)',
                      head.group(1))
    if not match:
        return ...
    return ast.literal_eval(match.group(1) or match.group(2))


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_every_argument_is_documented_with_the_code_default(env_id: str) -> None:
    cls = gen.env_class(env_id)
    doc = gen.env_doc(env_id)
    documented = _documented_args(doc)
    for name, default in gen.signature_defaults(cls).items():
        assert name in documented, f"{env_id}: argument {name!r} not in its docstring"
        stated = _documented_default(documented[name])
        if stated is ... or default is inspect.Parameter.empty:
            continue
        assert stated == default, f"{env_id}: {name} documented default {stated!r}, " \
                                  f"code {default!r}"
    page = PAGES[f"envs/{gen.env_slug(env_id)}.md"]
    for name in gen.signature_defaults(cls):
        assert f"| `{name}` |" in page


def _step_info(env: gym.Env) -> dict[str, Any]:
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    info = env.step(zero)[4]
    env.close()
    return info


def _documents(text: str, key: str) -> bool:
    """``key`` appears as code in ``text``, or matches a documented pattern (``reward_<x>``)."""
    if f"`{key}`" in text:
        return True
    for pattern in re.findall(r"`(\w*<\w+>\w*)`", text):
        if re.fullmatch(re.sub(r"<\w+>", r"\\w+", pattern), key):
            return True
    return False


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_every_info_key_is_documented(env_id: str) -> None:
    """A step's info keys: in the env's page (its docstring) or on the metrics page; an
    adversary env, which passes on every key of the robot env and shield it plays against
    (its docstring says so), may also rely on their pages."""
    texts = [PAGES[f"envs/{gen.env_slug(env_id)}.md"], (DOCS / "metrics.md").read_text()]
    if "HumanAdversary" in env_id:
        texts += [PAGES[f"envs/{gen.env_slug(i)}.md"] for i in phri_envs.ENV_IDS
                  if "HumanAdversary" not in i]
        texts += [(DOCS / "shields.md").read_text(), PAGES["reference/detector_shield.md"],
                  PAGES["reference/energy_shield.md"]]
    info = _step_info(gym.make(env_id))
    missing = [k for k in info if not any(_documents(t, k) for t in texts)]
    assert not missing, f"{env_id}: undocumented info keys {missing}"


def test_shield_info_keys_are_documented() -> None:
    from phri_envs.shields import DetectorShield, EnergyShield

    shields = (DOCS / "shields.md").read_text()
    for env in (DetectorShield(gym.make("phri_envs/KR5Collab-v1")),
                EnergyShield(gym.make("phri_envs/LWR4Energy-v1"))):
        base_keys = set(_step_info(gym.make(env.unwrapped.spec.id)))
        added = set(_step_info(env)) - base_keys
        assert added, "the shield added no info key"
        missing = sorted(k for k in added if f"`{k}`" not in shields)
        assert not missing, f"{type(env).__name__}: {missing} not in docs/shields.md"


def test_design_info_keys_and_episode_metrics_are_defined() -> None:
    from phri_envs.metrics.safety_info import EXTRA_INFO_KEYS, INFO_KEYS

    metrics = (DOCS / "metrics.md").read_text()
    for key in (*INFO_KEYS, *EXTRA_INFO_KEYS, "episode_metrics"):
        assert f"| `{key}` |" in metrics, key
    from phri_envs.humans import Idle, Scenario

    short = Scenario(events=[Idle(t_start_s=0.0, duration_s=0.1)], duration_s=0.12)
    env = gym.make("phri_envs/KR5Collab-v1", scenario=short)
    env.reset(seed=0)
    zero = np.zeros(6, dtype=np.float32)
    while True:
        *_, truncated, info = env.step(zero)
        if truncated:
            break
    summary = info["episode_metrics"]
    section = metrics[metrics.index("## The episode summary"):]
    assert not [k for k in summary if f"`{k}`" not in section]


def _default_rows(page: str) -> list[tuple[str, str]]:
    """``(name, default)`` of every table row whose first cell is a code name."""
    return re.findall(r"^\| `([^`]+)` \| ([^|]+?) \|", page, re.M)


def _as_value(text: str) -> Any:
    text = text.strip()
    if text in ("True", "False"):
        return text == "True"
    if text.startswith('"'):
        return text.strip('"')
    number = re.match(r"[-+0-9.eE]+", text)
    return float(number.group(0)) if number else text


def test_metric_parameters_match_the_code() -> None:
    from phri_envs.control.energy_qp import EnergyQPParams
    from phri_envs.metrics import detection_scoring
    from phri_envs.metrics.contacts import ContactMonitorConfig
    from phri_envs.metrics.energy import EnergyConfig
    from phri_envs.metrics.safety_info import CostWeights, SafetyMetricsConfig
    from phri_envs.shields import DetectorShield

    owners: dict[str, Any] = {
        "ContactMonitorConfig": ContactMonitorConfig(), "EnergyConfig": EnergyConfig(),
        "CostWeights": CostWeights(), "SafetyMetricsConfig": SafetyMetricsConfig(),
        "EnergyQPParams": EnergyQPParams(),
    }
    functions = {"score_detections": detection_scoring.score_detections,
                 "ground_truth_from_labels": detection_scoring.ground_truth_from_labels,
                 "DetectorShield": DetectorShield.__init__}
    rows = [r for r in _default_rows((DOCS / "metrics.md").read_text())
            if "." in r[0] or "(" in r[0]]
    assert len(rows) >= 15
    for name, stated in rows:
        call = re.fullmatch(r"(\w+)\((\w+)=\.\.\.\)", name)
        if call:
            code = inspect.signature(functions[call.group(1)]).parameters[call.group(2)].default
        else:
            owner, attr = name.split(".")
            code = getattr(owners[owner], attr)
        assert _as_value(stated) == code, f"docs/metrics.md: {name} = {stated}, code {code!r}"


def test_metrics_page_lists_the_regions_and_end_effector_bodies() -> None:
    from phri_envs.core.iso_ts15066 import REGION_KEYS, TRANSIENT_FACTOR
    from phri_envs.metrics.detection_scoring import END_EFFECTOR_BODIES

    metrics = (DOCS / "metrics.md").read_text()
    assert all(f"`{key}`" in metrics for key in REGION_KEYS)
    line = next(s for s in metrics.splitlines() if "END_EFFECTOR_BODIES" in s)
    following = metrics[metrics.index(line):].split(";")[0]
    assert set(re.findall(r"`(\w+)`", following)) - {"END_EFFECTOR_BODIES"} == set(
        END_EFFECTOR_BODIES)
    assert f"= `{TRANSIENT_FACTOR:g} F`" in metrics


def test_benchmark_page_matches_the_command_line() -> None:
    from phri_envs.bench import cli

    page = (DOCS / "benchmark.md").read_text()
    quick, full = cli.QUICK_SEEDS, cli.FULL_SEEDS
    assert f"`{quick[0]}-{quick[-1]}` quick, `{full[0]}-{full[-1]}` full" in page
    assert f"| `--out DIR` | `{cli.build_parser().get_default('out')}` |" in page
    for option in ("--suite", "--full", "--seeds", "--workers", "--out", "--list"):
        assert option in page
    for suite in cli.KNOWN_SUITES:
        assert f"| `{suite}` |" in page


def test_every_id_has_a_page_in_the_nav() -> None:
    nav = (ROOT / "mkdocs.yml").read_text()
    for env_id in phri_envs.ENV_IDS:
        path = f"envs/{gen.env_slug(env_id)}.md"
        assert path in PAGES and f"- {path}" in nav, env_id
        assert PAGES[path].startswith(f"# {env_id}\n")
    for name, _ in gen.REFERENCE_MODULES:
        assert f"- reference/{name}.md" in nav


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_help_on_the_env_prints_its_documentation(env_id: str) -> None:
    """``help(env.unwrapped)`` (pydoc) shows the spaces, the arguments and the version
    history, as Gymnasium's MuJoCo envs do."""
    import pydoc

    env = gym.make(env_id)
    text = pydoc.render_doc(env.unwrapped, renderer=pydoc.plaintext)
    env.close()
    for section in ("## Action Space", "## Observation Space", "## Info", "## Arguments",
                    "## Version History"):
        assert section in text, f"{env_id}: {section!r} not in help(env.unwrapped)"
    assert "See the module docstring" not in text


def test_docstring_conversion() -> None:
    text = ("Title.\n\nText with ``code`` and :class:`~a.b.Cls`.\n"
            "Intro:\n- item one\n  continued\n  - nested\n\nBlock::\n\n    x = 1\n\n"
            "Heading\n    body line\n\n>>> 1 + 1\n2\n")
    md = gen.docstring_to_markdown(text)
    assert "Text with `code` and `Cls`." in md
    assert "Intro:\n\n- item one\n  continued\n    - nested" in md
    assert "Block:\n\n```python\nx = 1\n```" in md
    assert "**Heading**\n\nbody line" in md
    assert "```pycon\n>>> 1 + 1\n2\n```" in md


def test_site_builds_strictly(tmp_path: Path) -> None:
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    if not (ROOT / "baselines" / "results" / "summary.md").exists():
        pytest.skip("no reference results yet (baselines/results/summary.md)")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=300, env=env,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "WARNING" not in done.stderr, done.stderr[-3000:]
    for env_id in phri_envs.ENV_IDS:
        html = (tmp_path / "envs" / f"{gen.env_slug(env_id)}.html").read_text()
        assert "Version History" in html and "Constructor defaults" in html
    broken = _links_that_need_a_server(tmp_path)
    assert not broken, f"links that do not open from file:// (page: link): {broken[:10]}"


def _links_that_need_a_server(site: Path) -> list[str]:
    """Relative links of the built pages that do not name an existing file: a folder
    (``envs/kr5collab-v1/``) opens as a listing from ``file://``, not as the page."""
    broken = []
    for page in site.rglob("*.html"):
        if page.name == "404.html":  # a server's error page: absolute links by design
            continue
        for link in re.findall(r'(?:href|src)="([^"]+)"', page.read_text()):
            if re.match(r"[a-z][a-z0-9+.-]*:|#|//", link):  # http:, mailto:, data:, anchors
                continue
            target = (page.parent / link.split("#")[0].split("?")[0]).resolve()
            if not target.is_file():
                broken.append(f"{page.relative_to(site)}: {link}")
    return broken


def test_dataclass_defaults_shown_on_env_pages_are_the_code_ones() -> None:
    """The generated defaults table is the signature itself (repr of each default)."""
    for env_id in phri_envs.ENV_IDS:
        cls = gen.env_class(env_id)
        page = PAGES[f"envs/{gen.env_slug(env_id)}.md"]
        for name, default in gen.signature_defaults(cls).items():
            if default is inspect.Parameter.empty:
                assert f"| `{name}` | (required) |" in page
            elif not dataclasses.is_dataclass(default):
                assert f"| `{name}` | `{default!r}` |" in page
