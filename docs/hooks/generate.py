"""MkDocs hook: pages generated from the code, so that the site cannot drift from it.

- ``envs/<name>.md``, one per registered id (``phri_envs.ENV_IDS``): the env class's
  docstring (spaces, info keys, units, arguments, version history: what
  ``help(env.unwrapped)`` prints), then the constructor's signature with every default as the
  code has it;
- ``reference/<module>.md``: the docstrings of the metrics, shield and benchmark modules
  that the hand-written pages summarise (the exact definitions);
- ``results/...``: the reference results' figures and summary from ``baselines/results/``.

``docstring_to_markdown`` turns the project's docstrings (Markdown-like, with reST roles,
double backquotes, ``::`` literal blocks, doctests and indented definition paragraphs) into
Markdown. ``tests/test_docs.py`` imports this file to check the pages.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]

#: Modules whose docstrings get a reference page: (page name, module).
REFERENCE_MODULES: tuple[tuple[str, str], ...] = (
    ("safety_info", "phri_envs.metrics.safety_info"),
    ("contacts", "phri_envs.metrics.contacts"),
    ("energy", "phri_envs.metrics.energy"),
    ("distance", "phri_envs.metrics.distance"),
    ("depth_sensing", "phri_envs.sensors.depth"),
    ("iso_ts15066", "phri_envs.core.iso_ts15066"),
    ("detection_scoring", "phri_envs.metrics.detection_scoring"),
    ("adversary_scoring", "phri_envs.metrics.adversary_scoring"),
    ("detector_shield", "phri_envs.shields.detector_shield"),
    ("energy_shield", "phri_envs.shields.energy_shield"),
    ("scenarios", "phri_envs.humans.scenarios"),
    ("feasibility", "phri_envs.humans.feasibility"),
    ("phri_bench", "phri_envs.bench.cli"),
    ("substeps", "phri_envs.sim.substeps"),
    ("limb_springs", "phri_envs.sim.limb_springs"),
    ("vector", "phri_envs.envs.vector"),
)

_ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|obj|exc):`(~?)([^`]+)`")


def _role(match: re.Match[str]) -> str:
    """``:class:`~a.b.C``` -> ``C``; ``:mod:`a.b``` -> ``a.b`` (as code)."""
    target = match.group(2)
    return f"`{target.rsplit('.', 1)[-1] if match.group(1) else target}`"


def _inline(line: str) -> str:
    """reST inline markup to Markdown: roles and double backquotes."""
    line = _ROLE.sub(_role, line)
    return re.sub(r"``(.+?)``", r"`\1`", line)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def docstring_to_markdown(text: str) -> str:
    """The project's docstring conventions as Markdown (module docstring of this file)."""
    lines = inspect.cleandoc(text).splitlines()
    out: list[str] = []
    in_list = False
    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        prev_blank = not out or not out[-1].strip()
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        # A literal block: "...::" then an indented block.
        if stripped.endswith("::") and not stripped.startswith(">>>"):
            out.append(_inline(line[:-1] if stripped != "::" else ""))
            base = _indent(line)
            i += 1
            block: list[str] = []
            while i < len(lines) and (not lines[i].strip() or _indent(lines[i]) > base):
                block.append(lines[i])
                i += 1
            while block and not block[-1].strip():
                block.pop()
            while block and not block[0].strip():
                block.pop(0)
            depth = min((_indent(b) for b in block if b.strip()), default=0)
            out += ["", "```python", *[b[depth:] for b in block], "```", ""]
            continue
        # Doctest lines.
        if stripped.startswith(">>>"):
            block = []
            while i < len(lines) and lines[i].strip():
                block.append(lines[i].strip())
                i += 1
            out += ["", "```pycon", *block, "```", ""]
            continue
        # A definition paragraph: an unindented title line, then a 4-space indented body.
        if (stripped and _indent(line) == 0 and prev_blank and _indent(nxt) >= 4
                and nxt.strip() and not stripped.startswith("- ")):
            out += [f"**{_inline(stripped)}**", ""]
            i += 1
            while i < len(lines) and (not lines[i].strip() or _indent(lines[i]) >= 4):
                body = lines[i][4:] if lines[i].strip() else ""
                out.append(_inline(body))
                i += 1
            out.append("")
            continue
        # Lists need a blank line before them; nested items four spaces.
        is_item = bool(stripped.startswith(("- ", "* ")) or re.match(r"\d+\. ", stripped))
        if not stripped:
            in_list = False
        elif is_item:
            if out and out[-1].strip() and not in_list:
                out.append("")
            in_list = True
            if _indent(line) in (2, 3):
                line = "    " + line.lstrip(" ")
        out.append(_inline(line))
        i += 1
    return "\n".join(out).rstrip() + "\n"


