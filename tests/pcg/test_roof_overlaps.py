"""Overlapping roofs of one building: the larger owns the overlap, the other is trimmed against
what the owner is in its selected style (a flat owner: its whole box), so no roof stands inside
another; the owner's style is an input of the roofs it covers."""

import json

import pytest
from manifold3d import Manifold, OpType
from pxr import Sdf, Usd

from bb_usd.assets.library import load_library
from bb_usd.cli import main as cli_main
from bb_usd.layout import Component, Generator, RuleLayout, Style
from bb_usd.options import BuildOptions
from bb_usd.pcg.build import all_inputs, component_parts, geometry_path, inputs_hash
from bb_usd.pcg.parts import box, to_manifold
from bb_usd.pcg.payload import payload_inputs_hash
from bb_usd.pcg.placement import centre_of
from bb_usd.pipeline import build
from bb_usd.usd.classes import choices_path
from bb_usd.usd.edits import rebuild, stale_components
from bb_usd.usd.read_stage import open_building
from bb_usd.usd.stage import EDITS_FILE
from bb_usd.usd.validation import validate_building
from bb_usd.usd.validation.combinations import variant_combinations

LIBRARY = load_library()
MATERIAL = LIBRARY.materials("roof")[0]


def crossing_roofs(main_style: str, wing_style: str, wing_at=(3.0, 5.0)) -> RuleLayout:
    """A 10 x 6 m roof and a 4 x 8 m one crossing it (no walls: each keeps its own box)."""
    roofs = [
        ("Roof_0000", (0.0, 0.0, 3.5), (10.0, 6.0, 2.0), main_style),
        ("Roof_0001", (*wing_at, 3.5), (4.0, 8.0, 2.0), wing_style),
    ]
    return RuleLayout(
        scale_m=10,
        generator=Generator(source="user"),
        components=[
            Component(id=i, category="roof", center_m=c, size_m=s, style=Style(family=f, material=MATERIAL))
            for i, c, s, f in roofs
        ],
    )


def solid(layout: RuleLayout, roof_id: str, style: str | None = None) -> Manifold:
    """A roof's parts, in its style (or `style`), as one solid in layout coordinates."""
    comp = layout.component(roof_id)
    assert comp is not None and comp.style is not None
    parts = component_parts(all_inputs(layout)[roof_id], style or comp.style.family, LIBRARY)
    pieces = [to_manifold(p.vertices, p.triangles, p.name) for p in parts if len(p.triangles)]
    return Manifold.batch_boolean(pieces, OpType.Add).translate(tuple(centre_of(comp)))


def untrimmed(layout: RuleLayout, roof_id: str) -> Manifold:
    alone = layout.model_copy(update={"components": [layout.component(roof_id)]})
    return solid(alone, roof_id)


def test_the_larger_roof_owns_the_overlap_and_only_the_other_records_it():
    inputs = all_inputs(crossing_roofs("gable", "hip"))
    assert inputs["Roof_0000"].covering == ()
    assert [(c.style, c.shift) for c in inputs["Roof_0001"].covering] == [("gable", (-3.0, -5.0, 0.0))]
    apart = all_inputs(crossing_roofs("gable", "hip", wing_at=(20.0, 20.0)))
    assert apart["Roof_0001"].covering == ()


@pytest.mark.parametrize("main,wing", [("gable", "gable"), ("hip", "gable"), ("gable", "flat"), ("mansard", "hip")])
def test_a_covered_roof_gives_up_what_lies_inside_a_pitched_owner_and_nothing_it_shows(main, wing):
    layout = crossing_roofs(main, wing)
    owner, covered = solid(layout, "Roof_0000"), solid(layout, "Roof_0001")
    whole = untrimmed(layout, "Roof_0001")
    assert (whole ^ owner).volume() > 1.0  # they did overlap
    assert (covered ^ owner).volume() == pytest.approx(0.0, abs=1e-6)
    # Only hidden volume went: the two roofs still fill what their untrimmed solids did.
    assert (covered + owner).volume() == pytest.approx((whole + owner).volume(), rel=1e-6)


@pytest.mark.parametrize("wing", ["flat", "gable"])
def test_nothing_of_a_covered_roof_stands_within_a_flat_owners_parapet(wing):
    layout = crossing_roofs("flat", wing)
    owner_inputs = all_inputs(layout)["Roof_0001"].covering[0].inputs
    # The flat owner's box as built (its parapet's height), in layout coordinates.
    owner_box = solid(layout, "Roof_0000").bounding_box()
    enclosed = box(owner_box[:3], owner_box[3:])
    assert owner_inputs.size[2] <= 2.0
    assert (whole_overlap := (untrimmed(layout, "Roof_0001") ^ enclosed).volume()) > 1.0, whole_overlap
    assert (solid(layout, "Roof_0001") ^ enclosed).volume() == pytest.approx(0.0, abs=1e-6)


