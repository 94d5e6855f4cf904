"""Reads the component asset library (asset_prims/, installed as bb_usd.asset_prims).

The library is the only source of allowed style families and materials: templates and planners
ask it, so adding an asset file extends every planner with no code change. Only layer metadata
is read here (no stage is composed), which keeps loading the whole library cheap.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdShade

from bb_usd.assets.specs import Border, ProfileSpec, TileSpec
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, OPENINGS
from bb_usd.vectors import vec3

STRETCH_RULES = ("scale", "fixed-border", "tile", "profile")
PROFILE_PIECES = {"arch": ("arch", "glass", "leaf", "tympanum"), "round": ("frame", "glass", "tympanum")}


def stands_on(mounts: tuple[str, ...], host: str | None, host_style: str | None = None) -> bool:
    """Whether a style that mounts on `mounts` stands on a box of category `host` styled
    `host_style`. A mount is a category ("roof": any roof) or a category and one of its styles
    ("roof:gable"); no mounts at all: anything. Where the host's style is not known yet
    (`host_style` None), a style-qualified mount counts for its whole category: the style could
    stand there once the host is styled."""
    if not mounts:
        return True
    for category, style in map(mount_parts, mounts):
        if category == host and (not style or host_style is None or style == host_style):
            return True
    return False


def mount_parts(mount: str) -> tuple[str, str]:
    """A mount as (category, style), the style "" where the mount names a whole category."""
    category, _, style = mount.partition(":")
    return category, style


# Where an opening's asset declares no setback: the frame's outer face 5 cm behind the wall's.
DEFAULT_SETBACK_M = 0.05


@dataclass(frozen=True)
class AssetStyle:
    category: str
    name: str
    description: str
    tags: tuple[str, ...]
    size_ratio: tuple[float, float, float]
    materials: tuple[str, ...]
    default_material: str
    stretch: dict[str, str]  # sub-component -> stretch rule, sorted by name (USD keeps dictionary keys sorted)
    stretch_axes: str  # the axes the asset stretches on (others keep natural size)
    border: Border  # the slice border of fixed-border parts
    tiles: dict[str, TileSpec]  # tile sub-components' parameters
    profiles: dict[str, ProfileSpec]  # profile sub-components' outlines
    fixed_materials: dict[str, str]
    mounts: tuple[str, ...]  # the categories it stands on; empty: any its category attaches to
    path: Path
    # Doors and windows: how far the frame's outer face sits behind its wall's outer face (m),
    # and how far a bay stands out of it (0: the opening sits within the wall).
    setback_m: float = 0.0
    projection_m: float = 0.0

    @property
    def asset_id(self) -> str:
        return f"{self.category}/{self.name}"

    @property
    def subcomponents(self) -> tuple[str, ...]:
        return tuple(self.stretch)

    def part_meshes(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The natural-size (vertices, triangles) of each scale and fixed-border sub-component
        (tile and profile parts are drawn at each size instead)."""
        return _part_meshes(self.path, tuple(n for n, rule in self.stretch.items() if rule not in ("tile", "profile")))


@dataclass(frozen=True)
class MaterialLook:
    name: str
    diffuse: tuple[float, float, float]
    roughness: float
    metallic: float
    opacity: float
    description: str


