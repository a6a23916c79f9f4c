"""Every expected failure of the suite names the failure it expects (``raises=``), so that a
crash (a TypeError, a SimulationError) does not pass as the expected failure, and is strict
(once it passes, the marker must go)."""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def _xfail_calls():
    for path in sorted(TESTS.rglob("*.py")):
        tree = ast.parse(path.read_text("utf-8"))
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "xfail"
            ):
                yield path.relative_to(TESTS), node


def test_every_xfail_is_strict_and_names_the_failure_it_expects():
    calls = list(_xfail_calls())
    assert len(calls) >= 5  # the four verification markers and the EN 50318 one
    for path, node in calls:
        kw = {k.arg: k.value for k in node.keywords}
        where = f"{path}:{node.lineno}"
        assert "strict" in kw and ast.literal_eval(kw["strict"]) is True, where
        assert "raises" in kw, f"{where}: an xfail without raises= passes on any crash"
        assert "reason" in kw, where
