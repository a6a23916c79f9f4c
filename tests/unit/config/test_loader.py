"""Loading configs: presets, files, ``--set``-style overrides, readable one-line errors."""

from __future__ import annotations

import pytest

from pantodyn.config import (
    ConfigError,
    ModelConfig,
    config_from_dict,
    load_config,
    parse_overrides,
    preset_names,
)

# ---------------------------------------------------------------------------- parse_overrides


@pytest.mark.parametrize(
    "item, key, value",
    [
        ("line.spans=3", "line.spans", 3),
        ("line.span_length=55.5", "line.span_length", 55.5),
        ("droppers.tension_stiffness=1e5", "droppers.tension_stiffness", 1e5),
        ("damping.beta=-2.5E-4", "damping.beta", -2.5e-4),
        ("a.flag=true", "a.flag", True),
        ("a.flag=false", "a.flag", False),
        ("line.dropper_positions=[4.5, 10, 20.25]", "line.dropper_positions", [4.5, 10, 20.25]),
        ("analysis.spans=[]", "analysis.spans", []),
        ('meta.name="with spaces"', "meta.name", "with spaces"),
        ("meta.name='single'", "meta.name", "single"),
        ("line.presag.between=end-droppers", "line.presag.between", "end-droppers"),
        ("meta.name=two words", "meta.name", "two words"),
        ("  line.spans = 4  ", "line.spans", 4),
        ("meta.description=a=b", "meta.description", "a=b"),
        ("meta.description=", "meta.description", ""),
        ("line.presag={ kind = 'none' }", "line.presag", {"kind": "none"}),
    ],
)
def test_parse_overrides_reads_toml_values(item, key, value):
    out = parse_overrides([item])
    assert out == {key: value}
    assert type(out[key]) is type(value)


def test_parse_overrides_keeps_order_and_last_wins():
    out = parse_overrides(["line.spans=3", "mesh.element_length=0.25", "line.spans=4"])
    assert out == {"line.spans": 4, "mesh.element_length": 0.25}


def test_parse_overrides_passes_mappings_and_none():
    assert parse_overrides(None) == {}
    assert parse_overrides([]) == {}
    mapping = {"line.spans": 3}
    out = parse_overrides(mapping)
    assert out == mapping and out is not mapping


@pytest.mark.parametrize("item", ["line.spans", "=3", "  =3", ""])
def test_parse_overrides_rejects_malformed_items(item):
    with pytest.raises(ConfigError, match="not of the form section.key=value") as info:
        parse_overrides([item])
    assert len(str(info.value).splitlines()) == 1


# ------------------------------------------------------------------------- loading and applying


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)


def test_overrides_reach_nested_sections():
    cfg = load_config(
        "en50318-2002",
        [
            "line.spans=3",
            "analysis.spans=[2]",
            "line.presag.midspan=0.08",
            "line.presag.between=supports",
            "line.span_length=[55, 60, 65]",
            "messenger.tension=15000",
            'meta.name="short"',
        ],
    )
    assert cfg.line.spans == 3
    assert cfg.line.presag.midspan == 0.08
    assert cfg.line.presag.between == "supports"
    assert cfg.line.span_lengths == [55.0, 60.0, 65.0]
    assert cfg.messenger.tension == 15000.0
    assert isinstance(cfg.messenger.tension, float)
    assert cfg.meta.name == "short"
    # values not overridden keep the preset's
    base = load_config("en50318-2002")
    assert cfg.contact_wire == base.contact_wire
    assert cfg.line.presag.kind == base.line.presag.kind
    # sources: the overridden values say so, the others keep the preset's
    overridden = {
        "line.spans",
        "analysis.spans",
        "line.presag.midspan",
        "line.presag.between",
        "line.span_length",
        "messenger.tension",
        "meta.name",
    }
    for key, note in cfg.sources.items():
        if key in overridden:
            assert note.source.startswith(f"override {key} = "), key
        else:
            assert note == base.sources[key], key


def test_overrides_as_a_mapping_equal_the_string_form():
    a = load_config("chen2017", ["line.spans=4", "analysis.spans=[2, 3]"])
    b = load_config("chen2017", {"line.spans": 4, "analysis.spans": [2, 3]})
    assert a.model_dump() == b.model_dump()


