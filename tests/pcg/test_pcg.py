"""PCG: stretch rules, tiles and muntin counts, carving, fitting, and watertight output."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bb_usd.assets.library import DEFAULT_SETBACK_M, load_library
from bb_usd.assets.specs import Border, TileSpec
from bb_usd.layout import CATEGORIES, Attachment, Component, Generator, RuleLayout
from bb_usd.pcg.build import all_inputs
from bb_usd.pcg.parts import (
    FLAT_ROOF_MOST_M,
    RAILING_RUN_DEEPEST_M,
    REVEALS,
    ROOF_MIN_PITCH_SHARE,
    box,
    build_parts,
    to_manifold,
)
from bb_usd.pcg.placement import CUTTER_OVERSHOOT_M, ComponentInputs
from bb_usd.pcg.stretch import slice_map, stretch_vertices
from bb_usd.pcg.tiles import ASPECT_RANGE, build_tiles, pane_counts, step_count
from bb_usd.usd.validation.geometry import expected_wall_volume, mesh_volume, open_edges

LIBRARY = load_library()

OVERHANG_M = 0.3  # the README's roof overhang, stated here rather than read from placement


def free(category: str, size) -> ComponentInputs:
    return ComponentInputs(category, 0, tuple(float(s) for s in size), (0.0, 0.0, 0.0))


def parts_of(category: str, style: str, size) -> dict:
    return {p.name: p for p in build_parts(LIBRARY.style(category, style), free(category, size))}


def extent(part) -> tuple[np.ndarray, np.ndarray]:
    return part.vertices.min(axis=0), part.vertices.max(axis=0)


# --- stretch rules ---------------------------------------------------------------------------------


@given(natural=st.floats(0.5, 5), target=st.floats(0.05, 20), low=st.floats(0, 0.2), high=st.floats(0, 0.2))
def test_the_slice_map_is_monotone_fills_the_target_and_keeps_the_borders(natural, target, low, high):
    xs = np.linspace(-natural / 2, natural / 2, 101)
    ys = slice_map(xs, natural, target, low, high)
    assert np.all(np.diff(ys) >= -1e-12)
    assert ys[0] == pytest.approx(-target / 2) and ys[-1] == pytest.approx(target / 2)
    if low + high <= target:  # the border slabs keep their width exactly
        edge = slice_map(np.array([-natural / 2 + low, natural / 2 - high]), natural, target, low, high)
        assert edge[0] == pytest.approx(-target / 2 + low) and edge[1] == pytest.approx(target / 2 - high)


@pytest.mark.parametrize("width,height", [(0.6, 0.9), (1.0, 1.4), (2.4, 1.6), (5.0, 3.0)])
def test_a_fixed_border_frame_keeps_its_bar_thickness_and_the_glass_fills_it(width, height):
    parts = parts_of("window", "casement", (width, 0.12, height))
    frame_lo, frame_hi = extent(parts["frame"])
    glass_lo, glass_hi = extent(parts["glass"])
    assert frame_hi[0] - frame_lo[0] == pytest.approx(width, abs=1e-6)
    assert frame_hi[2] - frame_lo[2] == pytest.approx(height, abs=1e-6)
    bar = LIBRARY.style("window", "casement").border.margins[0][0]
    assert glass_lo[0] - frame_lo[0] == pytest.approx(bar, abs=1e-6)  # the bar: same at every size
    assert frame_hi[2] - glass_hi[2] == pytest.approx(bar, abs=1e-6)
    assert parts["frame"].material is None and parts["glass"].material == "glass"


def test_scale_maps_bounds_linearly_and_fixed_border_moves_vertex_by_vertex():
    natural, target = np.array([1.0, 1.0, 1.0]), np.array([3.0, 1.0, 1.0])
    border = Border(((0.1, 0.1), (0, 0), (0, 0)))
    points = np.array([[-0.5, 0, 0], [-0.45, 0, 0], [0.5, 0, 0]])
    fixed = stretch_vertices(points, "fixed-border", natural, target, border)
    assert fixed[:, 0] == pytest.approx([-1.5, -1.45, 1.5])  # 5 cm into the border stays 5 cm
    scaled = stretch_vertices(points, "scale", natural, target, border)
    assert scaled[:, 0] == pytest.approx([-1.5, -1.5 + 0.05 * 3, 1.5])  # its bounds fill, linearly


def test_an_opening_keeps_its_frame_depth_whatever_the_wall_thickness():
    thick = parts_of("window", "casement", (1.0, 0.5, 1.4))
    lo, hi = extent(thick["frame"])
    assert hi[1] - lo[1] == pytest.approx(LIBRARY.style("window", "casement").size_ratio[1], abs=1e-6)
    thin = parts_of("window", "casement", (1.0, 0.08, 1.4))
    lo, hi = extent(thin["frame"])
    assert hi[1] - lo[1] == pytest.approx(0.08, abs=1e-6)  # but never more than the wall


# --- tiles and muntins -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "size,counts",
    [
        ((0.3, 0.3), (1, 1)),
        ((1.2, 1.5), (2, 2)),
        ((0.8, 1.4), (1, 2)),
        ((3.0, 1.2), (3, 2)),
        ((2.0, 0.5), (2, 1)),
        ((2.5, 0.9), (3, 1)),
    ],
)
def test_pane_counts_follow_the_size(size, counts):
    assert pane_counts(*size) == counts


@given(width=st.floats(0.4, 8), height=st.floats(0.4, 4))
def test_panes_are_0_4_to_1_m_and_their_aspect_stays_between_0_5_and_2_where_possible(width, height):
    nx, nz = pane_counts(width, height)
    assert 0.4 - 1e-9 <= width / nx <= 1.0 + 1e-9 and 0.4 - 1e-9 <= height / nz <= 1.0 + 1e-9
    feasible = any(
        ASPECT_RANGE[0] <= (width / a) / (height / b) <= ASPECT_RANGE[1]
        for a in range(1, 30)
        for b in range(1, 30)
        if 0.4 <= width / a <= 1.0 and 0.4 <= height / b <= 1.0
    )
    if feasible:
        assert ASPECT_RANGE[0] <= (width / nx) / (height / nz) <= ASPECT_RANGE[1]


def test_a_window_has_as_many_muntins_as_its_panes_need():
    spec = LIBRARY.style("window", "casement").tiles["muntins"]
    bar = spec.bar[0]
    for width, height in [(1.2, 1.5), (2.4, 1.5), (4.0, 2.0)]:
        muntins = parts_of("window", "casement", (width, 0.12, height))["muntins"]
        inner_w, inner_h = width - 2 * spec.margins[0], height - 2 * spec.margins[2]
        nx, nz = pane_counts(inner_w, inner_h, spec.pitch, spec.axes)
        # bars cross once per (vertical, horizontal) pair: volume counts each crossing once
        want = ((nx - 1) * inner_h + (nz - 1) * inner_w - (nx - 1) * (nz - 1) * bar) * bar * spec.bar[1]
        assert mesh_volume(muntins.vertices, muntins.triangles) == pytest.approx(want, rel=1e-4)
    one_pane = parts_of("window", "casement", (0.5, 0.12, 0.5))["muntins"]
    assert len(one_pane.triangles) == 0


def test_a_box_smaller_than_its_tile_margins_gets_no_tiles_and_no_error():
    for category, style in (("window", "casement"), ("door", "panel"), ("railing", "bars"), ("pipe", "duct")):
        parts = parts_of(category, style, (0.08, 0.05, 0.08))
        assert all(open_edges(p.triangles) == 0 for p in parts.values())
    assert pane_counts(-0.1, 1.0) == (1, 1)


def test_tiles_repeat_instead_of_scaling():
    spec = TileSpec("posts", pitch=(1.0, 1.8), bar=(0.05, 0.05))
    for length, posts in [(1.0, 2), (3.0, 3), (9.0, 6)]:  # at most 1.8 m apart
        solid = build_tiles(spec, (length, 0.05, 1.0))
        assert len(solid.decompose()) == posts
        widths = {round(p.bounding_box()[3] - p.bounding_box()[0], 6) for p in solid.decompose()}
        assert widths == {0.05}


@pytest.mark.parametrize("height", [0.18, 0.5, 0.9, 1.45])
def test_stairs_count_steps_from_their_height(height):
    steps = parts_of("stair", "straight", (2.0, 1.5, height))["steps"]
    n = step_count(height)
    assert n == max(1, round(height / 0.18))
    heights = np.unique(np.round(steps.vertices[:, 2], 6))
    assert len(heights) == n + 1  # the ground and one tread per step
    assert heights.max() - heights.min() == pytest.approx(height, abs=1e-6)


def test_a_pillar_keeps_its_base_and_capital_heights_as_it_grows():
    for height in (2.5, 4.0, 7.0):
        parts = parts_of("pillar", "doric", (0.6, 0.6, height))
        assert extent(parts["base"])[1][2] - extent(parts["base"])[0][2] == pytest.approx(0.25, abs=1e-6)
        assert extent(parts["capital"])[1][2] - extent(parts["capital"])[0][2] == pytest.approx(0.3, abs=1e-6)


# --- every asset, at every size ---------------------------------------------------------------------

ALL_STYLES = [(c, s.name) for c in CATEGORIES for s in LIBRARY.styles(c)]


@pytest.mark.parametrize("category,style", ALL_STYLES)
def test_every_style_builds_closed_meshes_inside_its_box_at_any_size(category, style):
    natural = np.asarray(LIBRARY.style(category, style).size_ratio)
    for factor in ((0.5, 1.0, 0.5), (1.0, 1.0, 1.0), (2.5, 1.5, 2.0)):
        size = natural * np.asarray(factor)
        parts = build_parts(LIBRARY.style(category, style), free(category, size))
        assert [p.name for p in parts] == list(LIBRARY.style(category, style).subcomponents)
        assert sum(len(p.triangles) for p in parts) > 0
        for part in parts:
            assert open_edges(part.triangles) == 0, f"{category}/{style}/{part.name} at {size}"
            if len(part.vertices):
                slack = 0.03 + (0.11 if category == "wall" else 0)  # wall cladding stands on the face
                vertices = part.vertices.copy()
                # A bay stands out of its wall face (+y) by its projection, its own test says how.
                vertices[:, 1] -= LIBRARY.style(category, style).projection_m
                assert np.all(np.abs(vertices) <= size / 2 + slack), f"{category}/{style}/{part.name}"


# --- walls, openings and roofs in a layout -----------------------------------------------------------


def wall_with_windows(window_depth: float = 0.3, window_y: float = 0.0, thickness: float = 0.3) -> RuleLayout:
    wall = Component(id="Wall_0000", category="wall", center_m=(0, 0, 1.5), size_m=(6, thickness, 3))
    windows = [
        Component(
            id=f"Window_000{i}",
            category="window",
            center_m=(x, window_y, 1.5),
            size_m=(1.0, window_depth, 1.2),
            parent="Wall_0000",
            attachment=Attachment(target="Wall_0000", face="-y", uv=(0.5, 0.5)),
        )
        for i, x in ((1, -1.5), (2, 1.5))
    ]
    return RuleLayout(scale_m=6, generator=Generator(source="user"), components=[wall, *windows])


def windows_on_face(layout: RuleLayout, face: str) -> RuleLayout:
    """The same layout with every attachment on `face` of its wall."""
    moved = [
        c.model_copy(update={"attachment": c.attachment.model_copy(update={"face": face})}) if c.attachment else c
        for c in layout.components
    ]
    return layout.model_copy(update={"components": moved})


def test_a_wall_is_its_box_less_its_openings_cut_through_with_reveals_kept():
    layout = wall_with_windows()
    inputs = all_inputs(layout)
    body = {p.name: p for p in build_parts(LIBRARY.style("wall", "plain"), inputs["Wall_0000"])}["body"]
    assert mesh_volume(body.vertices, body.triangles) == pytest.approx(6 * 0.3 * 3 - 2 * 1.0 * 1.2 * 0.3, rel=1e-6)
    assert expected_wall_volume(inputs["Wall_0000"], (6, 0.3, 3)) == pytest.approx(4.68)
    assert open_edges(body.triangles) == 0
    # the reveals: 4 sides of each hole, each face from a cutter, and their total area
    reveals = body.subsets[REVEALS]
    a, b, c = (body.vertices[body.triangles[reveals][:, i]] for i in range(3))
    area = np.linalg.norm(np.cross(b - a, c - a), axis=1).sum() / 2
    assert area == pytest.approx(2 * 2 * (1.0 + 1.2) * 0.3, rel=1e-6)
    for cutter_lo, cutter_hi in inputs["Wall_0000"].cutters:
        assert cutter_hi[1] - cutter_lo[1] == pytest.approx(0.3 + 2 * CUTTER_OVERSHOOT_M)


def test_an_opening_in_a_corner_the_wall_ceded_leaves_no_empty_reveal_subset():
    big = Component(id="Wall_0000", category="wall", center_m=(0, 0, 1.5), size_m=(6, 0.3, 3))
    small = Component(id="Wall_0001", category="wall", center_m=(2.85, 1, 1.5), size_m=(0.3, 2.3, 3))
    window = Component(
        id="Window_0002",
        category="window",
        center_m=(2.85, 0.0, 1.5),
        size_m=(0.3, 0.2, 1.0),
        parent="Wall_0001",
        attachment=Attachment(target="Wall_0001", face="+x", uv=(0.0, 0.5)),
    )
    layout = RuleLayout(scale_m=6, generator=Generator(source="user"), components=[big, small, window])
    inputs = all_inputs(layout)["Wall_0001"]
    assert inputs.cutters and inputs.ceded
    body = build_parts(LIBRARY.style("wall", "plain"), inputs)[0]
    assert REVEALS not in body.subsets or len(body.subsets[REVEALS]) > 0


def test_every_wall_style_is_carved_cladding_and_all():
    inputs = all_inputs(wall_with_windows())["Wall_0000"]
    hole = box((-1.99, -1.0, -0.59), (-1.01, 1.0, 0.59))  # wall-local, just inside the first window
    for style in LIBRARY.styles("wall"):
        for part in build_parts(style, inputs):
            solid = to_manifold(part.vertices, part.triangles, part.name)
            assert solid.volume() > 0
            assert (solid ^ hole).volume() == pytest.approx(0.0, abs=1e-9), f"{style.name}/{part.name} covers the hole"


@pytest.mark.parametrize("thickness", [0.3, 0.06, 0.02])  # the last two thinner than muntins or a door
def test_an_opening_deeper_than_its_wall_is_fitted_inside_it(thickness):
    layout = wall_with_windows(window_depth=0.7, window_y=0.25, thickness=thickness)
    inputs = all_inputs(layout)
    for category in ("window", "door"):
        for style in LIBRARY.styles(category):
            if style.projection_m:  # a bay stands out of the wall on purpose
                continue
            for part in build_parts(style, replace(inputs["Window_0001"], category=category)):
                if not len(part.vertices):
                    continue
                y = part.vertices[:, 1] + layout.component("Window_0001").center_m[1]
                assert y.min() >= -thickness / 2 - 1e-6 and y.max() <= thickness / 2 + 1e-6, f"{style.name}/{part.name}"


@pytest.mark.parametrize("face", ["-y", "+y"])
def test_every_door_and_window_is_set_back_toward_its_walls_outer_face(face):
    """The frame's outer face DEFAULT_SETBACK_M behind the wall's, where the wall has room;
    a wall too thin for it keeps the opening centred in its thickness."""
    layout = windows_on_face(wall_with_windows(), face)
    outward = 1 if face == "+y" else -1
    inputs = all_inputs(layout)["Window_0001"]
    assert inputs.size[1] == pytest.approx(0.3)  # fitted through the whole wall
    for category in ("window", "door"):
        for style in LIBRARY.styles(category):
            if style.projection_m:  # a bay stands out instead (the next test)
                continue
            assert style.setback_m == DEFAULT_SETBACK_M
            ys = np.concatenate([p.vertices[:, 1] for p in build_parts(style, replace(inputs, category=category))])
            outer, inner = (ys.max(), ys.min()) if outward > 0 else (-ys.min(), -ys.max())
            depth = style.size_ratio[1]
            if depth + 2 * DEFAULT_SETBACK_M < 0.3:
                assert outer == pytest.approx(0.15 - DEFAULT_SETBACK_M, abs=1e-6), f"{category}/{style.name}"
                assert inner == pytest.approx(0.15 - DEFAULT_SETBACK_M - depth, abs=1e-6)
            else:
                assert outer == pytest.approx(-inner, abs=1e-6), f"{category}/{style.name}"  # centred


@pytest.mark.parametrize("thickness", [0.3, 0.05])  # the second thinner than the bay's 10 cm back
@pytest.mark.parametrize("face", ["-y", "+y"])
def test_a_bay_stands_out_of_its_wall_by_its_projection_with_its_back_in_the_hole(face, thickness):
    layout = windows_on_face(wall_with_windows(thickness=thickness), face)
    bay = LIBRARY.style("window", "bay")
    assert bay.projection_m == pytest.approx(0.6)
    parts = {p.name: p for p in build_parts(bay, all_inputs(layout)["Window_0001"])}
    assert set(parts) == {"frame", "glass", "roof"}
    outward = 1 if face == "+y" else -1
    ys = outward * np.concatenate([p.vertices[:, 1] for p in parts.values()])
    back = bay.size_ratio[1] - bay.projection_m
    assert ys.max() == pytest.approx(thickness / 2 + bay.projection_m + max(0, back - thickness), abs=1e-6)
    assert ys.min() == pytest.approx(max(thickness / 2 - back, -thickness / 2), abs=1e-6)  # back in the hole
    xs, zs = (np.concatenate([p.vertices[:, axis] for p in parts.values()]) for axis in (0, 2))
    assert xs.max() - xs.min() == pytest.approx(1.0) and zs.max() - zs.min() == pytest.approx(1.2)  # fits its box
    glass_y = outward * parts["glass"].vertices[:, 1]
    assert glass_y.min() >= thickness / 2 - 1e-6  # all three glazed faces stand outside the wall


def test_size_retrieval_never_picks_a_bay_but_a_planner_may_name_it():
    for size in [(1.8, 0.7, 1.8), (1.0, 0.3, 1.0), (2.0, 0.6, 2.0)]:
        assert LIBRARY.retrieve("window", None, size, "wall").name != "bay"
    assert LIBRARY.retrieve("window", "bay", (1.8, 0.3, 1.8), "wall").name == "bay"


@pytest.mark.parametrize("style", [s.name for s in LIBRARY.styles("wall") if len(s.subcomponents) > 1])
def test_cladding_stops_at_the_face_of_a_wall_it_would_stand_in(style):
    """A long wall (the larger, so it owns the junction) crossed by a short one that runs out
    past its outer face: the long wall's cladding must not stand inside the short one."""
    long = Component(id="Wall_0000", category="wall", center_m=(0, 0, 1.5), size_m=(6, 0.3, 3))
    cross = Component(id="Wall_0001", category="wall", center_m=(1.0, -1.0, 1.5), size_m=(0.3, 2.3, 3))
    floor = Component(id="Floor_0002", category="floor", center_m=(0, 2.0, 0.1), size_m=(6, 4, 0.2))
    layout = RuleLayout(scale_m=6, generator=Generator(source="user"), components=[long, cross, floor])
    inputs = all_inputs(layout)["Wall_0000"]
    assert inputs.abutting and not inputs.ceded
    lo, hi = (np.asarray(v) for v in inputs.abutting[0])  # the cross wall, in the long wall's frame
    reached = 0
    for part in build_parts(LIBRARY.style("wall", style), inputs):
        if part.name == "body" or not len(part.vertices):
            continue
        inside = np.all((part.vertices > lo + 1e-4) & (part.vertices < hi - 1e-4), axis=1)
        assert not inside.any(), f"{style}/{part.name}: {int(inside.sum())} vertices inside the cross wall"
        reached += int(np.any(part.vertices[:, 1] < -0.15))  # it is on the outer face (-y), by the cross wall
    assert reached
    # The body still keeps the junction: the long wall owns it.
    body = next(p for p in build_parts(LIBRARY.style("wall", style), inputs) if p.name == "body")
    assert mesh_volume(body.vertices, body.triangles) == pytest.approx(6 * 0.3 * 3, rel=1e-6)


