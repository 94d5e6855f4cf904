"""`bb-usd validate`: Pixar's and bb-usd's validators over the variant combinations of a building.

A building is built once per module; every defect is made in a copy of it, mostly as an edit in
the copy's edits.usda (the way a user or an LLM would break it), and must be reported by the
rule that owns it.
"""

from __future__ import annotations

import hashlib
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdValidation

import bb_usd  # noqa: F401  (registers the schema plugin first)
from bb_usd.errors import InputError
from bb_usd.usd import schemas as S
from bb_usd.usd import validation as V
from bb_usd.usd.stage import SEMANTIC_TAXONOMY
from bb_usd.usd.validation import registry as registration
from bb_usd.usd.validation import validate_building
from bb_usd.usd.validation.geometry import GEOMETRY_RULE_NAMES


@pytest.fixture(scope="module")
def house(small_house) -> Path:
    return small_house


@dataclass(frozen=True)
class Facts:
    """Prims and variants of the built house, read from its stage (not hard-coded)."""

    wall: Sdf.Path  # a wall with a window under it
    window: Sdf.Path
    other_window: Sdf.Path
    roof: Sdf.Path
    wall_style: str  # the wall's selected style
    window_alt_style: str  # the first window style no window selects
    wall_alt_material: str  # a wall material no wall selects
    wall_mesh: Sdf.Path  # a Mesh under the wall's Geom bound through Geom's binding


@pytest.fixture(scope="module")
def facts(house) -> Facts:
    stage = Usd.Stage.Open(str(house / "building.usda"))
    comps = [p for p in stage.Traverse() if p.IsA(S.COMPONENT_TYPE)]
    cat = {p.GetPath(): p.GetAttribute(S.ATTR_CATEGORY).Get() for p in comps}
    windows = [p for p in comps if cat[p.GetPath()] == "window" and cat.get(p.GetParent().GetPath()) == "wall"]
    wall = windows[0].GetParent()
    roof = next(p for p in comps if cat[p.GetPath()] == "roof")

    def selected(prims, set_name):
        return {p.GetVariantSets().GetVariantSelection(set_name) for p in prims}

    def alternatives(prim, set_name, taken):
        return sorted(set(prim.GetVariantSets().GetVariantSet(set_name).GetVariantNames()) - taken)

    all_windows = [p for p in comps if cat[p.GetPath()] == "window"]
    walls = [p for p in comps if cat[p.GetPath()] == "wall"]
    geom = wall.GetChild("Geom")
    bound_via_geom = [
        m for m in Usd.PrimRange(geom) if m.IsA(UsdGeom.Mesh) and not m.GetRelationship("material:binding").GetTargets()
    ]
    return Facts(
        wall=wall.GetPath(),
        window=windows[0].GetPath(),
        other_window=windows[1].GetPath(),
        roof=roof.GetPath(),
        wall_style=wall.GetVariantSets().GetVariantSelection("style"),
        window_alt_style=alternatives(windows[0], "style", selected(all_windows, "style"))[0],
        wall_alt_material=alternatives(wall, "material", selected(walls, "material"))[0],
        wall_mesh=bound_via_geom[0].GetPath(),
    )


@pytest.fixture(scope="module")
def fresh_report(house):
    return validate_building(house, max_combinations=1000)


