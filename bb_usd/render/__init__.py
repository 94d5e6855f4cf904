"""Headless, deterministic pictures of box layouts and building meshes (numpy + Pillow only):
`common.py` the camera and colours, `layouts.py` the layout views, `meshes.py` the building
preview.

Three pictures:

* `render_layout(layout, "top")`: the paper's evaluation view (ARCHITECTURE §8, image FD/KID). An
  orthographic camera looks from direction (0, 0, 1) toward the unit cube's centre
  (0.5, 0.5, 0.5). Every box is its x/y rectangle, filled with its category colour at alpha 0.3
  over a white background. The unit square fills the image less a fixed margin
  (`MARGIN_FRACTION` per side); x points right and y up.
* `render_layout(layout, "oblique")`: a fixed axonometric preview of the same unit cube
  (layout.png). The visible faces of each box are drawn back to front (painter's algorithm),
  category colour with fixed per-face shading, alpha 0.3 fill and thin darker edges.
* `render_meshes(meshes)`: the building preview (preview.png). The same oblique camera, fitted
  to the bounds of all meshes; opaque triangles, flat Lambert shading under a fixed light,
  2x supersampled. Visibility is a vectorised numpy z-buffer rather than painter's algorithm:
  painter's lets geometry hidden behind a wall (floor slabs, inner faces) bleed through large
  wall triangles, while the z-buffer is exact per pixel, so windows carved through walls show
  exactly what lies behind them.

Determinism: the same input always gives the same bytes. Boxes are ordered by a full key
(top z first, then bottom z, category and the rest of the geometry), so the input order of the
boxes never changes the picture; identical boxes are interchangeable.

Rasterisation rule of the top view: a pixel belongs to a rectangle when its centre lies inside
(half-open on the far side). A box thinner than a pixel still covers the one pixel under its
centre, so thin pipes and railings never vanish from an evaluation image.

Empty input: a layout with zero boxes renders as a blank white image (a generated sample may
decode to no boxes, and an evaluation must still score it). `render_meshes` raises
`InputError` when there is no triangle at all: there are no bounds to fit a camera to, and an
empty building preview means the geometry step produced nothing.
"""

from bb_usd.render.common import ALPHA, BACKGROUND, CATEGORY_COLORS, MARGIN_FRACTION, MESH_BACKGROUND, OrthoCamera
from bb_usd.render.layouts import layout_camera, render_layout, save_layout_png, top_view_pixel
from bb_usd.render.meshes import PreviewMesh, mesh_camera, render_meshes, save_preview_png

__all__ = [
    "ALPHA",
    "BACKGROUND",
    "CATEGORY_COLORS",
    "MARGIN_FRACTION",
    "MESH_BACKGROUND",
    "OrthoCamera",
    "PreviewMesh",
    "layout_camera",
    "mesh_camera",
    "render_layout",
    "render_meshes",
    "save_layout_png",
    "save_preview_png",
    "top_view_pixel",
]