def test_overlapping_walls_merge_into_their_union_without_doubled_volume():
    a = Component(id="Wall_0000", category="wall", center_m=(0, 0, 1.5), size_m=(6, 0.3, 3))
    b = Component(id="Wall_0001", category="wall", center_m=(2.85, 2, 1.5), size_m=(0.3, 4.3, 3))
    layout = RuleLayout(scale_m=6, generator=Generator(source="user"), components=[a, b])
    inputs = all_inputs(layout)
    volumes = {
        cid: mesh_volume(
            *(lambda p: (p.vertices, p.triangles))(build_parts(LIBRARY.style("wall", "plain"), inputs[cid])[0])
        )
        for cid in inputs
    }
    union = 6 * 0.3 * 3 + 0.3 * 4.3 * 3 - 0.3 * 0.3 * 3
    assert sum(volumes.values()) == pytest.approx(union, rel=1e-6)
    assert volumes["Wall_0000"] == pytest.approx(6 * 0.3 * 3, rel=1e-6)  # the larger wall keeps the corner


@pytest.mark.parametrize("style", ["plain", "panelled"])
def test_a_wall_ceding_its_whole_end_keeps_no_membrane_of_it(style):
    """The ceded box is flush with the wall's end and both faces: carved flush, Manifold kept a
    zero-thickness sheet there, whose doubled points NVIDIA's weld check flagged."""
    short = Component(id="Wall_0000", category="wall", center_m=(0, 0, 3), size_m=(5, 0.4, 6))
    cross = Component(id="Wall_0001", category="wall", center_m=(-2.3, -2.9, 3), size_m=(0.4, 6.2, 6))
    layout = RuleLayout(scale_m=6, generator=Generator(source="user"), components=[short, cross])
    inputs = all_inputs(layout)["Wall_0000"]
    assert inputs.ceded
    body = next(p for p in build_parts(LIBRARY.style("wall", style), inputs) if p.name == "body")
    _, counts = np.unique(np.round(body.vertices, 6), axis=0, return_counts=True)
    assert counts.max() == 1, "co-located points"
    assert body.vertices[:, 0].min() == pytest.approx(-2.1, abs=1e-6)
    assert mesh_volume(body.vertices, body.triangles) == pytest.approx(4.6 * 0.4 * 6, rel=1e-6)