def _copy(house: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "broken"
    shutil.copytree(house, dst)
    return dst


def _edit(folder: Path, fn, layer_name: str = "edits.usda") -> None:
    layer = Sdf.Layer.FindOrOpen(str(folder / layer_name))
    fn(layer)
    assert layer.Save()


def _over(layer: Sdf.Layer, path) -> Sdf.PrimSpec:
    return Sdf.CreatePrimInLayer(layer, Sdf.Path(str(path)))


def _attr(layer, path, name, type_name, value) -> None:
    Sdf.AttributeSpec(_over(layer, path), name, type_name).default = value


def _issues(report, rule: str, path: str | None = None, severity: str | None = None):
    return [
        i
        for i in report.issues
        if i.rule == rule and (path is None or i.path == str(path)) and (severity is None or i.severity == severity)
    ]


def _lines(report) -> str:
    return "\n".join(i.line() for i in report.issues)


# --- a generated building -----------------------------------------------------------------------


def test_a_generated_building_has_zero_errors_in_every_combination(fresh_report):
    assert fresh_report.error_count == 0, _lines(fresh_report)
    assert fresh_report.warning_count == 0, _lines(fresh_report)
    assert fresh_report.combinations_available == len(fresh_report.combinations) > 10


def test_every_registered_usd_validator_and_every_bb_rule_ran(fresh_report):
    registered = {
        m.name
        for m in UsdValidation.ValidationRegistry().GetAllValidatorMetadata()
        if not m.isSuite and not m.name.startswith("bbtest:")
    }
    ours_outside_usd = set(GEOMETRY_RULE_NAMES)  # the geometry section checks payload files directly
    assert {n for n in fresh_report.validators if not n.startswith("bbtest:")} == registered | ours_outside_usd
    assert set(V.RULE_NAMES) <= set(fresh_report.validators)
    assert {
        "usdValidation:CompositionErrorTest",
        "usdGeomValidators:StageMetadataChecker",
        "usdUtilsValidators:MissingReferenceValidator",
    } <= set(fresh_report.usd_validators)
    assert not (set(V.RULE_NAMES) | ours_outside_usd) & set(fresh_report.usd_validators)


def test_validation_writes_nothing(house):
    def snapshot():
        return {
            str(p.relative_to(house)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(house.rglob("*"))
            if p.is_file()
        }

    before = snapshot()
    validate_building(house, max_combinations=4)
    assert snapshot() == before


def test_summary_and_line_format(house):
    report = validate_building(house, max_combinations=3)
    payloads = len(list((house / "geometry").rglob("*.usdc")))
    assert report.summary().startswith(
        f"validated 3 variant combinations and the geometry of {payloads} payload "
        f"files of {house / 'building.usda'}: 0 errors, 0 warnings"
    )
    issue = V.Issue(
        "error", "/Building/Wall_0000/Window_0005", "bb:openingAttached", "window is not attached to a wall"
    )
    assert (
        issue.line() == "error  /Building/Wall_0000/Window_0005  bb:openingAttached  window is not attached to a wall"
    )
    assert (
        V.Issue("warning", "/B", "r", "m", combination="wall style=plain").line()
        == "warning  /B  r  m [with wall style=plain]"
    )


# --- variant combinations -----------------------------------------------------------------------


def test_combinations_are_capped_deduplicated_and_round_robin(house, fresh_report):
    assert validate_building(house, max_combinations=1).combinations == [V.DEFAULT_COMBINATION]
    capped = validate_building(house, max_combinations=5)
    assert len(capped.combinations) == 5 and capped.combinations_available == fresh_report.combinations_available
    assert "more not checked" in capped.summary()
    labels = fresh_report.combinations
    assert labels[0] == V.DEFAULT_COMBINATION and len(set(labels)) == len(labels)
    groups = {label.split("=")[0] for label in labels[1:]}  # e.g. "wall style"
    assert {"wall style", "wall material", "window style", "door style", "roof style"} <= groups
    # round-robin: the first len(groups) alternatives cover every group once
    assert {label.split("=")[0] for label in labels[1 : 1 + len(groups)]} == groups


def test_a_defect_in_one_material_variant_is_found_in_that_combination_only(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    variant_geom = (
        Sdf.Path(str(facts.wall)).AppendVariantSelection("material", facts.wall_alt_material).AppendChild("Geom")
    )
    _edit(
        broken,
        lambda layer: Sdf.RelationshipSpec(
            _over(layer, variant_geom), "material:binding", custom=False
        ).targetPathList.ClearEditsAndMakeExplicit(),
    )
    assert validate_building(broken, max_combinations=1).error_count == 0
    report = validate_building(broken)
    found = _issues(report, "bb:materialBound", facts.wall_mesh, "error")
    assert found, _lines(report)
    assert found[0].combination == f"wall material={facts.wall_alt_material}"


# --- each rule catches its defect ---------------------------------------------------------------


def test_missing_selected_payload(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    (broken / "geometry" / facts.wall.name / f"{facts.wall_style}.usdc").unlink()
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:payloadResolves", facts.wall, "error"), _lines(report)
    assert _issues(report, "usdValidation:CompositionErrorTest", facts.wall.AppendChild("Geom"), "error")
    assert report.error_count >= 2


def test_missing_unselected_payload_is_found_without_and_with_switching(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    (broken / "geometry" / facts.window.name / f"{facts.window_alt_style}.usdc").unlink()
    report = validate_building(broken)
    ours = _issues(report, "bb:payloadResolves", facts.window, "error")
    assert ours and ours[0].combination is None, _lines(report)  # all variants, as authored
    assert facts.window_alt_style in ours[0].message
    pixar = _issues(report, "usdValidation:CompositionErrorTest", facts.window.AppendChild("Geom"))
    assert pixar and pixar[0].combination == f"window style={facts.window_alt_style}", _lines(report)


def test_payload_layer_without_a_default_prim(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    name = f"geometry/{facts.window.name}/{facts.window_alt_style}.usdc"
    _edit(broken, lambda layer: setattr(layer, "defaultPrim", ""), name)
    report = validate_building(broken, max_combinations=1)
    assert any("no defaultPrim" in i.message for i in _issues(report, "bb:payloadResolves", facts.window)), _lines(
        report
    )
    assert _issues(report, "bb:stageMetadata", name, "error")


def test_negative_size(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: _attr(layer, facts.wall, S.ATTR_SIZE, Sdf.ValueTypeNames.Float3, Gf.Vec3f(1, -2, 3)))
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:positiveSize", facts.wall, "error"), _lines(report)


def test_infinite_size(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(
        broken,
        lambda layer: _attr(layer, facts.roof, S.ATTR_SIZE, Sdf.ValueTypeNames.Float3, Gf.Vec3f(1, float("inf"), 3)),
    )
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:positiveSize", facts.roof, "error"), _lines(report)


def _target(layer, path, *targets) -> None:
    rel = Sdf.RelationshipSpec(_over(layer, path), S.REL_ATTACHMENT_TARGET, custom=False)
    rel.targetPathList.explicitItems = [Sdf.Path(str(t)) for t in targets]


def test_window_attached_to_a_roof(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: _target(layer, facts.window, facts.roof))
    report = validate_building(broken, max_combinations=1)
    found = _issues(report, "bb:openingAttached", facts.window, "error")
    assert found and "not attached to a wall" in found[0].message, _lines(report)
    assert not _issues(report, "bb:attachmentTarget")  # the roof is a valid target prim


def test_attachment_removed_is_an_error_or_a_warning_when_floating(house, facts, tmp_path):
    broken = _copy(house, tmp_path)

    def edit(layer):
        for path in (facts.window, facts.other_window):
            _over(layer, path).SetInfo("apiSchemas", Sdf.TokenListOp.Create(deletedItems=[S.ATTACHMENT_API]))
        _attr(layer, facts.other_window, S.ATTR_FLOATING, Sdf.ValueTypeNames.Bool, True)

    _edit(broken, edit)
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:openingAttached", facts.window, "error"), _lines(report)
    assert _issues(report, "bb:openingAttached", facts.other_window, "warning"), _lines(report)
    assert not _issues(report, "bb:openingAttached", facts.other_window, "error")


def test_attachment_target_missing_or_not_a_component(house, facts, tmp_path):
    broken = _copy(house, tmp_path)

    def edit(layer):
        _target(layer, facts.window, "/Building/NoSuchWall")
        _target(layer, facts.other_window, "/Building/Looks")

    _edit(broken, edit)
    report = validate_building(broken, max_combinations=1)
    assert any("does not exist" in i.message for i in _issues(report, "bb:attachmentTarget", facts.window, "error"))
    assert any(
        "not a BBComponent" in i.message for i in _issues(report, "bb:attachmentTarget", facts.other_window, "error")
    ), _lines(report)


@pytest.mark.parametrize("layer_name", ["building.usda", "layout.usda"])
def test_fallback_prim_types_stripped(house, tmp_path, layer_name):
    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: layer.pseudoRoot.ClearInfo("fallbackPrimTypes"), layer_name)
    report = validate_building(broken, max_combinations=1)
    found = _issues(report, "bb:stageMetadata", layer_name, "error")
    assert {S.BUILDING_TYPE, S.COMPONENT_TYPE} <= {t for i in found for t in S.FALLBACK_PRIM_TYPES if t in i.message}, (
        _lines(report)
    )


def test_up_axis_of_an_unselected_payload_layer(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    name = f"geometry/{facts.window.name}/{facts.window_alt_style}.usdc"
    _edit(broken, lambda layer: layer.pseudoRoot.SetInfo("upAxis", "Y"), name)
    report = validate_building(broken, max_combinations=1)
    assert any("upAxis" in i.message for i in _issues(report, "bb:stageMetadata", name, "error")), _lines(report)


def test_wrong_kind_breaks_the_model_hierarchy(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: setattr(_over(layer, facts.wall), "kind", "component"))
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:modelHierarchy", facts.wall, "error"), _lines(report)
    assert _issues(report, "bb:modelHierarchy", facts.window, "error")  # its parent is no group now


def test_geom_that_is_not_a_component(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: setattr(_over(layer, facts.roof.AppendChild("Geom")), "kind", "subcomponent"))
    report = validate_building(broken, max_combinations=1)
    found = _issues(report, "bb:modelHierarchy", facts.roof.AppendChild("Geom"), "error")
    assert any("payload" in i.message for i in found) and any("expected component" in i.message for i in found), _lines(
        report
    )


def test_nested_payload(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    mesh = facts.wall_mesh

    def edit(layer):
        spec = _over(layer, mesh)
        spec.payloadList.prependedItems = [Sdf.Payload(f"./geometry/{facts.wall.name}/{facts.wall_style}.usdc")]
        spec.kind = "component"

    _edit(broken, edit)
    report = validate_building(broken, max_combinations=1)
    assert any("nested below" in i.message for i in _issues(report, "bb:modelHierarchy", mesh, "error")), _lines(report)


def test_material_binding_removed(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(
        broken,
        lambda layer: Sdf.RelationshipSpec(
            _over(layer, facts.wall.AppendChild("Geom")), "material:binding", custom=False
        ).targetPathList.ClearEditsAndMakeExplicit(),
    )
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:materialBound", facts.wall_mesh, "error"), _lines(report)


def test_semantics_label_removed_or_wrong(house, facts, tmp_path):
    broken = _copy(house, tmp_path)

    def edit(layer):
        _over(layer, facts.wall).SetInfo(
            "apiSchemas", Sdf.TokenListOp.Create(deletedItems=[f"SemanticsLabelsAPI:{SEMANTIC_TAXONOMY}"])
        )
        _attr(layer, facts.roof, f"semantics:labels:{SEMANTIC_TAXONOMY}", Sdf.ValueTypeNames.TokenArray, ["wall"])

    _edit(broken, edit)
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:semanticsLabel", facts.wall, "error"), _lines(report)
    assert _issues(report, "bb:semanticsLabel", facts.roof, "error"), _lines(report)


def test_extents_hint_blocked_or_inverted(house, facts, tmp_path):
    broken = _copy(house, tmp_path)

    def edit(layer):
        _attr(layer, facts.wall, "extentsHint", Sdf.ValueTypeNames.Float3Array, Sdf.ValueBlock())
        _attr(
            layer,
            facts.roof.AppendChild("Geom"),
            "extentsHint",
            Sdf.ValueTypeNames.Float3Array,
            [Gf.Vec3f(1, 1, 1), Gf.Vec3f(0, 0, 0)],
        )

    _edit(broken, edit)
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "bb:extentsHint", facts.wall, "error"), _lines(report)
    assert _issues(report, "bb:extentsHint", facts.roof.AppendChild("Geom"), "error"), _lines(report)


def test_corrupt_sublayer_is_reported_not_a_crash(house, tmp_path):
    broken = _copy(house, tmp_path)
    (broken / "edits.usda").write_text("#usda 1.0\nthis is not usda {{{\n")
    report = validate_building(broken, max_combinations=1)
    assert _issues(report, "usdValidation:CompositionErrorTest", severity="error"), _lines(report)


# --- our validators are UsdValidation validators -------------------------------------------------


def test_bb_rules_run_inside_a_validation_context(house, facts, tmp_path):
    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: _attr(layer, facts.wall, S.ATTR_SIZE, Sdf.ValueTypeNames.Float3, Gf.Vec3f(0, 1, 1)))
    V.register_validators()
    stage = Usd.Stage.Open(str(broken / "building.usda"))
    for context in (
        UsdValidation.ValidationContext(keywords=[V.KEYWORD]),
        UsdValidation.ValidationContext([Tf.Type.FindByName(S.COMPONENT_TFTYPE)]),
    ):
        errors = context.Validate(stage)
        names = {(e.GetValidator().GetMetadata().name, str(e.GetSites()[0].GetPrim().GetPath())) for e in errors}
        assert ("bb:positiveSize", str(facts.wall)) in names


def test_bb_rules_name_tftypes_in_schema_types():
    for validator in V.register_validators():
        metadata = validator.GetMetadata()
        assert metadata.name in V.RULE_NAMES and V.KEYWORD in metadata.GetKeywords()
        for type_name in metadata.GetSchemaTypes():
            assert Tf.Type.FindByName(type_name), type_name
    assert (
        S.COMPONENT_TFTYPE
        in UsdValidation.ValidationRegistry().GetOrLoadValidatorByName("bb:positiveSize").GetMetadata().GetSchemaTypes()
    )


def test_the_alias_trap_is_real_and_registration_refuses_it(house, monkeypatch):
    """Why schemaTypes must be TfType names: a validator keyed by the alias never runs."""
    registry = UsdValidation.ValidationRegistry()
    ran = []
    if not registry.HasValidator("bbtest:alias"):
        registry.RegisterPrimValidator(
            UsdValidation.ValidatorMetadata(name="bbtest:alias", schemaTypes=[S.COMPONENT_TYPE]),
            lambda prim, t: ran.append(prim) or [],
        )
    stage = Usd.Stage.Open(str(house / "building.usda"))
    UsdValidation.ValidationContext([registry.GetOrLoadValidatorByName("bbtest:alias")]).Validate(stage)
    assert ran == []

    class AliasRule(V.Rule):
        name = "bbtest:aliasRule"
        description = "keyed by the alias"
        schema_types = (S.COMPONENT_TYPE,)

    monkeypatch.setattr(registration, "RULES", (AliasRule(),))
    with pytest.raises(RuntimeError, match="not a TfType name"):
        V.register_validators()


def test_a_bug_in_a_rule_is_raised_not_swallowed(house, monkeypatch):
    rule = next(r for r in V.RULES if r.name == "bb:positiveSize")

    def boom(prim, run):
        raise ZeroDivisionError("rule bug")

    monkeypatch.setattr(rule, "check_prim", boom)
    with pytest.raises(ZeroDivisionError):
        validate_building(house, max_combinations=1)


# --- bad input and the CLI ----------------------------------------------------------------------


def test_missing_folder_or_root_layer_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such folder"):
        validate_building(tmp_path / "nope")
    with pytest.raises(InputError, match="no building.usda"):
        validate_building(tmp_path)


def test_cli_exit_codes(house, facts, tmp_path, bb_usd):
    def _cli(*args):
        return bb_usd("validate", *args)

    good = _cli(house, "--max-combinations", "2")
    assert good.returncode == 0, good.stdout + good.stderr
    assert good.stdout.strip().splitlines()[-1].startswith("validated 2 variant combinations")

    broken = _copy(house, tmp_path)
    _edit(broken, lambda layer: _target(layer, facts.window, facts.roof))
    bad = _cli(broken, "--max-combinations", "1")
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert any(line.startswith(f"error  {facts.window}  bb:openingAttached  ") for line in bad.stdout.splitlines())
    assert "1 error" in bad.stdout.splitlines()[-1]

    missing = _cli(tmp_path / "nope")
    assert missing.returncode == 2
    assert missing.stderr.strip().splitlines() == [f"bb-usd: error: {tmp_path / 'nope'}: no such folder"]
    assert missing.stdout == ""
