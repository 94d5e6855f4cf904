"""The Blocks grammar: box budget, diversity, legible storeys, openings inside walls, the
dimensions table, style labels, constraint honouring and determinism."""

from collections import Counter

import numpy as np
import pytest

from bb_usd.dataset import grammar
from bb_usd.dataset.boxes import LabelledBox
from bb_usd.dataset.functions import FUNCTION_RULES
from bb_usd.dataset.grammar import STYLE_VOCABULARY, GrammarBuilding, generate_building, minimum_boxes, sample_spec
from bb_usd.dataset.measure import measure_attributes, storeys_from_floors, storeys_from_windows
from bb_usd.dataset.spec import BuildingSpec
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, DEFAULT_SLOTS, BoxLayout
from bb_usd.layout_sources import procedural_layout
from bb_usd.options import BuildOptions
from bb_usd.planners import plan_layout
from bb_usd.prompt import FOOTPRINTS, FUNCTIONS, REGIONS, ROOF_KINDS, WALL_MATERIALS, PromptAttributes, parse_prompt

TOL = 2e-4  # boxes are rounded to 0.1 mm


def _build(seed: int, i: int, constraints: PromptAttributes | None = None) -> GrammarBuilding:
    rng = np.random.default_rng([seed, i])
    return generate_building(sample_spec(rng, constraints), rng)


@pytest.fixture(scope="module")
def buildings() -> list[GrammarBuilding]:
    return [_build(3, i) for i in range(600)]


def _lo(b):
    return np.asarray(b.center) - np.asarray(b.size) / 2


def _hi(b):
    return np.asarray(b.center) + np.asarray(b.size) / 2


def test_box_budget(buildings):
    counts = np.array([len(b.boxes) for b in buildings])
    assert counts.min() >= 8 and counts.max() <= DEFAULT_SLOTS
    assert 30 <= counts[:300].mean() <= 40
    assert 30 <= counts.mean() <= 40


def test_every_level_of_diversity_occurs(buildings):
    specs = [b.spec for b in buildings]
    assert {s.function for s in specs} == set(FUNCTIONS) and len(FUNCTIONS) >= 8
    assert {s.footprint for s in specs} == set(FOOTPRINTS)
    assert {s.roof for s in specs} == set(ROOF_KINDS)
    assert {s.region for s in specs} == set(REGIONS) and len(REGIONS) >= 5
    assert {s.wall_material for s in specs} == set(WALL_MATERIALS)
    assert {s.storeys for s in specs} == set(range(1, 13))
    assert {b.category for x in buildings for b in x.boxes} == set(CATEGORIES)
    accessories = {b.style for x in buildings for b in x.boxes if b.category == "accessory"}
    assert {"dormer", "rooftop_unit", "sign"} <= accessories


def test_function_signatures(buildings):
    """Shops have awnings, factories pipes, temples and pavilions pillars."""

    def share(function, category):
        of = [b for b in buildings if b.spec.function == function]
        return sum(any(x.category == category for x in b.boxes) for b in of) / len(of)

    assert share("shop", "awning") > 0.9
    assert share("warehouse", "pipe") > 0.9
    assert share("pavilion", "pillar") == 1.0
    assert share("church", "pillar") > 0.3


def test_storeys_are_legible(buildings):
    for b in buildings:
        assert storeys_from_windows(b.boxes) == b.spec.storeys, b.spec
        assert storeys_from_floors(b.boxes) == b.spec.storeys, b.spec


def test_ground_at_zero_and_centred(buildings):
    for b in buildings:
        lo = np.min([_lo(x) for x in b.boxes], axis=0)
        hi = np.max([_hi(x) for x in b.boxes], axis=0)
        assert abs(lo[2]) < TOL
        assert np.allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-3)


def test_walls_are_facade_slabs(buildings):
    for b in buildings:
        for w in (x for x in b.boxes if x.category == "wall"):
            thin = int(np.argmin(w.size))
            assert thin in (0, 1), w  # x-facing walls thin in x, y-facing in y
            assert 0.15 - TOL <= w.size[thin] <= 0.45 + TOL
            assert w.size[1 - thin] >= 1.0 and w.size[2] >= 2.0