def test_a_roof_sits_on_its_walls_and_overhangs_their_footprint():
    walls = [
        Component(id=f"Wall_000{i}", category="wall", center_m=c, size_m=s)
        for i, (c, s) in enumerate(
            [
                ((0, -3.85, 1.5), (8, 0.3, 3)),
                ((0, 3.85, 1.5), (8, 0.3, 3)),
                ((-3.85, 0, 1.5), (0.3, 8, 3)),
                ((3.85, 0, 1.5), (0.3, 8, 3)),
            ]
        )
    ]
    roof = Component(id="Roof_0004", category="roof", center_m=(0, 0, 3.5), size_m=(7.5, 7.0, 2.0))
    layout = RuleLayout(scale_m=8, generator=Generator(source="user"), components=[*walls, roof])
    parts = build_parts(LIBRARY.style("roof", "gable"), all_inputs(layout)["Roof_0004"])
    points = np.concatenate([p.vertices for p in parts]) + np.asarray(roof.center_m)
    assert points[:, 2].min() == pytest.approx(3.0, abs=1e-6)  # seated on the walls' top
    assert points[:, 0].min() == pytest.approx(-4 - OVERHANG_M, abs=1e-6)
    assert points[:, 1].max() == pytest.approx(4 + OVERHANG_M, abs=1e-6)
    # at least ROOF_MIN_PITCH_SHARE of the gable's own pitch (3.5 over 8) high, so the pitch reads
    least = ROOF_MIN_PITCH_SHARE * 3.5 / 8 * (8 + 2 * OVERHANG_M)
    assert least > 4.5 - 3.0
    assert points[:, 2].max() == pytest.approx(3.0 + least, abs=1e-5)


