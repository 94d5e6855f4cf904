"""The building spec: the grammar's high-level program for one building.

`sample_spec` (grammar.py) draws it, honouring a prompt's stated attributes; `generate_building`
turns it into boxes. Every attribute a description can state is here, so descriptions are
written from the spec and checked against the boxes.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from bb_usd.prompt import Footprint, Function, Region, RoofKind, WallMaterial

MAX_STOREYS = 12
MAX_BALCONIES = 12
MAX_CHIMNEYS = 6
MAX_UNITS = 3


class BuildingSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    function: Function
    region: Region  # the second style tier: region / era
    footprint: Footprint
    storeys: int = Field(ge=1, le=MAX_STOREYS)
    roof: RoofKind
    wall_material: WallMaterial
    balconies: int = Field(ge=0, le=MAX_BALCONIES)
    chimneys: int = Field(ge=0, le=MAX_CHIMNEYS)
    has_porch: bool  # pillars carrying a roof over the entrance
    has_stair: bool  # entrance steps up to a raised ground floor
    units: int = Field(default=1, ge=1, le=MAX_UNITS)  # houses in a townhouse row (rect only)