def test_openings_lie_inside_their_wall(buildings):
    """Each door/window fills the thickness of the wall it overlaps most and stays within that
    wall's extent along the facade and in height."""
    for b in buildings:
        walls = [x for x in b.boxes if x.category == "wall"]
        for o in (x for x in b.boxes if x.category in ("door", "window")):
            overlaps = [
                np.prod(np.clip(np.minimum(_hi(o), _hi(w)) - np.maximum(_lo(o), _lo(w)), 0, None)) for w in walls
            ]
            wall = walls[int(np.argmax(overlaps))]
            assert max(overlaps) > 0, o
            normal = int(np.argmin(wall.size))
            for axis in range(3):
                if axis == normal:
                    assert _lo(o)[axis] <= _lo(wall)[axis] + TOL and _hi(o)[axis] >= _hi(wall)[axis] - TOL
                else:
                    assert _lo(o)[axis] >= _lo(wall)[axis] - TOL and _hi(o)[axis] <= _hi(wall)[axis] + TOL


def test_dimensions_follow_the_table(buildings):
    for b in buildings:
        for x in b.boxes:
            assert LabelledBox.model_validate(x.model_dump()) == x  # finite, sizes > 0
            sx, sy, sz = x.size
            plan = sorted((sx, sy))
            if x.category == "door" and x.style != "roller":
                assert 0.9 - TOL <= plan[1] <= 2.0 + TOL and 2.1 - TOL <= sz <= 2.8 + TOL, x
            elif x.category == "door":
                assert 2.5 - TOL <= plan[1] <= 5.0 + TOL and sz >= 2.8 - TOL, x
            elif x.category == "railing":
                assert 1.0 - TOL <= sz <= 1.1 + TOL and plan[0] >= 1.0, x
            elif x.category == "balcony":
                assert 0.15 - TOL <= sz <= 0.25 + TOL and 0.8 <= plan[0] <= 2.0 + TOL and plan[1] >= 2.0 - TOL, x
            elif x.category == "pipe":
                assert 0.1 - TOL <= plan[0] <= 0.2 + TOL and plan[1] <= 0.2 + TOL, x
            elif x.category == "chimney":
                assert 0.5 - TOL <= sx <= 1.0 + TOL and abs(sx - sy) < TOL, x
            elif x.category == "pillar":
                assert 0.3 - TOL <= plan[0] <= 0.8 + TOL and abs(sx - sy) < TOL, x
            elif x.category == "awning":
                assert 1.0 - TOL <= plan[0] <= 2.0 + TOL and 2.4 - TOL <= _lo(x)[2] - _floor_z(b) <= 3.0 + TOL, x


def _floor_z(building):
    plinths = [x for x in building.boxes if x.category == "floor" and x.style == "plinth"]
    return max(_hi(p)[2] for p in plinths)


def test_stairs_climb_to_the_ground_floor(buildings):
    for b in buildings:
        for s in (x for x in b.boxes if x.category == "stair"):
            rise = s.size[2]
            assert abs(_lo(s)[2]) < TOL and abs(rise - _floor_z(b)) < TOL
            assert 0.45 - TOL <= rise <= 1.5 + TOL


def test_chimneys_rise_above_the_roof(buildings):
    for b in buildings:
        roofs = [x for x in b.boxes if x.category == "roof"]
        for c in (x for x in b.boxes if x.category == "chimney"):
            under = [r for r in roofs if np.all(_lo(c)[:2] < _hi(r)[:2]) and np.all(_hi(c)[:2] > _lo(r)[:2])]
            assert under, c
            assert _hi(c)[2] >= max(_hi(r)[2] for r in under) + 0.6 - TOL


def test_every_balcony_has_a_railing(buildings):
    for b in buildings:
        balconies = [x for x in b.boxes if x.category == "balcony"]
        railings = [x for x in b.boxes if x.category == "railing"]
        assert len(balconies) == len(railings) == b.spec.balconies
        for r in railings:
            assert any(
                abs(_lo(r)[2] - _hi(s)[2]) < TOL and np.allclose(r.center[:2], s.center[:2], atol=TOL)
                for s in balconies
            )


def test_labels_use_the_style_vocabulary(buildings):
    assert set(STYLE_VOCABULARY) == set(CATEGORIES)
    assert STYLE_VOCABULARY["roof"]["styles"] == list(ROOF_KINDS)
    assert STYLE_VOCABULARY["wall"]["materials"] == list(WALL_MATERIALS)
    used = Counter()
    for b in buildings:
        for x in b.boxes:
            vocab = STYLE_VOCABULARY[x.category]
            assert x.style in vocab["styles"] and x.material in vocab["materials"], x
            used[(x.category, x.style)] += 1
            if x.category == "roof":
                assert x.style == b.spec.roof
            if x.category == "wall":
                assert x.material == b.spec.wall_material
    # The vocabulary is really used, not just allowed.
    for category, vocab in STYLE_VOCABULARY.items():
        assert sum(1 for s in vocab["styles"] if used[(category, s)]) >= min(2, len(vocab["styles"])), category