def roof_heights(roof_z: float, roof_height: float) -> dict[str, np.ndarray]:
    """The z of every vertex of a flat and a gable roof built on a 10 x 10 m ring of 8 m walls,
    from one roof box centred at `roof_z`, `roof_height` tall."""
    walls = [
        Component(id=f"Wall_000{i}", category="wall", center_m=c, size_m=s)
        for i, (c, s) in enumerate(
            [
                ((0, -4.85, 4), (10, 0.3, 8)),
                ((0, 4.85, 4), (10, 0.3, 8)),
                ((-4.85, 0, 4), (0.3, 10, 8)),
                ((4.85, 0, 4), (0.3, 10, 8)),
            ]
        )
    ]
    roof = Component(id="Roof_0004", category="roof", center_m=(0, 0, roof_z), size_m=(10, 10, roof_height))
    layout = RuleLayout(scale_m=10, generator=Generator(source="user"), components=[*walls, roof])
    inputs = all_inputs(layout)["Roof_0004"]
    return {
        family: (
            np.concatenate([p.vertices for p in build_parts(LIBRARY.style("roof", family), inputs)])
            + np.asarray(roof.center_m)
        )[:, 2]
        for family in ("flat", "gable")
    }


def test_a_flat_roof_keeps_its_boxs_height_where_a_gable_is_raised():
    tops = {family: z.max() for family, z in roof_heights(8.45, 0.9).items()}
    assert tops["flat"] == pytest.approx(8.9, abs=1e-5)  # the parapet as tall as the box
    assert tops["gable"] == pytest.approx(8 + ROOF_MIN_PITCH_SHARE * 3.5 / 8 * (10 + 2 * OVERHANG_M), abs=1e-5)


