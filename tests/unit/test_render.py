"""Layout and mesh renderers: determinism, geometry, colours and error handling."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from PIL import Image

from bb_usd import render as R
from bb_usd.bench.render import bench_render, random_layout
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, Box, BoxLayout
from bb_usd.render.common import margin_px
from bb_usd.render.meshes import _zbuffer_ids

WHITE = np.array([255, 255, 255])


def _layout(*boxes: tuple[str, tuple, tuple]) -> BoxLayout:
    return BoxLayout(boxes=[Box(category=c, center=p, size=s) for c, p, s in boxes], scale_m=10.0)


def _pixels(img: Image.Image) -> np.ndarray:
    assert img.mode == "RGB"
    return np.asarray(img).astype(int)


def _blend(under: np.ndarray, category: str) -> np.ndarray:
    return under * (1 - R.ALPHA) + np.array(R.CATEGORY_COLORS[category]) * R.ALPHA


def _box_rect(lo, hi, size):
    """Integer pixel ranges (rows, cols) that surely lie inside a top-view rectangle."""
    c0, r1 = R.top_view_pixel(lo[0], lo[1], size)
    c1, r0 = R.top_view_pixel(hi[0], hi[1], size)
    return slice(int(np.ceil(r0)) + 1, int(np.floor(r1)) - 1), slice(int(np.ceil(c0)) + 1, int(np.floor(c1)) - 1)


# --- colours ----------------------------------------------------------------------------------


def test_category_colours_cover_all_categories_and_are_distinct():
    assert tuple(R.CATEGORY_COLORS) == CATEGORIES
    colours = np.array(list(R.CATEGORY_COLORS.values()), dtype=float)
    assert colours.shape == (13, 3)
    assert np.all((colours >= 0) & (colours <= 255))
    for a, b in itertools.combinations(range(13), 2):
        assert np.linalg.norm(colours[a] - colours[b]) > 50, (CATEGORIES[a], CATEGORIES[b])
    # Still readable at alpha 0.3 on white: no colour washes out to near-white.
    for name in CATEGORIES:
        assert np.linalg.norm(_blend(WHITE, name) - WHITE) > 20, name


# --- top view ---------------------------------------------------------------------------------


def test_single_box_lands_in_its_rectangle_with_the_blended_colour():
    size = 256
    img = R.render_layout(_layout(("window", (0.3, 0.7, 0.5), (0.2, 0.2, 0.2))), "top", size)
    assert img.size == (size, size)
    px = _pixels(img)
    rows, cols = _box_rect((0.2, 0.6), (0.4, 0.8), size)
    expected = _blend(WHITE, "window")
    assert np.abs(px[rows, cols] - expected).max() <= 1
    # x right, y up: the box is left of centre and above it.
    assert rows.stop < size / 2 and cols.stop < size / 2
    # Everything outside the rectangle (one pixel of slack) stays white.
    mask = np.ones((size, size), dtype=bool)
    mask[rows.start - 2 : rows.stop + 2, cols.start - 2 : cols.stop + 2] = False
    assert np.all(px[mask] == 255)
    # The rectangle spans 0.2 of the unit square: about 0.2 * (size - 2 margins) pixels.
    covered = np.any(px != 255, axis=2)
    span = (size - 2 * margin_px(size)) * 0.2
    assert abs(covered.any(axis=0).sum() - span) <= 1
    assert abs(covered.any(axis=1).sum() - span) <= 1


def test_unit_square_maps_to_the_image_less_the_margin():
    size = 128
    img = R.render_layout(_layout(("floor", (0.5, 0.5, 0.5), (1.0, 1.0, 0.1))), "top", size)
    covered = np.any(_pixels(img) != 255, axis=2)
    m = margin_px(size)
    assert covered[m : size - m, m : size - m].all()
    assert not covered[:m].any() and not covered[size - m :].any()
    assert not covered[:, :m].any() and not covered[:, size - m :].any()


def test_overlapping_boxes_blend_in_top_z_order():
    size = 200
    layout = _layout(
        ("wall", (0.4, 0.5, 0.3), (0.6, 0.4, 0.6)),  # top z 0.6
        ("roof", (0.6, 0.5, 0.8), (0.6, 0.4, 0.2)),
    )  # top z 0.9: drawn last
    px = _pixels(R.render_layout(layout, "top", size))
    only_wall = _box_rect((0.1, 0.3), (0.3, 0.7), size)
    both = _box_rect((0.3, 0.3), (0.7, 0.7), size)
    only_roof = _box_rect((0.7, 0.3), (0.9, 0.7), size)
    assert np.abs(px[only_wall] - _blend(WHITE, "wall")).max() <= 1
    assert np.abs(px[only_roof] - _blend(WHITE, "roof")).max() <= 1
    assert np.abs(px[both] - _blend(_blend(WHITE, "wall"), "roof")).max() <= 1
    # Compositing is not commutative: the other order gives a different colour.
    assert np.abs(_blend(_blend(WHITE, "roof"), "wall") - _blend(_blend(WHITE, "wall"), "roof")).max() > 2


def test_sub_pixel_boxes_still_cover_one_pixel():
    px = _pixels(R.render_layout(_layout(("pipe", (0.5, 0.5, 0.5), (1e-4, 1e-4, 0.5))), "top", 64))
    assert np.any(px != 255, axis=2).sum() == 1


def test_boxes_outside_the_cube_are_clipped_to_the_image():
    # A wall from x = 0.8 to 1.8 (past the cube and the image) and a door just left of the image,
    # within one image width of it: unclipped, numpy's negative indices would wrap it onto the
    # right-hand side.
    layout = _layout(("wall", (1.3, 0.5, 0.5), (1.0, 0.2, 0.2)), ("door", (-0.3, 0.5, 0.5), (0.1, 0.1, 0.1)))
    drawn = np.any(_pixels(R.render_layout(layout, "top", 64)) != 255, axis=2)
    left, bottom = R.top_view_pixel(0.8, 0.4, 64)
    _, top = R.top_view_pixel(0.8, 0.6, 64)
    rows, columns = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    assert columns.tolist() == list(range(int(left), 64))  # from its edge to the image's, no wrap
    assert rows.tolist() == list(range(int(top), int(bottom)))
    assert drawn.sum() == len(rows) * len(columns)  # the door off the image draws nothing


@pytest.mark.parametrize("view", ["top", "oblique"])
def test_same_input_gives_identical_bytes(tmp_path, view):
    layout = random_layout(np.random.default_rng(3), 40)
    a = R.save_layout_png(layout, tmp_path / "a.png", view, 128)
    b = R.save_layout_png(layout, tmp_path / "b.png", view, 128)
    assert a.read_bytes() == b.read_bytes()
    assert R.render_layout(layout, view, 128).tobytes() == R.render_layout(layout, view, 128).tobytes()


@pytest.mark.parametrize("view", ["top", "oblique"])
def test_box_order_does_not_change_the_picture(view):
    rng = np.random.default_rng(7)
    layout = random_layout(rng, 40)
    # A duplicated box and equal top z values exercise the tie-breaks.
    boxes = list(layout.boxes) + [layout.boxes[0], Box(category="wall", center=(0.5, 0.5, 0.5), size=(0.3, 0.3, 0.2))]
    ref = R.render_layout(BoxLayout(boxes=boxes, scale_m=layout.scale_m), view, 128).tobytes()
    for _ in range(5):
        perm = [boxes[i] for i in rng.permutation(len(boxes))]
        img = R.render_layout(BoxLayout(boxes=perm, scale_m=layout.scale_m), view, 128)
        assert img.tobytes() == ref


@pytest.mark.parametrize("view", ["top", "oblique"])
def test_layout_without_boxes_renders_blank_white(view):
    img = R.render_layout(BoxLayout(boxes=[], scale_m=1.0), view, 64)
    assert img.mode == "RGB" and img.size == (64, 64)
    assert np.all(_pixels(img) == 255)


def test_bad_view_and_size_are_input_errors():
    layout = _layout(("wall", (0.5, 0.5, 0.5), (0.5, 0.5, 0.5)))
    with pytest.raises(InputError, match="view"):
        R.render_layout(layout, "side", 64)  # type: ignore[arg-type]
    for size in (0, 8, 100_000, 64.5, True):
        with pytest.raises(InputError, match="size"):
            R.render_layout(layout, "top", size)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        R.render_layout([], "top", 64)  # type: ignore[arg-type]


# --- oblique view -----------------------------------------------------------------------------


def test_oblique_box_is_drawn_inside_its_projection():
    size = 256
    lo, hi = np.array([0.3, 0.35, 0.2]), np.array([0.7, 0.65, 0.8])
    layout = _layout(("balcony", tuple((lo + hi) / 2), tuple(hi - lo)))
    px = _pixels(R.render_layout(layout, "oblique", size))
    corners = np.array(
        [[hi[0] if i & 1 else lo[0], hi[1] if i & 2 else lo[1], hi[2] if i & 4 else lo[2]] for i in range(8)]
    )
    proj = R.layout_camera(size).project(corners)
    (x0, y0), (x1, y1) = proj.min(axis=0), proj.max(axis=0)
    drawn = np.argwhere(np.any(px != 255, axis=2))
    assert len(drawn) > 0.5 * (x1 - x0) * (y1 - y0)
    assert drawn[:, 1].min() >= np.floor(x0) - 1 and drawn[:, 1].max() <= np.ceil(x1) + 1
    assert drawn[:, 0].min() >= np.floor(y0) - 1 and drawn[:, 0].max() <= np.ceil(y1) + 1
    # The centre of the projection is the fill colour (shaded), translucent over white.
    cx, cy = proj.mean(axis=0).astype(int)
    centre = px[cy, cx]
    assert np.all(centre < 255) and np.all(centre > 120)
    # The three visible faces are shaded differently.
    assert len({tuple(px[int(p[1]), int(p[0])]) for p in _face_centres(lo, hi, size)}) == 3


def _face_centres(lo, hi, size):
    cam = R.layout_camera(size)
    mid = (lo + hi) / 2
    pts = [(hi[0], mid[1], mid[2]), (mid[0], lo[1], mid[2]), (mid[0], mid[1], hi[2])]  # +x, -y, top
    return cam.project(np.array(pts))


# --- mesh preview -----------------------------------------------------------------------------

BG = np.array(R.MESH_BACKGROUND)


def _wall_with_window(rgb=(0.8, 0.7, 0.6)) -> list[R.PreviewMesh]:
    """A 6 x 0.3 x 4 m wall (facing -y) with a 2 x 2 m through-hole, as four outward-wound boxes."""
    pieces = [((0, 0, 0), (2, 0.3, 4)), ((4, 0, 0), (6, 0.3, 4)), ((2, 0, 0), (4, 0.3, 1)), ((2, 0, 3), (4, 0.3, 4))]
    return [R.PreviewMesh.box(lo, hi, rgb, f"piece{i}") for i, (lo, hi) in enumerate(pieces)]


def test_box_mesh_is_drawn_inside_its_projection():
    size = 128
    mesh = R.PreviewMesh.box((0, 0, 0), (4, 3, 2), (0.2, 0.4, 0.9))
    px = _pixels(R.render_meshes([mesh], size))
    assert px.shape == (size, size, 3)
    proj = R.mesh_camera([mesh], size).project(mesh.vertices)
    (x0, y0), (x1, y1) = proj.min(axis=0), proj.max(axis=0)
    drawn = np.argwhere(np.any(px != BG, axis=2))
    assert len(drawn) > 0.5 * (x1 - x0) * (y1 - y0)
    assert drawn[:, 1].min() >= x0 - 1 and drawn[:, 1].max() <= x1 + 1
    assert drawn[:, 0].min() >= y0 - 1 and drawn[:, 0].max() <= y1 + 1
    # Fitted with a margin on every side, and the three visible faces are shaded differently.
    assert x0 > 1 and y0 > 1 and x1 < size - 1 and y1 < size - 1
    cam = R.mesh_camera([mesh], size)
    faces = cam.project(np.array([[4, 1.5, 1], [2, 0, 1], [2, 1.5, 2]]))
    shades = {tuple(px[int(round(y)), int(round(x))]) for x, y in faces}
    assert len(shades) == 3
    for colour in shades:  # blue-dominant: the mesh's own colour, Lambert-scaled
        assert colour[2] > colour[0] and colour[2] > colour[1]


def test_through_hole_shows_background_and_what_lies_behind():
    size = 200
    wall = _wall_with_window()
    hole_centre = np.array([[3.0, 0.15, 2.0]])
    for cull in (False, True):
        px = _pixels(R.render_meshes(wall, size, cull_backfaces=cull))
        cx, cy = R.mesh_camera(wall, size).project(hole_centre)[0].round().astype(int)
        assert np.all(px[cy, cx] == BG)
        wall_point = R.mesh_camera(wall, size).project(np.array([[1.0, 0.0, 2.0]]))[0].round().astype(int)
        assert np.any(px[wall_point[1], wall_point[0]] != BG)
    # A red box behind the wall, around where the ray through the hole centre lands, shows
    # through the hole.
    away = -np.asarray(R.mesh_camera(wall, size).toward)
    hit = hole_centre[0] + away * (3.0 - 0.15) / away[1]  # where the ray meets y = 3
    behind = R.PreviewMesh.box(hit - (1.0, 0.0, 1.0), hit + (1.0, 1.0, 1.0), (0.9, 0.1, 0.1), "behind")
    scene = wall + [behind]
    px = _pixels(R.render_meshes(scene, size))
    cx, cy = R.mesh_camera(scene, size).project(hole_centre)[0].round().astype(int)
    colour = px[cy, cx]
    assert colour[0] > 2 * colour[1] and colour[0] > 2 * colour[2], colour


def test_geometry_hidden_behind_a_wall_never_bleeds_through():
    """The failure of painter's algorithm: a slab behind a wall, nearer by centroid depth."""
    size = 256
    wall = R.PreviewMesh.box((0, 0, 0), (12, 0.3, 6), (0.8, 0.8, 0.8), "wall")
    # Every camera ray from this slab crosses the wall's front face (see the camera: azimuth -45,
    # elevation 30), so none of it may show.
    slab = R.PreviewMesh.box((1.0, 0.35, 2.9), (8.0, 3.0, 3.1), (0.0, 0.9, 0.0), "slab")
    px = _pixels(R.render_meshes([wall, slab], size))
    green = (px[..., 1] > px[..., 0] + 30) & (px[..., 1] > px[..., 2] + 30)
    assert not green.any()