def env_class(env_id: str) -> type:
    """The class registered under ``env_id``."""
    import gymnasium as gym

    import phri_envs  # noqa: F401

    entry = gym.spec(env_id).entry_point
    module, name = str(entry).split(":")
    return getattr(importlib.import_module(module), name)


def env_slug(env_id: str) -> str:
    """``phri_envs/KR5Collab-v1`` -> ``kr5collab-v1``."""
    return env_id.split("/")[-1].lower()


def signature_defaults(cls: type) -> dict[str, Any]:
    """The constructor's arguments and their defaults (``inspect.Parameter.empty`` if none)."""
    params = inspect.signature(cls.__init__).parameters
    return {n: p.default for n, p in params.items() if n != "self"
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}


def env_doc(env_id: str) -> str:
    """The documentation of the class registered under ``env_id``: its docstring."""
    return inspect.getdoc(env_class(env_id)) or ""


def env_page(env_id: str) -> str:
    """The env's page: its class docstring, then its constructor's defaults."""
    cls = env_class(env_id)
    doc = docstring_to_markdown(env_doc(env_id))
    title, _, body = doc.partition("\n")
    lines = [f"# {env_id}", "", f"*{title.strip()}*", "",
             f"`gymnasium.make(\"{env_id}\", ...)` builds `{cls.__module__}.{cls.__name__}`. "
             "This page is generated from the class's docstring "
             "(what `help(env.unwrapped)` prints).", "", body.strip(), "",
             "## Constructor defaults (from the code)", "",
             "| argument | default |", "|---|---|"]
    for name, default in signature_defaults(cls).items():
        shown = "(required)" if default is inspect.Parameter.empty else f"`{default!r}`"
        lines.append(f"| `{name}` | {shown} |")
    return "\n".join(lines) + "\n"


def reference_page(module_name: str) -> str:
    module = importlib.import_module(module_name)
    doc = docstring_to_markdown(module.__doc__ or "")
    title, _, body = doc.partition("\n")
    return (f"# `{module_name}`\n\n*{title.strip()}*\n\nGenerated from the module's "
            f"docstring.\n\n{body.strip()}\n")


def generated_pages() -> dict[str, str]:
    """Every generated Markdown page: ``{path under docs/: content}``."""
    import phri_envs

    pages = {f"envs/{env_slug(i)}.md": env_page(i) for i in phri_envs.ENV_IDS}
    for name, module in REFERENCE_MODULES:
        pages[f"reference/{name}.md"] = reference_page(module)
    return pages


def result_files() -> list[Path]:
    """The reference results' figures and summary (``baselines/results/``)."""
    results = ROOT / "baselines" / "results"
    if not results.is_dir():
        return []
    return sorted(p for p in results.rglob("*") if p.suffix in (".png", ".gif", ".md")
                  and p.name != "README.md")


# -- MkDocs hook ----------------------------------------------------------------------------


def on_files(files: Any, config: Any) -> Any:
    """Add the generated pages and the reference results' files."""
    from mkdocs.structure.files import File

    for path, content in generated_pages().items():
        files.append(File.generated(config, path, content=content))
    for path in result_files():
        rel = path.relative_to(ROOT / "baselines").as_posix()  # results/...
        if rel.endswith(".md"):
            text = path.read_text()
            files.append(File.generated(config, rel, content=text))
        else:
            files.append(File.generated(config, rel, abs_src_path=str(path)))
    return files
