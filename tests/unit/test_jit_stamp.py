"""The compiled loop's cache is used only for the sources it was compiled from.

numba invalidates a kernel's cache when its own file changes, not when a function inlined into
it from another file does: without a check, an edit of ``contact_step.py`` (or an upgrade that
leaves the old cache files beside the package) would run the old loop silently. The cache
folder carries a stamp of the package's sources (``jit.clear_if_stale``).
"""

from __future__ import annotations

from pathlib import Path

from pantodyn.solvers.compiled import jit, loop


def _fake_cache(folder: Path) -> None:
    for name in ("loop.run_chunk-120.py311.nbi", "loop.run_chunk-120.py311.1.nbc"):
        (folder / name).write_bytes(b"compiled")
    (folder / "loop.cpython-311.pyc").write_bytes(b"bytecode")


def test_a_folder_without_a_stamp_is_cleared_and_stamped(tmp_path):
    _fake_cache(tmp_path)
    assert jit.clear_if_stale(tmp_path, "abc")
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted([jit.STAMP, "loop.cpython-311.pyc"])
    assert (tmp_path / jit.STAMP).read_text().strip() == "abc"


def test_the_same_sources_keep_the_cache(tmp_path):
    _fake_cache(tmp_path)
    jit.clear_if_stale(tmp_path, "abc")
    _fake_cache(tmp_path)  # numba writes its files
    assert not jit.clear_if_stale(tmp_path, "abc")
    assert len(list(tmp_path.glob("*.nb?"))) == 2


def test_other_sources_clear_the_cache(tmp_path):
    jit.clear_if_stale(tmp_path, "abc")
    _fake_cache(tmp_path)
    assert jit.clear_if_stale(tmp_path, "abd")
    assert not list(tmp_path.glob("*.nb?"))
    assert (tmp_path / jit.STAMP).read_text().strip() == "abd"


def test_the_digest_follows_every_source_file(tmp_path, monkeypatch):
    """A change in any file of the package (here a copy of it) changes the digest."""
    package = Path(jit.__file__).resolve().parent
    copy = tmp_path / "compiled"
    copy.mkdir()
    for f in package.glob("*.py"):
        (copy / f.name).write_bytes(f.read_bytes())
    monkeypatch.setattr(jit, "__file__", str(copy / "jit.py"))
    before = jit.sources_digest()
    assert before == jit.sources_digest()
    step = copy / "contact_step.py"
    step.write_text(step.read_text() + "\n# an edit\n")
    assert jit.sources_digest() != before


def test_the_loops_cache_folder_carries_the_sources_stamp():
    folder = Path(loop.run_chunk._cache.cache_path)
    if jit.uncached is None and folder.is_dir():
        assert (folder / jit.STAMP).read_text().strip() == jit.sources_digest()


def test_the_digest_follows_the_imex_messenger(tmp_path, monkeypatch):
    """direct-imex's messenger kernels are inlined into the loop's steps (compiled.state's
    hooks): an edit of them changes the digest too."""
    package = Path(jit.__file__).resolve().parent
    for name in ("compiled", *jit.INLINED_FROM):
        (tmp_path / name).mkdir()
        for f in (package.parent / name).glob("*.py"):
            (tmp_path / name / f.name).write_bytes(f.read_bytes())
    monkeypatch.setattr(jit, "__file__", str(tmp_path / "compiled" / "jit.py"))
    before = jit.sources_digest()
    messenger = tmp_path / "imex" / "messenger.py"
    messenger.write_text(messenger.read_text() + "\n# an edit\n")
    assert jit.sources_digest() != before