def test_override_may_switch_the_dropper_stiffness_kind_through_a_mapping():
    cfg = load_config(
        "en50318-2002", {"droppers.axial_rigidity": None, "droppers.tension_stiffness": 1e5}
    )
    assert cfg.droppers.tension_stiffness == 1e5
    assert cfg.droppers.axial_rigidity is None


def test_load_from_a_config_object_leaves_it_unchanged():
    base = load_config("en50318-2002")
    before = base.model_dump()
    cfg = load_config(base, ["line.presag.midspan=0.0"])
    assert cfg.line.presag.midspan == 0.0
    assert base.model_dump() == before
    assert load_config(base).model_dump() == before


def test_load_from_a_toml_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        '[meta]\nname = "mine"\n\n[line]\nspans = 2\nspan_length = [40.0, 45.0]\n'
        "dropper_positions = [5.0, 20.0, 35.0]\n\n[droppers]\n"
        "tension_stiffness = 1.0e5\naxial_rigidity = 2.0e5\n",
        encoding="utf-8",
    )
    # the file gives both dropper stiffnesses: rejected, naming the section
    with pytest.raises(ConfigError, match="droppers"):
        load_config(path)
    cfg = load_config(path, {"droppers.axial_rigidity": None})
    assert cfg.meta.name == "mine"
    assert cfg.line.span_lengths == [40.0, 45.0]
    assert cfg.droppers.tension_stiffness == 1e5
    # a str path works as well as a Path; defaults fill the rest
    assert load_config(str(path), {"droppers.axial_rigidity": None}) == cfg
    assert cfg.messenger == ModelConfig().messenger