def test_a_flat_roof_drawn_as_tall_as_a_pitched_one_keeps_a_parapets_height():
    tops = roof_heights(9.5, 3.0)
    assert tops["flat"].min() == pytest.approx(8.0, abs=1e-5)  # seated on the walls
    assert tops["flat"].max() == pytest.approx(8.0 + FLAT_ROOF_MOST_M, abs=1e-5)
    assert tops["gable"].max() == pytest.approx(11.0, abs=1e-5)  # a pitched one keeps it


def test_a_component_faces_away_from_the_wall_it_is_attached_to():
    wall = Component(id="Wall_0000", category="wall", center_m=(0, 0, 1.5), size_m=(0.3, 6, 3))
    stair = Component(
        id="Stair_0001",
        category="stair",
        center_m=(0.9, 0, 0.3),
        size_m=(1.5, 2.0, 0.6),
        parent="Wall_0000",
        attachment=Attachment(target="Wall_0000", face="+x", uv=(0.5, 0.1)),
    )
    layout = RuleLayout(scale_m=6, generator=Generator(source="user"), components=[wall, stair])
    steps = build_parts(LIBRARY.style("stair", "straight"), all_inputs(layout)["Stair_0001"])[0]
    top = steps.vertices[np.isclose(steps.vertices[:, 2], steps.vertices[:, 2].max())]
    low = steps.vertices[np.isclose(steps.vertices[:, 2], steps.vertices[:, 2].min())]
    assert top[:, 0].mean() < low[:, 0].mean()  # the top step is at the wall, the flight runs out (+x)