def test_restyling_the_owner_changes_the_covered_roofs_inputs_and_not_the_reverse():
    def hashes(main, wing):
        inputs = all_inputs(crossing_roofs(main, wing))
        return {rid: inputs_hash(inputs[rid], LIBRARY) for rid in inputs}

    base = hashes("gable", "hip")
    owner_restyled, covered_restyled = hashes("flat", "hip"), hashes("gable", "flat")
    assert owner_restyled["Roof_0000"] == base["Roof_0000"] and owner_restyled["Roof_0001"] != base["Roof_0001"]
    assert covered_restyled == base  # a roof's own style is never in its hash


L_HOUSE = {
    "prompt": "a house with a wing",
    "seed": 0,
    "boxes": [
        *(
            {"category": "wall", "center": c, "size": s}
            for c, s in [
                ([0, -4, 3], [10, 0.3, 6]),
                ([0, 4, 3], [10, 0.3, 6]),
                ([-5, 0, 3], [0.3, 8, 6]),
                ([5, 0, 3], [0.3, 8, 6]),
                ([1, 7, 3], [0.3, 6, 6]),
                ([5, 7, 3], [0.3, 6, 6]),
                ([3, 10, 3], [4.3, 0.3, 6]),
            ]
        ),
        {"category": "floor", "center": [0, 0, 3], "size": [10, 8, 0.2]},
        {"category": "roof", "center": [0, 0, 7.5], "size": [10.6, 8.6, 3]},
        {"category": "roof", "center": [3, 7, 7.5], "size": [4.6, 6.6, 3]},
    ],
}


@pytest.fixture(scope="module")
def l_house(tmp_path_factory):
    folder = tmp_path_factory.mktemp("l_house")
    (folder / "boxes.json").write_text(json.dumps(L_HOUSE), encoding="utf-8")
    build(folder / "boxes.json", folder / "house", options=BuildOptions(preview=False))  # every style baked
    return folder / "house"


def roofs_of(folder):
    """(owner, covered) roof components of the L house as its stage composes them."""
    layout = open_building(folder).layout
    roofs = sorted((c for c in layout.components if c.category == "roof"), key=lambda c: -c.size_m[0] * c.size_m[1])
    assert len(roofs) == 2 and all_inputs(layout)[roofs[1].id].covering
    return roofs


def selected_hash(folder, comp) -> str | None:
    return payload_inputs_hash(folder / geometry_path(comp.id, comp.style.family))


def test_validate_checks_the_geometry_against_the_stage_as_authored(l_house):
    """Validate tries variant combinations on a session layer. Ending on one that switches the
    roofs' style, the geometry check must still compose the stage as authored, or the covered
    roof reads stale against the style that combination selected."""
    stage = Usd.Stage.Open(str(l_house / "building.usda"), Usd.Stage.LoadNone)
    labels = [c.label for c in variant_combinations(stage)]
    roof_switch = next(i for i, label in enumerate(labels) if label.startswith("roof style="))
    report = validate_building(l_house, max_combinations=roof_switch + 1)
    assert report.error_count == 0, [f"{i.path} {i.rule} {i.message}" for i in report.issues]


def test_an_edit_restyling_the_owner_rebuilds_the_roof_it_covers(l_house, tmp_path):
    import shutil

    house = shutil.copytree(l_house, tmp_path / "house")
    owner, covered = roofs_of(house)
    before = selected_hash(house, covered)
    other = next(s.name for s in LIBRARY.styles("roof") if s.name != owner.style.family and s.name != "dome")
    assert cli_main(["edit", str(house), "--set", f"{owner.id}.style={other}"]) == 0
    assert stale_components(house, open_building(house).layout) == []
    assert selected_hash(house, covered) != before


def test_an_owner_switched_in_a_dcc_leaves_the_covered_roof_stale_until_rebuild(l_house, tmp_path):
    import shutil

    house = shutil.copytree(l_house, tmp_path / "house")
    owner, covered = roofs_of(house)
    other = next(s.name for s in LIBRARY.styles("roof") if s.name != owner.style.family and s.name != "dome")
    # What a DCC's variant switch writes: one selection, on the edit target, nothing rebuilt.
    edits = Sdf.Layer.FindOrOpen(str(house / EDITS_FILE))
    spec = Sdf.CreatePrimInLayer(edits, choices_path(owner.id))
    spec.specifier = Sdf.SpecifierOver
    spec.variantSelections["style"] = other
    edits.Save()
    assert covered.id in stale_components(house, open_building(house).layout)
    assert covered.id in rebuild(house)
    assert stale_components(house, open_building(house).layout) == []


def test_an_unstyled_owner_counts_as_the_default_its_stage_selects():
    """PCG may run before planning (the bench does): the owner's style is then the layout's
    default, the one layout.usda selects when nothing else does."""
    layout = crossing_roofs("gable", "hip")
    unstyled = layout.model_copy(
        update={"components": [c.model_copy(update={"style": None}) for c in layout.components]}
    )
    owner = unstyled.component("Roof_0000")
    default = LIBRARY.retrieve("roof", None, owner.size_m, unstyled.host_category(owner)).name
    assert [c.style for c in all_inputs(unstyled)["Roof_0001"].covering] == [default]