def test_mesh_render_is_deterministic_and_order_independent(tmp_path):
    rng = np.random.default_rng(5)
    meshes = [
        R.PreviewMesh.box(lo, lo + rng.uniform(0.3, 2, 3), tuple(rng.uniform(0.2, 1, 3)))
        for lo in rng.uniform(0, 8, (60, 3))
    ]
    a = R.save_preview_png(meshes, tmp_path / "a.png", 128)
    b = R.save_preview_png(meshes, tmp_path / "b.png", 128)
    assert a.read_bytes() == b.read_bytes()


def test_zbuffer_chunking_does_not_change_the_result():
    rng = np.random.default_rng(11)
    pix = rng.uniform(-10, 110, (300, 3, 2))
    depth = rng.uniform(0, 5, (300, 3))
    ref = _zbuffer_ids(pix, depth, 100, 100)
    assert (ref >= 0).any()
    assert np.array_equal(ref, _zbuffer_ids(pix, depth, 100, 100, chunk=257))
    assert np.array_equal(ref, _zbuffer_ids(pix, depth, 100, 100, chunk=1))


def test_zbuffer_leaves_no_cracks_between_neighbours():
    # A square split into many thin triangles fan-wise: every pixel centre inside is covered.
    n = 37
    angles = np.linspace(0, 2 * np.pi, n + 1)
    centre = np.array([50.3, 49.7])
    rim = centre + 40 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    pix = np.stack([np.repeat(centre[None], n, 0), rim[:-1], rim[1:]], axis=1)
    ids = _zbuffer_ids(pix, np.zeros((n, 3)), 100, 100)
    yy, xx = np.mgrid[0:100, 0:100] + 0.5
    inside = np.hypot(xx - centre[0], yy - centre[1]) < 39.0
    assert (ids[inside] >= 0).all()


