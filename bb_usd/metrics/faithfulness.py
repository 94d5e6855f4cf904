"""Text faithfulness: does a generated layout show what its prompt stated? (ARCHITECTURE §8)

For each (stated attributes, boxes in metres) pair, every stated attribute that can be read from
boxes alone is checked, with the readings of `bb_usd.dataset.measure`:

| attribute    | satisfied when                                                                    |
|--------------|-----------------------------------------------------------------------------------|
| storeys      | the storeys read from the window rows (`storeys_from_windows`; floor-slab levels  |
|              | when there are no windows) are within +-1 of the stated count (`storeys_exact`:   |
|              | equal, reported beside it)                                                        |
| roof         | any stated roof kind: the layout has at least one roof box (`roof_present`); the  |
|              | kind itself needs style labels or the encoder (below)                             |
| balconies    | presence matches: (stated > 0) == (balcony boxes > 0) (`balcony_presence`);       |
|              | `balconies_exact` compares counts                                                 |
| chimneys     | the chimney box count equals the stated count (`chimney_count`)                   |
| has_porch    | (pillar boxes > 0) == stated                                                      |
| has_stair    | (stair boxes > 0) == stated                                                       |

Function (building type), roof kind and footprint have no box-only reading. When a layout
encoder is given, its classification heads (trained on the training split's spec labels) judge
them: `function_by_encoder`, `roof_kind_by_encoder`, `footprint_by_encoder`. Those are a
learned classifier's opinion, bounded by its accuracy on real data, so the report also gives
the reference set's own numbers; wall material and region need style labels and are skipped.

Every check's share is over the prompts that state that attribute. `overall` is the share of
all (prompt, check) pairs satisfied over the box-measured checks (PRIMARY_CHECKS: storeys +-1,
roof present, balcony presence, chimney count, porch, stair; the `_exact` variants are extra),
`overall_encoder` the same over the encoder-judged checks, and `all_satisfied` the share of
prompts whose every box-measured check holds. The headline "storeys within +-1" target is
`storeys`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from bb_usd.dataset.measure import measured_storeys
from bb_usd.metrics.common import LayoutLike, as_metric_boxes
from bb_usd.prompt import PromptAttributes

STOREY_TOLERANCE = 1
BOX_CHECKS = (
    "storeys",
    "storeys_exact",
    "roof_present",
    "balcony_presence",
    "balconies_exact",
    "chimney_count",
    "has_porch",
    "has_stair",
)
ENCODER_CHECKS = ("function_by_encoder", "roof_kind_by_encoder", "footprint_by_encoder")
PRIMARY_CHECKS = ("storeys", "roof_present", "balcony_presence", "chimney_count", "has_porch", "has_stair")


def check_layout(
    stated: PromptAttributes, layout: LayoutLike, predicted: dict[str, object] | None = None
) -> dict[str, bool]:
    """check name -> satisfied, for the checks this prompt's stated attributes allow.

    `predicted` holds an encoder's head predictions for this layout ("function", "roof",
    "footprint"), when an encoder is used."""
    boxes = as_metric_boxes(layout)
    counts = Counter(b.category for b in boxes)
    out: dict[str, bool] = {}
    if stated.storeys is not None:
        n = measured_storeys(boxes)
        out["storeys"] = abs(n - stated.storeys) <= STOREY_TOLERANCE
        out["storeys_exact"] = n == stated.storeys
    if stated.roof is not None:
        out["roof_present"] = counts["roof"] > 0
    if stated.balconies is not None:
        out["balcony_presence"] = (counts["balcony"] > 0) == (stated.balconies > 0)
        out["balconies_exact"] = counts["balcony"] == stated.balconies
    if stated.chimneys is not None:
        out["chimney_count"] = counts["chimney"] == stated.chimneys
    if stated.has_porch is not None:
        out["has_porch"] = (counts["pillar"] > 0) == stated.has_porch
    if stated.has_stair is not None:
        out["has_stair"] = (counts["stair"] > 0) == stated.has_stair
    if predicted is not None:
        for attr, check in (
            ("function", "function_by_encoder"),
            ("roof", "roof_kind_by_encoder"),
            ("footprint", "footprint_by_encoder"),
        ):
            value = getattr(stated, attr)
            if value is not None and attr in predicted:
                out[check] = predicted[attr] == value
    return out


def faithfulness(pairs: Sequence[tuple[PromptAttributes, LayoutLike]], encoder=None) -> dict:
    """Shares of satisfied checks over (stated attributes, layout) pairs.

    Returns {"checks": {name: {"share", "prompts"}}, "overall", "overall_encoder",
    "all_satisfied", "prompts", "prompts_with_checks"}; a check no prompt states is absent.
    """
    pairs = list(pairs)
    predicted: list[dict | None] = [None] * len(pairs)
    if encoder is not None and pairs:
        heads = encoder.predict([layout for _, layout in pairs])
        predicted = [{k: heads[k][i] for k in ("function", "roof", "footprint")} for i in range(len(pairs))]
    tallies: dict[str, list[int]] = {}
    all_ok, with_checks = 0, 0
    for (stated, layout), pred in zip(pairs, predicted):
        result = check_layout(stated, layout, pred)
        for name, ok in result.items():
            tallies.setdefault(name, [0, 0])
            tallies[name][0] += int(ok)
            tallies[name][1] += 1
        scored = {k: v for k, v in result.items() if k in PRIMARY_CHECKS}
        if scored:
            with_checks += 1
            all_ok += int(all(scored.values()))
    order = [c for c in BOX_CHECKS + ENCODER_CHECKS if c in tallies]
    checks = {name: {"share": tallies[name][0] / tallies[name][1], "prompts": tallies[name][1]} for name in order}

    def pooled(names: Sequence[str]) -> float | None:
        total = sum(tallies[n][1] for n in names if n in tallies)
        return sum(tallies[n][0] for n in names if n in tallies) / total if total else None

    return {
        "checks": checks,
        "overall": pooled(PRIMARY_CHECKS),
        "overall_encoder": pooled(ENCODER_CHECKS),
        "all_satisfied": all_ok / with_checks if with_checks else None,
        "prompts": len(pairs),
        "prompts_with_checks": with_checks,
    }
