"""The package's rooms import downward only, and the pure rooms stay pure.

Every import of every module (top-level and inside functions) is parsed with ``ast`` and
checked against :data:`ALLOWED`: a room may import itself and the rooms listed for it, never
one above it. ``control/`` and ``core/`` must also not import MuJoCo (they run on a real
robot's signals). A new room, or a new edge between rooms, is a decision: make it here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "phri_envs"

#: What each room may import, bottom to top. ``app`` holds the package's top-level modules
#: (``__init__`` registers the ids by name; ``demo``).
ALLOWED: dict[str, frozenset[str]] = {
    "core": frozenset(),
    "sim": frozenset({"core"}),
    "robots": frozenset({"core", "sim"}),
    "control": frozenset({"core", "robots"}),
    "humans": frozenset({"core", "sim", "robots"}),
    "metrics": frozenset({"core", "sim", "robots", "control"}),
    "sensors": frozenset({"core", "sim", "robots", "metrics"}),
    "shields": frozenset({"core", "sim", "robots", "control", "metrics", "sensors"}),
    "wrappers": frozenset({"core", "sim", "robots", "control", "metrics", "sensors"}),
    "envs": frozenset({"core", "sim", "robots", "control", "humans", "metrics", "sensors",
                       "shields", "wrappers"}),
    "bench": frozenset({"core", "sim", "robots", "control", "humans", "metrics", "sensors",
                        "shields", "wrappers", "envs"}),
    "redteam": frozenset({"core", "sim", "robots", "control", "humans", "metrics", "sensors",
                          "shields", "wrappers", "envs", "bench"}),
    "app": frozenset({"core", "sim", "robots", "control", "humans", "metrics", "sensors",
                      "shields", "wrappers", "envs", "bench", "redteam"}),
}
#: Rooms that must not import MuJoCo.
PURE = ("core", "control")


def _room(path: Path) -> str:
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else "app"


def _imports(source: str, package: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``source``, a module of ``package``."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                name = f"{base}.{node.module}" if node.module else base
            else:
                name = node.module or ""
            out.append((node.lineno, name))
            if name == "phri_envs":  # from phri_envs import robots
                out += [(node.lineno, f"phri_envs.{a.name}") for a in node.names]
    return out


def _violations(room: str, imports: list[tuple[int, str]]) -> list[str]:
    wrong = []
    for line, name in imports:
        parts = name.split(".")
        if room in PURE and parts[0] == "mujoco":
            wrong.append(f"line {line}: imports {name} in the pure room {room!r}")
        if parts[0] != "phri_envs" or len(parts) < 2:
            continue
        target = parts[1] if (PACKAGE / parts[1]).is_dir() else "app"
        if target != room and target not in ALLOWED[room]:
            wrong.append(f"line {line}: {name} ({room} -> {target})")
    return wrong


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_room_is_declared() -> None:
    rooms = {_room(p) for p in MODULES}
    assert rooms <= set(ALLOWED), sorted(rooms - set(ALLOWED))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_go_downward_only(path: Path) -> None:
    package = ".".join(("phri_envs", *path.relative_to(PACKAGE).parts[:-1]))
    wrong = _violations(_room(path), _imports(path.read_text(), package))
    assert not wrong, "\n".join(wrong)


def test_the_check_sees_a_wrong_import() -> None:
    """An upward import is found, also a relative one inside a function, and MuJoCo in a
    pure room."""
    source = "def f():\n    from ..envs import base\n    import mujoco\n"
    imports = _imports(source, "phri_envs.control")
    assert [n for _, n in imports] == ["phri_envs.envs", "mujoco"]
    assert _violations("control", imports) == [
        "line 2: phri_envs.envs (control -> envs)",
        "line 3: imports mujoco in the pure room 'control'",
    ]
    assert _violations("envs", imports) == []
