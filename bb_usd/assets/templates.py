"""Per-category templates: what a planner or an edit may choose for a component.

A template lists, for one category, its attribute keys (`style` and `material`, the two variant
sets every component prim carries), each key's allowed values with a plain-words description,
the defaults, and the sub-components each style is built from. The default style of a component
is the one whose natural size ratio fits its box (AssetLibrary.retrieve, what layout.usda
selects before any planner); the default material is that style's own. Everything comes from the asset
library (asset_prims/): adding an asset file adds a style here, and so to every planner, the
LLM's JSON Schema and the edit validator, with no code change.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from bb_usd.assets.library import AssetLibrary, load_library, stands_on
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES

ATTRIBUTE_KEYS = ("style", "material")


@dataclass(frozen=True)
class Value:
    name: str
    description: str
    tags: tuple[str, ...] = ()

    @property
    def text(self) -> str:
        """What a planner reads: the description, then the style tags (e.g. 'victorian')."""
        return self.description + (f" ({', '.join(t.replace('_', ' ') for t in self.tags)})" if self.tags else "")


@dataclass(frozen=True)
class Template:
    category: str
    styles: tuple[Value, ...]
    materials: tuple[Value, ...]
    style_materials: dict[str, tuple[str, ...]]  # style -> the materials it may take
    style_default_material: dict[str, str]
    subcomponents: dict[str, tuple[str, ...]]  # style -> its sub-component prims
    style_mounts: dict[str, tuple[str, ...]]  # style -> the categories it stands on (empty: any)
    # Styles chosen only when named (a bay changes the facade): never a nearest-description pick.
    by_name_only: frozenset[str] = frozenset()

    @property
    def style_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.styles)

    @property
    def material_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.materials)

    def styles_on(self, host: str | None, host_style: str | None = None) -> tuple[Value, ...]:
        """The styles that stand on a box of category `host` (a component's attachment target;
        None: attached to nothing) styled `host_style` (None: not styled yet): those mounting on
        it or on anything, or every style where none does."""
        fitting = tuple(v for v in self.styles if stands_on(self.style_mounts[v.name], host, host_style))
        return fitting or self.styles

    def check_stands_on(self, style: str, host: str | None, host_style: str | None, where: str) -> None:
        """A one-line InputError, naming `where` and the styles that do, unless `style` (one of
        this category's) stands on its host."""
        fitting = tuple(v.name for v in self.styles_on(host, host_style))
        if style not in fitting:
            on_category = style in (v.name for v in self.styles_on(host))  # then only the host's style is wrong
            on = f"a {host_style + ' ' if on_category and host_style else ''}{host}" if host else "nothing"
            raise InputError(f"{where}: {style!r} does not stand on {on} (styles that do: {', '.join(fitting)})")

    def allowed(self, key: str) -> tuple[str, ...]:
        if key == "style":
            return self.style_names
        if key == "material":
            return self.material_names
        raise InputError(f"{key!r} is not a {self.category} attribute (attributes: {', '.join(ATTRIBUTE_KEYS)})")

    def check(self, key: str, value: str, where: str) -> None:
        """A one-line InputError, naming `where` and the allowed values, unless value is allowed."""
        allowed = self.allowed(key)
        if value not in allowed:
            raise InputError(f"{where}: {value!r} is not a {self.category} {key} (allowed: {', '.join(allowed)})")


def build_template(library: AssetLibrary, category: str) -> Template:
    styles = library.styles(category)
    if not styles:
        raise InputError(f"asset library: no {category} styles in {library.folder}")
    return Template(
        category=category,
        styles=tuple(Value(s.name, s.description, s.tags) for s in styles),
        materials=tuple(Value(m, library.looks[m].description) for m in library.materials(category)),
        style_materials={s.name: s.materials for s in styles},
        style_default_material={s.name: s.default_material for s in styles},
        subcomponents={s.name: s.subcomponents for s in styles},
        style_mounts={s.name: s.mounts for s in styles},
        by_name_only=frozenset(s.name for s in styles if s.projection_m > 0),
    )


@functools.cache
def templates() -> dict[str, Template]:
    """The template of every category, from the installed asset library."""
    library = load_library()
    return {category: build_template(library, category) for category in CATEGORIES}