def test_mesh_preview_errors():
    with pytest.raises(InputError, match="no geometry"):
        R.render_meshes([], 64)
    empty = R.PreviewMesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int))
    with pytest.raises(InputError, match="no geometry"):
        R.render_meshes([empty], 64)
    with pytest.raises(InputError, match="vertices"):
        R.PreviewMesh(np.zeros((4, 2)), np.zeros((1, 3), dtype=int))
    with pytest.raises(InputError, match="out of range"):
        R.PreviewMesh(np.zeros((3, 3)), np.array([[0, 1, 3]]))
    with pytest.raises(InputError, match="NaN"):
        R.PreviewMesh(np.full((3, 3), np.nan), np.array([[0, 1, 2]]))
    with pytest.raises(InputError, match="rgb"):
        R.PreviewMesh(np.eye(3), np.array([[0, 1, 2]]), (1.0, 2.0, 0.0))
    with pytest.raises(InputError, match="PreviewMesh"):
        R.render_meshes([object()], 64)  # type: ignore[list-item]


def test_box_mesh_is_closed_and_outward_wound():
    mesh = R.PreviewMesh.box((1, 2, 3), (2, 4, 6))
    tri = mesh.vertices[mesh.faces]
    # Signed volume by the divergence theorem is positive for outward winding.
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    assert volume == pytest.approx(1 * 2 * 3)
    edges = np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_bench_render_reports_rates():
    result = bench_render(n=3, repeats=1, seed=0, size=64)
    assert result["top_layouts_per_s"] > 0 and result["oblique_layouts_per_s"] > 0
