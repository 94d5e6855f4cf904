"""Val (run from the repository root): the scale a normalised layout without doors gets, against
its true scale, for the val buildings with their doors removed. Rows: the median window height
(WINDOW_HEIGHT_M, the rule shipped), window rows counted in unit coordinates (the rule before:
one storey for any building), window rows counted at the scale their own count implies (the
largest N at which N storeys' height reads N rows), and the doors left in (DOOR_HEIGHT_M, for
reference). Writes doorless.json beside this file: the ratio recovered/true, median, 10th and
90th percentiles, and the share within 15 %."""

import json
from pathlib import Path

import numpy as np

from bb_usd.dataset.build import load_split
from bb_usd.dataset.measure import storeys_from_windows
from bb_usd.layout import Box, BoxLayout
from bb_usd.rules import DOOR_HEIGHT_M, WINDOW_HEIGHT_M, storeys_height_m


def wall_height(boxes) -> float:
    walls = [b for b in boxes if b.category == "wall"] or boxes
    return max(b.max[2] for b in walls) - min(b.min[2] for b in walls)


def rows_at(windows, scale: float) -> int:
    return storeys_from_windows(
        [
            Box(category="window", center=tuple(v * scale for v in b.center), size=tuple(v * scale for v in b.size))
            for b in windows
        ]
    )


def self_consistent(windows, height: float) -> float:
    agree = [n for n in range(1, len(windows) + 1) if rows_at(windows, storeys_height_m(n) / height) == n]
    return storeys_height_m(max(agree, default=1)) / height


def summary(ratios) -> dict:
    ratios = np.asarray(ratios)
    p10, p90 = np.percentile(ratios, [10, 90])
    return {
        "median": round(float(np.median(ratios)), 3),
        "p10": round(float(p10), 3),
        "p90": round(float(p90), 3),
        "within_15_percent": round(float(np.mean(np.abs(np.log(ratios)) < np.log(1.15))), 3),
    }


rows = {
    "window height (shipped)": [],
    "window rows in unit coordinates (before)": [],
    "window rows at their own scale": [],
    "doors kept (door height)": [],
}
records = load_split(Path("data/blocks"), "val")
for record in records:
    metric = [b.to_box() for b in record.boxes]
    unit = BoxLayout.from_metric([b for b in metric if b.category != "door"])
    windows = [b for b in unit.boxes if b.category == "window"]
    height = wall_height(unit.boxes)
    rows["window height (shipped)"].append(WINDOW_HEIGHT_M / np.median([b.size[2] for b in windows]) / unit.scale_m)
    rows["window rows in unit coordinates (before)"].append(
        storeys_height_m(storeys_from_windows(windows)) / height / unit.scale_m
    )
    rows["window rows at their own scale"].append(self_consistent(windows, height) / unit.scale_m)
    with_doors = BoxLayout.from_metric(metric)
    doors = [b.size[2] for b in with_doors.boxes if b.category == "door"]
    rows["doors kept (door height)"].append(DOOR_HEIGHT_M / np.median(doors) / with_doors.scale_m)
out = {"buildings": len(records), **{name: summary(values) for name, values in rows.items()}}
Path(__file__).with_name("doorless.json").write_text(json.dumps(out, indent=1) + "\n")
print(json.dumps(out, indent=1))