@functools.cache
def _part_meshes(path: Path, names: tuple[str, ...]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    stage = Usd.Stage.Open(str(path), Usd.Stage.LoadNone)
    root = stage.GetDefaultPrim() if stage else None
    if not root:
        raise InputError(f"{path}: cannot open asset stage")
    meshes = {}
    for name in names:
        mesh = UsdGeom.Mesh(root.GetChild(name))
        if not mesh:
            raise InputError(f"{path}: sub-component {name!r} has no Mesh prim")
        points = mesh.GetPointsAttr().Get()
        counts = mesh.GetFaceVertexCountsAttr().Get()
        indices = mesh.GetFaceVertexIndicesAttr().Get()
        if not points or counts is None or indices is None or any(c != 3 for c in counts):
            raise InputError(f"{path}: sub-component {name!r} is not a non-empty triangle mesh")
        vertices = np.asarray(points, dtype=np.float64)
        triangles = np.asarray(indices, dtype=np.int32).reshape(-1, 3)
        if triangles.min() < 0 or triangles.max() >= len(vertices):
            raise InputError(f"{path}: sub-component {name!r} has face indices outside its points")
        meshes[name] = (vertices, triangles)
    return meshes


def _read_style(path: Path) -> AssetStyle:
    try:
        layer = Sdf.Layer.FindOrOpen(str(path))
    except Tf.ErrorException:
        layer = None
    if layer is None:
        raise InputError(f"{path}: cannot open asset layer")
    root = layer.GetPrimAtPath(Sdf.Path.absoluteRootPath.AppendChild(layer.defaultPrim))
    if root is None or "bb" not in root.customData:
        raise InputError(f"{path}: asset has no bb customData on its default prim")
    meta = root.customData["bb"]
    try:
        stretch = dict(meta["stretch"])
        style = AssetStyle(
            category=meta["category"],
            name=layer.defaultPrim,
            description=meta["description"],
            tags=tuple(meta["styleTags"]),
            size_ratio=vec3(meta["sizeRatio"]),
            materials=tuple(meta["materials"]),
            default_material=meta["defaultMaterial"],
            stretch=stretch,
            stretch_axes=str(meta["stretchAxes"]),
            border=Border.from_flat(meta["border"]),
            tiles={name: TileSpec.from_custom_data(dict(spec)) for name, spec in dict(meta["tiles"]).items()},
            profiles={name: ProfileSpec.from_custom_data(dict(s)) for name, s in dict(meta["profiles"]).items()},
            fixed_materials=dict(meta["fixedMaterials"]),
            mounts=tuple(meta["mounts"]),
            path=path,
            setback_m=float(meta.get("setback", DEFAULT_SETBACK_M if meta["category"] in OPENINGS else 0.0)),
            projection_m=float(meta.get("projection", 0.0)),
        )
    except KeyError as exc:
        raise InputError(f"{path}: asset metadata lacks {exc.args[0]!r}") from None
    except (TypeError, ValueError, IndexError) as exc:
        raise InputError(f"{path}: asset metadata is malformed ({exc})") from None
    for name, rule in style.stretch.items():
        if rule not in STRETCH_RULES:
            raise InputError(
                f"{path}: sub-component {name!r} has unknown stretch rule {rule!r} (rules: {', '.join(STRETCH_RULES)})"
            )
        if rule == "tile" and name not in style.tiles:
            raise InputError(f"{path}: tile sub-component {name!r} has no tile parameters")
        if rule == "profile":
            profile = style.profiles.get(name)
            if profile is None or profile.piece not in PROFILE_PIECES.get(profile.head, ()):
                raise InputError(
                    f"{path}: profile sub-component {name!r} needs a profile with a head of "
                    f"{' or '.join(PROFILE_PIECES)} and one of its pieces"
                )
    for key, value in (("setback", style.setback_m), ("projection", style.projection_m)):
        if not (np.isfinite(value) and value >= 0):
            raise InputError(f"{path}: {key} must be a distance of 0 m or more, got {value}")
    if style.projection_m > style.size_ratio[1]:
        raise InputError(f"{path}: projection {style.projection_m} m is more than the asset's depth")
    return style


def _read_looks(path: Path) -> dict[str, MaterialLook]:
    stage = Usd.Stage.Open(str(path), Usd.Stage.LoadNone)
    looks = {}
    for prim in stage.GetPrimAtPath("/Looks").GetChildren():
        shader = UsdShade.Shader(prim.GetChild("PreviewSurface"))
        value = lambda name: shader.GetInput(name).Get()  # noqa: E731
        looks[prim.GetName()] = MaterialLook(
            name=prim.GetName(),
            diffuse=vec3(value("diffuseColor")),
            roughness=float(value("roughness")),
            metallic=float(value("metallic")),
            opacity=float(value("opacity")),
            description=prim.GetDocumentation(),
        )
    return looks


class AssetLibrary:
    def __init__(self, folder: Path):
        self.folder = folder
        self.materials_path = folder / "materials.usda"
        self._styles: dict[str, dict[str, AssetStyle]] = {c: {} for c in CATEGORIES}
        for path in sorted(folder.glob("*/*.usda")):
            style = _read_style(path)
            if style.category not in self._styles:
                raise InputError(f"{path}: unknown category {style.category!r}")
            self._styles[style.category][style.name] = style
        self.looks = _read_looks(self.materials_path)
        self._digests: dict[str, str] = {}
        for styles in self._styles.values():
            for style in styles.values():
                missing = [m for m in (*style.materials, *style.fixed_materials.values()) if m not in self.looks]
                if missing:
                    raise InputError(f"{style.path}: materials {missing} are not in {self.materials_path}")
                for mount in style.mounts:
                    category, host_style = mount_parts(mount)
                    if category not in self._styles or (host_style and host_style not in self._styles[category]):
                        raise InputError(f"{style.path}: mount {mount!r} names no category or style of the library")

    def digest(self, category: str) -> str:
        """A hash of the category's asset files: geometry built from them is stale when it changes."""
        if category not in self._digests:
            sha = hashlib.sha256()
            for style in self._styles[category].values():
                sha.update(style.path.read_bytes())
            self._digests[category] = sha.hexdigest()[:16]
        return self._digests[category]

    def styles(self, category: str) -> list[AssetStyle]:
        return list(self._styles[category].values())

    def style(self, category: str, name: str) -> AssetStyle:
        try:
            return self._styles[category][name]
        except KeyError:
            allowed = ", ".join(self._styles.get(category, {}))
            raise InputError(f"style: {name!r} is not a {category} style (allowed: {allowed})") from None

    def materials(self, category: str) -> tuple[str, ...]:
        """Allowed materials of a category: the union over its styles, in library order."""
        seen: dict[str, None] = {}
        for style in self._styles[category].values():
            seen.update(dict.fromkeys(style.materials))
        return tuple(seen)

    def retrieve(
        self, category: str, family: str | None, size: tuple[float, float, float], host: str | None = None
    ) -> AssetStyle:
        """Category, then style (with none given, those that stand on a box of category `host`,
        where any does, and no bay), then the closest size ratio; ties break on the style name."""
        candidates = [self.style(category, family)] if family else self.styles(category)
        if not candidates:
            raise InputError(f"asset library has no {category} styles")
        if not family:
            # A bay changes the facade: it is chosen by name (a planner, an edit), never by size.
            candidates = [s for s in candidates if s.projection_m == 0] or candidates
            candidates = [s for s in candidates if stands_on(s.mounts, host)] or candidates

        def ratio_distance(style: AssetStyle) -> tuple[float, str]:
            want = sorted(size)
            have = sorted(style.size_ratio)
            distance = sum(abs(w / want[-1] - h / have[-1]) for w, h in zip(want, have))
            return distance, style.name

        return min(candidates, key=ratio_distance)


@functools.cache
def load_library() -> AssetLibrary:
    return AssetLibrary(Path(str(resources.files("bb_usd.asset_prims"))))
