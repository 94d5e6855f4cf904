"""What an asset file declares about how its parts follow a component's size: the rigid borders
of a fixed-border part (`Border`), the repeat of a tiled part (`TileSpec`) and the outline of a
curved opening part (`ProfileSpec`). All are stored in the asset's `bb` customData; PCG reads
them here and applies them (`pcg/stretch.py`, `pcg/tiles.py`, `pcg/profiles.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

from bb_usd.vectors import vec2, vec4


@dataclass(frozen=True)
class Border:
    """Rigid margins in metres per axis, low side then high side: ((x lo, x hi), (y..), (z..))."""

    margins: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] = ((0, 0), (0, 0), (0, 0))

    def flat(self) -> list[float]:
        return [float(v) for pair in self.margins for v in pair]

    @classmethod
    def from_flat(cls, values) -> "Border":
        v = [float(x) for x in values]
        return cls(((v[0], v[1]), (v[2], v[3]), (v[4], v[5])))


@dataclass(frozen=True)
class TileSpec:
    mode: str  # grid | posts | panels | steps
    axes: str = "xz"  # grid and panels: x, z or xz
    pitch: tuple[float, float] = (0.4, 1.0)  # metres per pane or between posts
    bar: tuple[float, float] = (0.03, 0.04)  # element width (in the face) and depth (y)
    margins: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # x lo, x hi, z lo, z hi
    y: float = 0.0  # the elements' centre on y
    outer: bool = False  # on the box's +y face instead (wall decor)
    rise: float = 0.18  # steps only
    clip: str = ""  # a sibling part whose outline bounds the tiles

    def to_custom_data(self) -> dict:
        return {
            "mode": self.mode,
            "axes": self.axes,
            "pitch": list(self.pitch),
            "bar": list(self.bar),
            "margins": list(self.margins),
            "y": self.y,
            "outer": self.outer,
            "rise": self.rise,
            "clip": self.clip,
        }

    @classmethod
    def from_custom_data(cls, data: dict) -> "TileSpec":
        return cls(
            mode=str(data["mode"]),
            axes=str(data["axes"]),
            pitch=vec2(data["pitch"]),
            bar=vec2(data["bar"]),
            margins=vec4(data["margins"]),
            y=float(data["y"]),
            outer=bool(data["outer"]),
            rise=float(data["rise"]),
            clip=str(data["clip"]),
        )


@dataclass(frozen=True)
class ProfileSpec:
    head: str  # arch | round
    piece: str  # frame | arch | glass | leaf | tympanum (pcg/profiles.py)
    bar: float  # the frame's width in the face
    sill: float  # the frame's depth at the bottom
    depth: float  # along y at the asset's natural depth

    def to_custom_data(self) -> dict:
        return {"head": self.head, "piece": self.piece, "bar": self.bar, "sill": self.sill, "depth": self.depth}

    @classmethod
    def from_custom_data(cls, data: dict) -> "ProfileSpec":
        return cls(
            head=str(data["head"]),
            piece=str(data["piece"]),
            bar=float(data["bar"]),
            sill=float(data["sill"]),
            depth=float(data["depth"]),
        )