def test_a_victorian_house_has_bays_on_its_front_ground_floor_only():
    attrs = parse_prompt("a two-storey Victorian brick house")
    houses = [
        generate_building(sample_spec(np.random.default_rng(i), attrs), np.random.default_rng(i)) for i in range(6)
    ]
    with_bays = 0
    for house in houses:
        windows = [x for x in house.boxes if x.category == "window"]
        bays = [w for w in windows if w.style == "bay"]
        with_bays += bool(bays)
        assert all(b.lo[2] < 2.0 for b in bays)  # the ground floor's
        assert any(w.style != "bay" and w.lo[2] > 2.0 for w in windows)  # the storey above keeps its windows
    assert with_bays >= 4  # bays-mode facades have them; banded ones do not
    # A house of another region gets none.
    other = generate_building(
        sample_spec(np.random.default_rng(0), parse_prompt("a two-storey colonial house")), np.random.default_rng(0)
    )
    assert not [x for x in other.boxes if x.style == "bay"]


def test_the_procedural_source_keeps_the_grammars_bays_through_planning():
    """The layout keeps the grammar's bay label (a shape, not a look), so the planner, which
    styles everything else, does not undo it; nothing else of the grammar's styles is kept."""
    prompt = "a two-storey Victorian house with a porch, a chimney and a slate hip roof"
    layout = procedural_layout(prompt, 0, BuildOptions())
    given = [c for c in layout.components if c.style is not None]
    assert given and {(c.category, c.style.family, c.style.source) for c in given} == {("window", "bay", "grammar")}
    planned = plan_layout("embedding", layout)
    assert {c.id for c in planned.components if c.style.family == "bay"} == {c.id for c in given}


def test_modern_glass_office_is_coherent():
    attrs = parse_prompt("a modern glass office tower of ten storeys")
    b = generate_building(sample_spec(np.random.default_rng(4), attrs), np.random.default_rng(5))
    walls = [x for x in b.boxes if x.category == "wall"]
    windows = [x for x in b.boxes if x.category == "window"]
    assert {(w.style, w.material) for w in walls} == {("curtain", "glass")}
    assert {(w.style, w.material) for w in windows} == {("curtain", "aluminium")}


def test_descriptions_vary_and_state_what_the_boxes_show(buildings):
    texts = set()
    storey_words = Counter()
    for b in buildings:
        assert len(b.descriptions) >= 3
        assert len({d.text for d in b.descriptions}) == len(b.descriptions)
        measured = measure_attributes(b.boxes)
        for d in b.descriptions:
            texts.add(d.text)
            stated = d.stated.stated()
            assert stated
            for key, value in stated.items():
                if key in ("function", "region", "footprint"):
                    assert getattr(b.spec, key) == value
                elif key == "has_porch":
                    assert b.spec.has_porch == value
                else:
                    assert getattr(measured, key) == value, (d.text, key)
            if "storeys" in stated:
                storey_words["digit" if any(c.isdigit() for c in d.text) else "word"] += 1
    assert len(texts) > 0.95 * sum(len(b.descriptions) for b in buildings)
    assert storey_words["digit"] > 50 and storey_words["word"] > 50


@pytest.mark.parametrize(
    "prompt",
    [
        "a three-storey red brick townhouse with a gable roof and two balconies",
        "a five-storey concrete apartment block with a flat roof, six balconies and no chimneys",
        "a one-storey stone church with a dome and a portico",
        "a two-storey timber house with a hipped roof, three chimneys and a porch",
        "an eight-storey glass office with stepped setbacks",
        "a single-storey metal-clad factory with a shed roof and two chimneys",
        "a U-shaped yellow brick school of three storeys with a mansard roof",
        "a pyramid-roofed stucco pavilion",
        "a 12-storey office tower",
        "a courtyard villa with four balconies and no front steps",
    ],
)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_prompts_are_honoured(prompt, seed):
    attrs = parse_prompt(prompt)
    rng = np.random.default_rng(seed)
    b = generate_building(sample_spec(rng, attrs), rng)
    measured = measure_attributes(b.boxes)
    for key, value in attrs.stated().items():
        assert getattr(b.spec, key) == value
        if getattr(measured, key) is not None:
            assert getattr(measured, key) == value, (prompt, key)
    assert storeys_from_floors(b.boxes) == b.spec.storeys