def balcony_with_railing(face: str) -> RuleLayout:
    """A 3 m wall along y at x = 0, a 2 x 1.5 m balcony out on its `face` side, its railing on top."""
    sign = 1 if face[0] == "+" else -1
    wall = Component(id="Wall_0000", category="wall", center_m=(0, 0, 3), size_m=(0.3, 6, 6))
    balcony = Component(
        id="Balcony_0001",
        category="balcony",
        center_m=(sign * 0.9, 0, 3.1),
        size_m=(1.5, 2.0, 0.2),
        parent="Wall_0000",
        attachment=Attachment(target="Wall_0000", face=face, uv=(0.5, 0.5)),
    )
    railing = Component(
        id="Railing_0002",
        category="railing",
        center_m=(sign * 0.9, 0, 3.7),
        size_m=(1.5, 2.0, 1.0),
        parent="Balcony_0001",
        attachment=Attachment(target="Balcony_0001", face="top", uv=(0.5, 0.5)),
    )
    return RuleLayout(scale_m=6, generator=Generator(source="user"), components=[wall, balcony, railing])


@pytest.mark.parametrize("face", ["+x", "-x"])
def test_a_railing_on_a_balcony_runs_round_its_three_open_edges_and_leaves_the_walls_side_open(face):
    sign = 1 if face[0] == "+" else -1
    inputs = all_inputs(balcony_with_railing(face))["Railing_0002"]
    assert inputs.size[1] > RAILING_RUN_DEEPEST_M  # as deep as its balcony: an enclosure
    parts = build_parts(LIBRARY.style("railing", "solid"), inputs)
    body = to_manifold(parts[0].vertices, parts[0].triangles, "railing body")
    lo, hi = extent(parts[0])
    assert lo[:2] == pytest.approx([-0.75, -1.0], abs=1e-6) and hi[:2] == pytest.approx([0.75, 1.0], abs=1e-6)
    assert body.volume() < 0.3 * 1.5 * 2.0 * 1.0  # runs, not a plate filling the box

    def solid_at(x, y):  # is there railing in a 10 cm column at (x, y), component-local?
        return not (body ^ box((x - 0.05, y - 0.05, -0.3), (x + 0.05, y + 0.05, 0.3))).is_empty()

    assert solid_at(sign * 0.7, 0.0)  # the front, away from the wall
    assert solid_at(0.0, 0.95) and solid_at(0.0, -0.95)  # both sides
    assert not solid_at(-sign * 0.7, 0.0)  # the wall's side is open
    assert not solid_at(0.0, 0.0)  # and the balcony's middle free
    for part in parts:
        assert open_edges(part.triangles) == 0


