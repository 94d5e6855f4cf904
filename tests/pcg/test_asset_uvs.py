"""The asset's own UV layout (`st1`): a texture made for an asset at its natural size stays where
it was on every part at any size, fixed borders keep their share of it, and it reads unmirrored
from outside (that every baked mesh carries it: test_uvs.py)."""

import numpy as np
import pytest

from bb_usd.assets.library import load_library
from bb_usd.pcg.parts import build_parts
from bb_usd.pcg.placement import ComponentInputs

LIBRARY = load_library()
OPENING_STYLES = [(c, s.name) for c in ("door", "window") for s in LIBRARY.styles(c) if s.projection_m == 0]


def parts_at(category: str, style: str, scale: tuple[float, float, float], turns: int = 0, offset=(0.0, 0.0, 0.0)):
    asset = LIBRARY.style(category, style)
    size = tuple(float(n * k) for n, k in zip(asset.size_ratio, scale, strict=True))
    return {p.name: p for p in build_parts(asset, ComponentInputs(category, turns, size, offset)) if len(p.triangles)}


def uv_bounds(part) -> np.ndarray:
    return np.concatenate([part.asset_uvs.min(axis=0), part.asset_uvs.max(axis=0)])


@pytest.mark.parametrize("category,style", OPENING_STYLES)
def test_each_part_keeps_its_place_in_the_texture_at_any_size(category, style):
    natural = parts_at(category, style, (1, 1, 1))
    stretched = parts_at(category, style, (2.1, 1, 1.4))
    rules = LIBRARY.style(category, style).stretch
    for name, part in natural.items():
        assert part.asset_uvs.shape == (3 * len(part.triangles), 2)
        assert part.asset_uvs.min() >= -1e-6 and part.asset_uvs.max() <= 1 + 1e-6, name
        # A tiled part gains elements as it grows (muntins, slats), and a profile is redrawn at
        # its size so its arc stays circular: only the stretched parts keep their bounds exactly.
        if rules[name] in ("fixed-border", "scale"):
            assert uv_bounds(stretched[name]) == pytest.approx(uv_bounds(part), abs=1e-5), name


def test_a_fixed_border_keeps_its_share_of_the_texture():
    asset = LIBRARY.style("window", "casement")
    (left, _), _, _ = asset.border.margins
    for scale in (1.0, 1.7, 3.0):
        glass = parts_at("window", "casement", (scale, 1, scale))["glass"]
        # The glass fills the frame's inside: its left edge is where the border ends in UV.
        assert glass.asset_uvs[:, 0].min() == pytest.approx(left / asset.size_ratio[0], abs=1e-6)


def test_the_front_reads_unmirrored_from_outside():
    frame = parts_at("door", "panel", (1, 1, 1))["frame"]
    corners = frame.vertices[frame.triangles]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    front = normals[:, 1] > 0.9 * np.linalg.norm(normals, axis=1)  # canonical +y is the outer side
    x, u = corners[front].reshape(-1, 3)[:, 0], frame.asset_uvs.reshape(-1, 3, 2)[front].reshape(-1, 2)[:, 0]
    # Seen from outside (looking along -y, z up), the viewer's right is -x: u grows that way.
    assert np.corrcoef(x, u)[0, 1] == pytest.approx(-1.0, abs=1e-9)


def test_a_turned_and_moved_part_keeps_its_layout():
    still = parts_at("window", "casement", (1.3, 1, 1.1))
    for turns in (1, 2, 3):
        moved = parts_at("window", "casement", (1.3, 1, 1.1), turns=turns, offset=(0.4, -0.2, 0.1))
        for name, part in still.items():
            got = np.unique(np.round(moved[name].asset_uvs, 6), axis=0)
            assert np.array_equal(got, np.unique(np.round(part.asset_uvs, 6), axis=0)), (turns, name)


def test_every_run_of_a_balcony_railing_maps_into_its_own_layout():
    asset = LIBRARY.style("railing", "bars")
    size = (3.6, 1.3, float(asset.size_ratio[2]))  # deep: a front run and two side runs
    for part in build_parts(asset, ComponentInputs("railing", 0, size, (0.0, 0.0, 0.0))):
        if len(part.triangles):
            assert part.asset_uvs.min() >= -1e-6 and part.asset_uvs.max() <= 1 + 1e-6, part.name
