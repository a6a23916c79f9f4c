"""The layout of ``src/pantodyn`` (docs/architecture.md): no import circle, between modules or
between packages, imports that follow the pipeline, and no source file over 600 lines.

Every import counts: at module level, inside functions (the lazy ones) and under
``TYPE_CHECKING``, since each is a dependency a change has to respect.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "pantodyn"

#: the pipeline, bottom up: a package may import only from its own rank or below (the
#: architecture page draws it); modules of one rank may not import each other in a circle
RANKS = [
    {"version", "constants", "linkage", "_files", "cache", "notes"},
    {"config"},
    {"catenary"},
    {"fem", "pantograph", "linalg"},
    {"contact"},
    {"solvers"},
    {"analysis", "standards", "accuracy", "limits"},
    {"results"},
    {"simulation", "summary"},
    {"plotting"},
    {"sweep", "studies", "assess", "report"},
    {"cli"},
]
RANK = {name: i for i, group in enumerate(RANKS) for name in group}

MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = ["pantodyn", *path.relative_to(SRC).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The pantodyn modules ``name`` imports (a name imported from a package counts as its
    submodule when there is one, else as the package)."""
    tree = ast.parse(path.read_text("utf-8"))
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "pantodyn"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "pantodyn":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.add(sub if sub in known else target)
    out.discard(name)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {name: _imports(name, path, known) & known for name, path in mods.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of the graph, or None (depth-first search)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def _top(module: str) -> str:
    """The top-level package or module of pantodyn a module belongs to ('' for the root)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_no_import_circle_between_modules():
    assert _cycle(_graph()) is None, " -> ".join(_cycle(_graph()))


def test_no_import_circle_between_packages():
    # the root package's __init__ is the public facade over everything: not part of the layers
    packages: dict[str, set[str]] = {}
    for src, targets in _graph().items():
        if _top(src) == "":
            continue
        packages.setdefault(_top(src), set()).update(
            _top(t) for t in targets if _top(t) not in ("", _top(src))
        )
    assert _cycle(packages) is None, " -> ".join(_cycle(packages))


def test_every_package_has_a_place_in_the_pipeline():
    tops = {_top(m) for m in _modules()} - {""}
    assert tops <= set(RANK), f"not placed in RANKS: {sorted(tops - set(RANK))}"


def test_imports_follow_the_pipeline():
    wrong = [
        f"{src} imports {t}"
        for src, targets in _graph().items()
        if _top(src)
        for t in targets
        if _top(t) and RANK[_top(t)] > RANK[_top(src)]
    ]
    assert not wrong, "; ".join(sorted(wrong))


def test_the_config_imports_no_physics():
    allowed = {"config", "linkage", "version", "constants"}
    for src, targets in _graph().items():
        if _top(src) == "config":
            assert {_top(t) for t in targets} <= allowed, (src, targets)


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_no_source_file_over_600_lines(path):
    n = len(path.read_text("utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(SRC)}: {n} lines (at most {MAX_LINES})"