def test_unknown_preset_or_file_names_it_and_lists_the_presets(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_config("no-such-preset")
    msg = str(info.value)
    assert "'no-such-preset'" in msg
    for name in preset_names():
        assert name in msg
    assert len(msg.splitlines()) == 1
    with pytest.raises(ConfigError, match="neither a preset"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="neither a preset"):
        load_config(tmp_path)  # a folder is not a file


def test_bad_toml_is_a_config_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[line\nspans = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid TOML") as info:
        load_config(path)
    assert str(path) in str(info.value)
    assert len(str(info.value).splitlines()) == 1


@pytest.mark.parametrize(
    "key, names",
    [
        ("foo.bar=1", ["foo.bar", "'foo'", "line", "messenger"]),
        ("line.foo=1", ["line.foo", "'foo'", "spans", "dropper_positions"]),
        ("line.presag.depth=1", ["line.presag.depth", "'depth'", "midspan"]),
        ("messenger.tension_n=1", ["messenger.tension_n", "'tension_n'", "tension"]),
        ("droppers.stiffness=1", ["droppers.stiffness", "'stiffness'", "axial_rigidity"]),
    ],
)
def test_unknown_key_is_named_with_the_fields_allowed(key, names):
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", [key])
    msg = str(info.value)
    for name in names:
        assert name in msg
    assert len(msg.splitlines()) == 1


def test_override_below_a_value_is_rejected():
    with pytest.raises(ConfigError, match="'line.spans' is not a section"):
        load_config("en50318-2002", ["line.spans.x=1"])
    with pytest.raises(ConfigError, match="is not a section"):
        load_config("en50318-2002", ["line.dropper_positions.0=1"])


# Each case: overrides, then strings the one-line message must contain (field and value).
BAD_VALUES = {
    "negative-tension": (["messenger.tension=-5"], ["messenger.tension", "-5", "greater than 0"]),
    "zero-tension": (["contact_wire.tension=0"], ["contact_wire.tension", "0"]),
    "inf-tension": (["messenger.tension=inf"], ["messenger.tension", "inf", "finite"]),
    "nan-presag": (["line.presag.midspan=nan"], ["line.presag.midspan", "nan"]),
    "zero-spans": (["line.spans=0"], ["line.spans", "0"]),
    "fractional-spans": (["line.spans=2.5"], ["line.spans", "2.5", "integer"]),
    "text-spans": (["line.spans=abc"], ["line.spans", "'abc'", "integer"]),
    "compression-ratio": (["droppers.compression_ratio=2"], ["droppers.compression_ratio", "2"]),
    "negative-compression": (["droppers.compression_ratio=-0.5"], ["compression_ratio", "-0.5"]),
    "droppers-decreasing": (
        ["line.dropper_positions=[10, 5]"],
        ["line.dropper_positions", "[10.0, 5.0]", "increasing"],
    ),
    "droppers-repeated": (
        ["line.dropper_positions=[5, 5]"],
        ["line.dropper_positions", "[5.0, 5.0]", "increasing"],
    ),
    "droppers-past-span": (
        ["line.dropper_positions=[5, 60]"],
        ["line.dropper_positions", "[5.0, 60.0]", "(0, 55)"],
    ),
    "droppers-at-support": (
        ["line.dropper_positions=[0, 20]"],
        ["line.dropper_positions", "[0.0, 20.0]", "inside"],
    ),
    "droppers-negative": (["line.dropper_positions=[-1, 20]"], ["line.dropper_positions", "-1"]),
    "droppers-none": (["line.dropper_positions=[]"], ["line.dropper_positions", "[]"]),
    "droppers-not-a-list": (["line.dropper_positions=4.5"], ["line.dropper_positions", "4.5"]),
    "droppers-past-shortest-span": (
        ["line.spans=2", "analysis.spans=[]", "line.span_length=[55, 45]"],
        ["line.dropper_positions", "50.5", "(0, 45)"],
    ),
    "span-length-count": (
        ["line.span_length=[50, 55]"],
        ["line.span_length", "[50.0, 55.0]", "2 values", "line.spans = 10"],
    ),
    "span-length-zero": (["line.span_length=0"], ["line.span_length", "0", "> 0"]),
    "span-length-negative-item": (
        ["line.spans=2", "analysis.spans=[]", "line.span_length=[50, -1]"],
        ["line.span_length", "-1"],
    ),
    "both-stiffnesses": (
        ["droppers.tension_stiffness=1e5"],
        ["tension_stiffness", "axial_rigidity", "100000.0", "200000.0", "exactly one"],
    ),
    "presag-kind": (["line.presag.kind=circular"], ["line.presag.kind", "'circular'"]),
    "presag-negative": (["line.presag.midspan=-0.01"], ["line.presag.midspan", "-0.01"]),
    "presag-one-dropper": (
        ["line.dropper_positions=[27.5]"],
        ["line.presag.between", "end-droppers", "two droppers"],
    ),
    "name-not-text": (["meta.name=3"], ["meta.name", "3", "string"]),
    "section-not-table": (["messenger=1"], ["messenger", "1"]),
    "pantograph-lengths": (["pantograph.stiffness=[1.0]"], ["pantograph.stiffness", "1 values"]),
    "uplift-mass": (["pantograph.uplift_mass=5"], ["pantograph.uplift_mass", "5"]),
    "analysis-spans": (
        ["analysis.spans=[0]"],
        ["analysis.spans", "0", "greater than or equal to 1"],
    ),
    "element-length": (["mesh.element_length=0"], ["mesh.element_length", "0"]),
    "support-kind": (["supports.kind=rigid"], ["supports.kind", "'rigid'"]),
}


@pytest.mark.parametrize("overrides, needles", BAD_VALUES.values(), ids=BAD_VALUES.keys())
def test_bad_value_names_field_and_value_on_one_line(overrides, needles):
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", overrides)
    msg = str(info.value)
    lines = msg.splitlines()
    assert lines, "empty message"
    assert all(line.startswith("config error: ") for line in lines), msg
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


# A bad item of span_length (a float-or-list union) was reported once per union member by
# pydantic (two lines for one problem); the loader now reports the member the value was meant for
@pytest.mark.parametrize("overrides", [v[0] for v in BAD_VALUES.values()], ids=BAD_VALUES.keys())
def test_one_problem_gives_one_line(overrides):
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", overrides)
    assert len(str(info.value).splitlines()) == 1, str(info.value)


@pytest.mark.parametrize(
    "overrides, needles",
    [
        (
            ["line.spans=3", "analysis.spans=[]", "line.span_length=[55, -1, 55]"],
            ["line.span_length[1] = -1", "greater than 0"],
        ),
        (["line.span_length=nan"], ["line.span_length = nan", "finite number", "list"]),
        (["line.span_length=[[1, 2]]"], ["line.span_length[0] = [1, 2]", "valid number"]),
        (["simulation.rk4_substeps=0"], ["simulation.rk4_substeps = 0", ">= 1", "'auto'"]),
        (["simulation.rk4_substeps='x'"], ["simulation.rk4_substeps = 'x'", "'auto'"]),
    ],
    ids=["list-item", "nan", "nested-list", "substeps-zero", "substeps-text"],
)
def test_a_union_field_gives_one_line_for_the_member_meant(overrides, needles):
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", overrides)
    msg = str(info.value)
    assert len(msg.splitlines()) == 1, msg
    for needle in needles:
        assert needle.replace(">= 1", "greater than or equal to 1") in msg, msg


def test_several_problems_give_one_line_naming_each():
    with pytest.raises(ConfigError) as info:
        load_config(
            "en50318-2002",
            ["messenger.tension=-5", "mesh.element_length=0", "droppers.compression_ratio=2"],
        )
    lines = str(info.value).splitlines()
    assert len(lines) == 1
    for field in ("messenger.tension", "mesh.element_length", "droppers.compression_ratio"):
        assert lines[0].count(field) == 1, lines[0]


def test_many_problems_show_the_first_three_and_name_the_rest():
    bad = [f"{k}=-1" for k in ("messenger.tension", "messenger.linear_mass", "mesh.element_length")]
    bad += ["contact_wire.tension=-1", "contact_wire.linear_mass=-1"]
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", bad)
    msg = str(info.value)
    assert len(msg.splitlines()) == 1
    assert msg.count("Input should be") == 3 and "(and 2 more: " in msg, msg


@pytest.mark.parametrize(
    "value, needle",
    [("true", "line.spans = True"), ('"5"', "line.spans = '5'"), ("5.0", "line.spans = 5.0")],
)
def test_a_value_of_the_wrong_type_is_refused_not_converted(value, needle):
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", [f"line.spans={value}"])
    assert needle in str(info.value) and "valid integer (>= 1, <= 1000)" in str(info.value)


def test_config_from_dict_reports_unknown_and_missing_fields():
    with pytest.raises(ConfigError, match=r"line.span = 3: unknown field \(spans, span_length, "):
        config_from_dict({"line": {"span": 3}})
    with pytest.raises(ConfigError, match=r"wires = \{...\}: unknown section \(meta, line, "):
        config_from_dict({"wires": {"tension": 3}})
    with pytest.raises(ConfigError, match="messenger.tension: required field is missing"):
        config_from_dict({"messenger": {"linear_mass": 1.0, "bending_stiffness": 1.0}})


def test_a_preset_shortens_with_its_analysis_section_reset():
    cfg = load_config("en50318-2002", ["line.spans=3", "analysis.spans=[]"])
    assert cfg.line.spans == 3
    assert cfg.analysis.spans == []


def test_package_docstring_example_loads():
    # the analysis section is checked against the line when a run needs it, not at load time
    load_config("en50318-2002", overrides=["line.spans=5"])


def test_an_override_replaces_the_source_of_its_value():
    cfg = load_config("en50318-2002", ["contact_wire.tension=22000"])
    note = cfg.sources["contact_wire.tension"]
    assert note.confidence == "choice" and "override contact_wire.tension" in note.source
    # the other values keep the preset's sources
    assert (
        cfg.sources["messenger.tension"] == load_config("en50318-2002").sources["messenger.tension"]
    )


def test_a_file_that_is_not_utf8_is_one_line(tmp_path):
    # was an internal error (UnicodeDecodeError, exit 3)
    path = tmp_path / "line.toml"
    path.write_bytes(b"\xff\xfe[line]\n")
    with pytest.raises(ConfigError, match="is not UTF-8 text") as info:
        load_config(str(path))
    assert str(path) in str(info.value) and len(str(info.value).splitlines()) == 1


def test_an_override_on_a_config_whose_sources_is_not_a_table_is_one_line():
    # was an internal error (TypeError: 'int' object does not support item assignment)
    with pytest.raises(ConfigError, match=r"sources = 1: must be a table"):
        load_config("en50318-2002", ["sources=1", "line.spans=3"])


@pytest.mark.parametrize(
    "overrides, needles",
    [
        (["mesh.element_length=5"], ["mesh.element_length = 5", "shortest dropper bay 4.5 m"]),
        (["ends.extension=1e308"], ["mesh.element_length = 0.2", "elements per wire"]),
        (["line.spans=1000", "mesh.element_length=0.05"], ["1.1e+06 elements per wire"]),
    ],
    ids=["element-longer-than-a-bay", "extension-huge", "too-many-elements"],
)
def test_a_mesh_that_does_not_fit_the_line_is_refused(overrides, needles):
    with pytest.raises(ConfigError) as info:
        load_config("en50318-2002", overrides)
    msg = str(info.value)
    assert len(msg.splitlines()) == 1
    for needle in needles:
        assert needle in msg, msg