def test_a_shallow_railing_is_one_straight_run():
    parts = parts_of("railing", "solid", (3.0, 0.15, 1.0))
    assert mesh_volume(parts["body"].vertices, parts["body"].triangles) == pytest.approx(3.0 * 0.15 * 0.95, rel=0.02)


def test_openings_outline_is_rectangular_so_one_hole_fits_every_style():
    inputs = all_inputs(wall_with_windows())["Window_0001"]
    for style in LIBRARY.styles("window"):
        lo = np.min([p.vertices.min(axis=0) for p in build_parts(style, inputs) if len(p.vertices)], axis=0)
        hi = np.max([p.vertices.max(axis=0) for p in build_parts(style, inputs) if len(p.vertices)], axis=0)
        assert hi[0] - lo[0] == pytest.approx(1.0, abs=1e-6) and hi[2] - lo[2] == pytest.approx(1.2, abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(
    cells=st.sets(st.tuples(st.integers(0, 9), st.integers(0, 3)), min_size=1, max_size=40),
    thickness_mm=st.integers(50, 300),
    inset_mm=st.integers(50, 300),
)
def test_a_wall_with_many_openings_stays_closed_and_keeps_the_volume_identity(cells, thickness_mm, inset_mm):
    thickness, inset = 2 * thickness_mm / 1000, inset_mm / 1000  # corners on the 1 mm grid, as rules put them
    wall = Component(id="Wall_0000", category="wall", center_m=(0, 0, 3), size_m=(10, thickness, 6))
    openings = [
        Component(
            id=f"Window_{i + 1:04d}",
            category="window",
            size_m=(1 - 2 * inset, 0.4, 1.5 - 2 * inset),
            center_m=(-4.5 + cx, 0, 0.75 + 1.5 * cz),
            parent="Wall_0000",
            attachment=Attachment(target="Wall_0000", face="+y", uv=(0.5, 0.5)),
        )
        for i, (cx, cz) in enumerate(sorted(cells))
    ]
    layout = RuleLayout(scale_m=10, generator=Generator(source="user"), components=[wall, *openings])
    inputs = all_inputs(layout)["Wall_0000"]
    want = 10 * wall.size_m[1] * 6 - len(openings) * (1 - 2 * inset) * (1.5 - 2 * inset) * wall.size_m[1]
    for style in ("plain", "curtain"):
        body = build_parts(LIBRARY.style("wall", style), inputs)
        body = next(p for p in body if p.name == "body")
        assert open_edges(body.triangles) == 0
        assert mesh_volume(body.vertices, body.triangles) == pytest.approx(want, rel=1e-4)
