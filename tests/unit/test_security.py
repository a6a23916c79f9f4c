"""Nothing a user or a cache file provides is unpickled or evaluated, and a sweep writes only
under its folder (issue 16 item 6; docs/reliability.md section 5)."""

from __future__ import annotations

import ast
import pickle
from pathlib import Path

import numpy as np
import pytest

from pantodyn import cache
from pantodyn.sweep import plan_sweep

SRC = Path(__file__).resolve().parents[2] / "src" / "pantodyn"


def test_the_source_has_no_eval_exec_or_pickle():
    found = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text("utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "id", getattr(node.func, "attr", ""))
                if name in ("eval", "exec"):
                    found.append(f"{path.name}:{node.lineno} {name}()")
                for kw in node.keywords:
                    if kw.arg == "allow_pickle" and not (
                        isinstance(kw.value, ast.Constant) and kw.value.value is False
                    ):
                        found.append(f"{path.name}:{node.lineno} allow_pickle not False")
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] + [getattr(node, "module", "") or ""]
                if any(n.split(".")[0] in ("pickle", "cloudpickle", "dill") for n in names):
                    found.append(f"{path.name}:{node.lineno} imports pickle")
    assert not found, found


@pytest.fixture
def cache_on(tmp_path, monkeypatch):
    monkeypatch.setenv("PANTODYN_CACHE", "on")
    monkeypatch.setenv("PANTODYN_CACHE_DIR", str(tmp_path))
    return tmp_path


def test_a_cache_entry_holding_a_pickle_is_not_loaded(cache_on):
    """An .npz whose array is a pickled object (np.save with allow_pickle) under the right
    name and key: loading it would run the pickle; it is refused (None: recomputed)."""
    key = cache.content_key("v1", np.arange(3.0))
    path = cache_on / f"thing-{key[:32]}.npz"

    class Boom:
        def __reduce__(self):
            return (pytest.fail, ("the cache unpickled a file",))

    with open(path, "wb") as f:
        np.savez(f, key=np.array(key), a=np.array([Boom()], dtype=object))
    assert cache.load("thing", key) is None
    with open(path, "wb") as f:  # and a raw pickle under the name
        pickle.dump({"key": key, "a": Boom()}, f)
    assert cache.load("thing", key) is None


def test_a_cache_entry_is_used_only_with_its_own_key(cache_on):
    key = cache.content_key("v1", np.arange(3.0))
    cache.store("thing", key, a=np.arange(4.0))
    other = key[:32] + ("0" if key[32] != "0" else "1") + key[33:]  # same file name
    assert cache.load("thing", other) is None
    assert cache.load("thing", key)["a"].tolist() == [0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    "values", [["../../escape", "/tmp/abs"], ["..", "a/../../b"], ["x\\..\\..\\y", "~/z"]]
)
def test_sweep_case_folders_stay_inside_the_sweep_folder(tmp_path, values):
    out = tmp_path / "sweep"
    plan = plan_sweep("en50318-2002", {"meta.description": values}, out, zip=True)
    for case in plan.cases:
        folder = plan.case_dir(case).resolve()
        assert folder.parent == (out / "cases").resolve(), folder
        assert "/" not in case.case_id and "\\" not in case.case_id
        assert case.case_id not in ("", ".", "..")
