"""Differentiable layout energies on x̂0, in metres, and the guidance that descends them while
sampling (in the spirit of PhyScene's physical guidance, CVPR 2024).

Each energy is a sum over boxes of a squared violation in metres, so every term reads the same
way: 1.0 is one box a metre out of place. A slot's role (wall, opening, empty...) is its class
argmax, held fixed while the box channels move; the gradient flows through centres and sizes.

- **attachment**: each door or window, to the nearest wall: how far its centre lies outside
  that wall's slab along the wall's normal, and outside the wall's face along its length and
  height.
- **support**: each box's bottom, to the ground (the layout's lowest bottom) or to the vertical
  span of a box it touches in plan; a box hanging in the air measures its drop to the nearest
  such level. Every grammar box satisfies this (each stands on the ground, sits on top of what
  it touches, or hangs within the height of what it touches).
- **overlap**: each pair of non-wall boxes whose categories never overlap in the grammar's data
  (ALLOWED_OVERLAPS lists those that do: a chimney through its roof, a downpipe through its eaves):
  the depth of their interpenetration along its shallowest axis.

All three are zero, to within TOLERANCE_M, on grammar layouts; the tests check that on the
shipped test split and that a step along their gradient lowers them.

Distances need a metric scale, and a sampled layout has none until the rules recover it.
`metres_per_unit` estimates it from the doors, as the rules' door rule does: the median door is
DOOR_HEIGHT_M tall, else the building's largest extent is FALLBACK_EXTENT_M. DOOR_HEIGHT_M stays
the 2.1 m the guidance's weights and TOLERANCE_M were tuned with on val, though the rules now
take the grammar's median door (2.23 m) for the metres a layout is built in: the guidance only
needs a consistent unit, 6 % off in either direction.

`EnergyGuidance` is what the samplers call: over the last `span` of the schedule it moves x̂0 a
fraction of the way down each energy's gradient (a Gauss-Newton step on the squared violations,
so `weight` 1 would remove a lone violation in one step), `iterations` times per sampling step.
Known (inpainted) slots never move.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from bb_usd.layout import CATEGORIES, EMPTY_INDEX

WALL = CATEGORIES.index("wall")
DOOR = CATEGORIES.index("door")
OPENING_CLASSES = (DOOR, CATEGORIES.index("window"))
DOOR_HEIGHT_M = 2.1
FALLBACK_EXTENT_M = 12.0
TOLERANCE_M = 0.02
# Category pairs (besides walls, which openings live in) that interpenetrate by more than
# TOLERANCE_M somewhere in the grammar's training buildings.
ALLOWED_OVERLAPS: frozenset[frozenset[str]] = frozenset(
    frozenset(p)
    for p in (
        ("accessory", "roof"),
        ("chimney", "roof"),
        ("pipe", "roof"),
        ("roof", "roof"),
        ("floor", "pipe"),
        ("window", "window"),
    )
)
ENERGY_NAMES = ("attachment", "support", "overlap")


def _allowed_matrix() -> torch.Tensor:
    n = len(CATEGORIES) + 1
    allowed = torch.zeros(n, n, dtype=torch.bool)
    for pair in ALLOWED_OVERLAPS:
        a, b = (CATEGORIES.index(c) for c in (tuple(pair) * 2)[:2])
        allowed[a, b] = allowed[b, a] = True
    allowed[WALL, :] = allowed[:, WALL] = True
    allowed[EMPTY_INDEX, :] = allowed[:, EMPTY_INDEX] = True
    return allowed


_ALLOWED = _allowed_matrix()


def metres_per_unit(slots: torch.Tensor) -> torch.Tensor:
    """(B,) metres per unit-cube length of network-space slots (B, N, 20), held constant."""
    with torch.no_grad():
        classes = slots[..., 6:].argmax(-1)
        heights = (slots[..., 5] + 1) / 2
        scale = torch.full(classes.shape[:1], FALLBACK_EXTENT_M, device=slots.device)
        for b in range(classes.shape[0]):
            doors = heights[b][classes[b] == DOOR]
            if len(doors):
                scale[b] = DOOR_HEIGHT_M / doors.median().clamp(min=1e-3)
    return scale


def _hinge(x: torch.Tensor) -> torch.Tensor:
    return (x - TOLERANCE_M).clamp(min=0)


def layout_energies(centre: torch.Tensor, size: torch.Tensor, classes: torch.Tensor) -> dict[str, torch.Tensor]:
    """The three energies (B,) of boxes in metres: centres and sizes (B, N, 3), classes (B, N)."""
    size = size.clamp(min=0)
    lo, hi = centre - size / 2, centre + size / 2
    real = classes != EMPTY_INDEX
    wall = classes == WALL
    opening = (classes[..., None] == torch.tensor(OPENING_CLASSES, device=classes.device)).any(-1)
    big = torch.finfo(centre.dtype).max / 4

    # attachment: opening i against wall j; the normal is the wall's thinner horizontal axis.
    normal_is_y = (size[..., 1] < size[..., 0])[:, None, :]  # (B, 1, N) per wall
    offset = (centre[:, :, None, :] - centre[:, None, :, :]).abs()  # (B, I, J, 3)
    half = size[:, None, :, :] / 2
    outside = _hinge(offset - half)  # per axis, beyond the wall
    normal = torch.where(normal_is_y, outside[..., 1], outside[..., 0])
    along = torch.where(normal_is_y, outside[..., 0], outside[..., 1])
    attach_d2 = normal**2 + along**2 + outside[..., 2] ** 2
    attach_d2 = attach_d2.masked_fill(~wall[:, None, :], big)
    nearest = attach_d2.min(-1).values
    attachment = torch.where(opening & wall.any(-1, keepdim=True), nearest, torch.zeros_like(nearest)).sum(-1)

    # support: bottom to the ground, or into the height of a box touching it in plan.
    bottom = lo[..., 2]
    ground = bottom.masked_fill(~real, big).min(-1, keepdim=True).values
    plan_gap = (
        torch.maximum(lo[:, :, None, :2], lo[:, None, :, :2]) - torch.minimum(hi[:, :, None, :2], hi[:, None, :, :2])
    ).clamp(min=0)  # (B, I, J, 2)
    drop = (lo[:, None, :, 2] - bottom[:, :, None]).clamp(min=0) + (bottom[:, :, None] - hi[:, None, :, 2]).clamp(min=0)
    via = (_hinge(plan_gap) ** 2).sum(-1) + _hinge(drop) ** 2
    eye = torch.eye(classes.shape[1], dtype=torch.bool, device=classes.device)[None]
    via = via.masked_fill(~real[:, None, :] | eye, big)
    to_ground = _hinge((bottom - ground).abs()) ** 2
    support = torch.where(real, torch.minimum(to_ground, via.min(-1).values), torch.zeros_like(to_ground)).sum(-1)

    # overlap: interpenetration of pairs whose categories never overlap in the data.
    depth = (torch.minimum(hi[:, :, None], hi[:, None]) - torch.maximum(lo[:, :, None], lo[:, None])).clamp(min=0)
    penetration = _hinge(depth.min(-1).values)
    banned = ~_ALLOWED.to(classes.device)[classes[:, :, None], classes[:, None, :]] & ~eye
    overlap = (penetration**2 * banned).sum((1, 2)) / 2
    return {"attachment": attachment, "support": support, "overlap": overlap}


def slot_energies(slots: torch.Tensor, scale: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """The energies (B,) of network-space slots (B, N, 20), in metres at `scale` (B,)."""
    scale = metres_per_unit(slots) if scale is None else scale
    metres = (slots[..., :6] + 1) / 2 * scale[:, None, None]
    return layout_energies(metres[..., :3], metres[..., 3:6], slots[..., 6:].argmax(-1))


@dataclass(frozen=True)
class EnergyGuidance:
    """Descend the energies on x̂0 over the last `span` of the schedule (a fraction of T)."""

    weights: dict[str, float] = field(default_factory=lambda: {"attachment": 0.5, "support": 0.3, "overlap": 0.3})
    span: float = 0.3
    iterations: int = 2

    def active(self, step: int, total_steps: int) -> bool:
        return step < self.span * total_steps

    def correct(self, x0: torch.Tensor, known: torch.Tensor | None = None) -> torch.Tensor:
        """x̂0 moved down the weighted energies' gradient; known slots (B, N) stay put."""
        scale = metres_per_unit(x0)
        classes = x0[..., 6:].argmax(-1)
        boxes = x0[..., :6].detach()
        for _ in range(self.iterations):
            metres = ((boxes + 1) / 2 * scale[:, None, None]).requires_grad_(True)
            with torch.enable_grad():
                energies = layout_energies(metres[..., :3], metres[..., 3:6], classes)
                total = sum(self.weights.get(name, 0.0) * energies[name].sum() for name in ENERGY_NAMES)
                assert isinstance(total, torch.Tensor)  # a sum of tensors: ENERGY_NAMES is not empty
                (grad,) = torch.autograd.grad(total, metres) if total.requires_grad else (torch.zeros_like(metres),)
            # Half the gradient of a squared violation is the violation itself: a weight-w step
            # removes the fraction w of a lone violation.
            boxes = ((metres.detach() - grad / 2) / scale[:, None, None] * 2 - 1).clamp(-1, 1)
        if known is not None:
            boxes = torch.where(known[..., None], x0[..., :6], boxes)
        return torch.cat([boxes, x0[..., 6:]], dim=-1)