def test_random_constraints_are_honoured_or_refused():
    rng = np.random.default_rng(99)
    built = refused = 0
    for i in range(400):
        pick = lambda values: values[int(rng.integers(len(values)))]  # noqa: E731
        kw = {}
        for key, draw, p in (
            ("function", lambda: pick(FUNCTIONS), 0.5),
            ("region", lambda: pick(REGIONS), 0.3),
            ("footprint", lambda: pick(FOOTPRINTS), 0.3),
            ("storeys", lambda: int(rng.integers(1, 13)), 0.5),
            ("roof", lambda: pick(ROOF_KINDS), 0.5),
            ("wall_material", lambda: pick(WALL_MATERIALS), 0.5),
            ("balconies", lambda: int(rng.integers(0, 13)), 0.5),
            ("chimneys", lambda: int(rng.integers(0, 7)), 0.5),
            ("has_porch", lambda: bool(rng.random() < 0.5), 0.3),
            ("has_stair", lambda: bool(rng.random() < 0.5), 0.3),
        ):
            if rng.random() < p:
                kw[key] = draw()
        attrs = PromptAttributes(**kw)
        try:
            spec = sample_spec(np.random.default_rng(i), attrs)
        except InputError as exc:
            assert "\n" not in str(exc)
            refused += 1
            continue
        b = generate_building(spec, np.random.default_rng(i + 1))
        measured = measure_attributes(b.boxes)
        assert len(b.boxes) <= DEFAULT_SLOTS
        for key, value in kw.items():
            assert getattr(spec, key) == value
            if key != "has_porch" and getattr(measured, key) is not None:
                assert getattr(measured, key) == value, (kw, key)
        if spec.function != "pavilion" and "has_porch" in kw:
            assert measured.has_porch == kw["has_porch"]
        built += 1
    assert built > 300 and refused > 0


@pytest.mark.parametrize(
    "attrs, message",
    [
        (dict(storeys=13), "storeys: 13"),
        (dict(balconies=13), "balconies: 13"),
        (dict(chimneys=7), "chimneys: 7"),
        (dict(storeys=2, balconies=8), "need at least 3 storeys"),
        (dict(storeys=6, footprint="courtyard"), "courtyard footprint takes 1 to 4 storeys"),
        (dict(function="pavilion", has_porch=False), "always has a porch"),
    ],
)
def test_impossible_constraints_fail_with_one_line(attrs, message):
    with pytest.raises(InputError, match=message):
        sample_spec(np.random.default_rng(0), PromptAttributes(**attrs))


# Stated here, not read from grammar._WALLS: the budget bound relies on these counts.
WALLS_PER_FOOTPRINT = {"rect": 4, "L": 7, "T": 8, "U": 10, "courtyard": 12, "setback": 8}


def test_the_grammar_budgets_the_walls_it_builds():
    assert grammar._WALLS == WALLS_PER_FOOTPRINT


@pytest.mark.parametrize("footprint, walls", sorted(WALLS_PER_FOOTPRINT.items()))
def test_wall_topology_per_footprint(footprint, walls):
    """The budget bound relies on these wall counts per footprint."""
    function = "office" if footprint in ("setback",) else "school"
    storeys = 3
    for seed in range(5):
        spec = sample_spec(
            np.random.default_rng(seed), PromptAttributes(function=function, footprint=footprint, storeys=storeys)
        )
        b = generate_building(spec, np.random.default_rng(seed))
        assert sum(x.category == "wall" for x in b.boxes) == walls


def test_minimum_boxes_bounds_every_spec(buildings):
    for b in buildings:
        assert minimum_boxes(b.spec) <= DEFAULT_SLOTS


def test_determinism():
    a, b, c = _build(0, 5), _build(0, 5), _build(1, 5)
    assert a.model_dump() == b.model_dump()
    assert a.model_dump() != c.model_dump()


def test_metric_layout_fits_the_model():
    b = _build(0, 7)
    layout = b.to_metric_layout(prompt=b.texts[0])
    assert len(layout.boxes) == len(b.boxes)
    unit = BoxLayout.from_metric(layout.boxes)
    assert unit.to_array().shape == (DEFAULT_SLOTS, 20)


def test_spec_validation():
    with pytest.raises(ValueError):
        BuildingSpec(
            function="house",
            region="modern",
            footprint="rect",
            storeys=0,
            roof="flat",
            wall_material="stone",
            balconies=0,
            chimneys=0,
            has_porch=False,
            has_stair=False,
        )
    assert set(FUNCTION_RULES) == set(FUNCTIONS)
