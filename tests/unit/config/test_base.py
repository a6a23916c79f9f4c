"""A config built on another: ``base = "<preset or TOML path>"`` (pantodyn.config.loader)."""

from __future__ import annotations

import sys

import pytest

from pantodyn.config import ConfigError, load_config, to_toml
from pantodyn.config.loader import merge_mappings, read_source
from pantodyn.results import load_result

from ..test_results import synthetic_result

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _write(path, text: str):
    path.write_text(text, encoding="utf-8")
    return path


def test_merge_is_deep_and_leaves_its_inputs_alone():
    base = {"a": {"x": 1, "y": {"p": 1, "q": 2}}, "b": [1, 2], "c": "keep"}
    top = {"a": {"y": {"q": 3}, "z": 4}, "b": [5]}
    before = (repr(base), repr(top))
    out = merge_mappings(base, top)
    assert out == {"a": {"x": 1, "y": {"p": 1, "q": 3}, "z": 4}, "b": [5], "c": "keep"}
    assert (repr(base), repr(top)) == before
    out["a"]["y"]["p"] = 99  # a new mapping, not the base's
    assert base["a"]["y"]["p"] == 1


def test_a_file_on_a_preset_is_the_preset_with_its_values(tmp_path):
    path = _write(
        tmp_path / "mine.toml",
        'base = "chen2017"\n\n[line]\nspans = 5\n\n[pantograph.frame]\nlower_arm = 1.8\n',
    )
    cfg = load_config(path)
    expected = load_config("chen2017", ["line.spans=5", "pantograph.frame.lower_arm=1.8"])
    exclude = {"sources"}
    assert cfg.model_dump(exclude=exclude) == expected.model_dump(exclude=exclude)
    # a table is merged key by key: the frame's other keys are the preset's
    assert cfg.pantograph.frame.upper_arm == load_config("chen2017").pantograph.frame.upper_arm


def test_sources_merge_and_a_replaced_value_loses_the_bases_source(tmp_path):
    path = _write(
        tmp_path / "mine.toml",
        'base = "chen2017"\n\n[line]\nspans = 5\nspan_length = 60.0\n\n[sources]\n'
        '"line.spans" = { source = "my choice", confidence = "choice" }\n'
        '"meta.name" = { source = "renamed", confidence = "choice" }\n',
    )
    cfg = load_config(path)
    preset = load_config("chen2017")
    assert cfg.sources["line.spans"].source == "my choice"  # this file's entry
    assert cfg.sources["meta.name"].source == "renamed"  # replaces the base's entry
    assert "line.span_length" not in cfg.sources  # set here without a source: the base's
    # entry described the base's value, so it is dropped
    kept = set(preset.sources) - {"line.spans", "meta.name", "line.span_length"}
    for key in kept:
        assert cfg.sources[key] == preset.sources[key], key


def test_nested_bases_and_relative_paths(tmp_path):
    (tmp_path / "sub").mkdir()
    _write(tmp_path / "a.toml", 'base = "chen2017"\n\n[line]\nspans = 6\nspan_length = 60.0\n')
    _write(tmp_path / "sub" / "b.toml", 'base = "../a.toml"\n\n[line]\nspans = 4\n')
    top = _write(tmp_path / "sub" / "c.toml", 'base = "b.toml"\n\n[messenger]\ntension = 15000.0\n')
    cfg = load_config(top)
    assert cfg.line.spans == 4  # b over a
    assert cfg.line.span_lengths == [60.0] * 4  # from a
    assert cfg.messenger.tension == 15000.0  # c
    assert cfg.contact_wire == load_config("chen2017").contact_wire  # the preset
    raw, label = read_source(top)
    assert "base" not in raw and label == str(top)


@pytest.mark.parametrize("value", ["nowhere.toml", "no-such-preset"])
def test_a_missing_base_is_one_line_naming_base(tmp_path, value):
    path = _write(tmp_path / "mine.toml", f'base = "{value}"\n')
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert msg.startswith(f"base = '{value}' in {path}: neither a preset")
    assert "chen2017" in msg  # the presets allowed
    assert len(msg.splitlines()) == 1


def test_a_base_that_is_not_a_string_is_refused(tmp_path):
    path = _write(tmp_path / "mine.toml", "base = 3\n")
    with pytest.raises(ConfigError, match=r"^base = 3 in .*: must be a preset name"):
        load_config(path)


def test_a_cycle_of_bases_is_one_line_naming_base(tmp_path):
    _write(tmp_path / "a.toml", 'base = "b.toml"\n')
    _write(tmp_path / "b.toml", 'base = "a.toml"\n')
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "a.toml")
    msg = str(info.value)
    assert msg.startswith("base = 'a.toml' in ") and "cycle" in msg
    assert len(msg.splitlines()) == 1
    _write(tmp_path / "self.toml", 'base = "self.toml"\n')
    with pytest.raises(ConfigError, match=r"^base = 'self.toml' in .*cycle"):
        load_config(tmp_path / "self.toml")


def test_the_config_written_with_results_is_the_resolved_one(tmp_path):
    """Reproducibility: a result's config is the merged config in full, not a base reference."""
    path = _write(
        tmp_path / "mine.toml",
        'base = "en50318-2002"\n\n[messenger]\ntension = 16500.0\n\n[sources]\n'
        '"messenger.tension" = { source = "test", confidence = "choice" }\n',
    )
    cfg = load_config(path)
    result = synthetic_result().replace(config=cfg)
    written = load_result(result.write_netcdf(tmp_path / "result.nc"))
    assert written.config == cfg
    text = result.to_dataset().attrs["config_toml"]
    assert "base" not in tomllib.loads(text)
    assert text == to_toml(cfg)
    # and read back on its own, without the base file, it is the same config
    path.unlink()
    again = _write(tmp_path / "again.toml", text)
    assert load_config(again) == cfg


def test_a_sweep_copies_a_file_with_a_base_resolved(tmp_path):
    """The workers load the sweep's copy of the base file (DIR/base.toml): a relative base
    would not be found from there, so the copy is the resolved config in full."""
    from pantodyn.sweep.storage import worker_config

    (tmp_path / "configs").mkdir()
    _write(tmp_path / "configs" / "a.toml", 'base = "chen2017"\n\n[line]\nspans = 6\n')
    path = _write(tmp_path / "configs" / "b.toml", 'base = "a.toml"\n\n[line]\nspans = 4\n')
    out = tmp_path / "sweep"
    out.mkdir()
    copy = worker_config(str(path), path, out)
    assert "base" not in tomllib.loads((out / "base.toml").read_text("utf-8"))
    assert load_config(copy) == load_config(path)
    plain = _write(tmp_path / "plain.toml", "[line]\nspans = 3\n")
    worker_config(str(plain), plain, out)
    assert (out / "base.toml").read_bytes() == plain.read_bytes()  # copied as it is
