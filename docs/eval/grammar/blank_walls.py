"""Data (run from the repository root): how bare the grammar's own walls are. For each of the
first N buildings of a split (default val, 200): openings per 10 m2 of wall face, the share of
walls 3 m or longer that no opening overlaps (to 5 cm), and the share of buildings with such a
wall. `python docs/eval/grammar/blank_walls.py val 200` gave a blank-wall share of 0.386, 73 % of
buildings with one, and a median 0.23 openings per 10 m2 (a window box may be a strip of
several windows, so that rate undercounts the windows drawn)."""

import json
import sys
from pathlib import Path

import numpy as np

from bb_usd.layout import OPENINGS


def readings(boxes):
    walls = [b for b in boxes if b.category == "wall"]
    opens = [b for b in boxes if b.category in OPENINGS]
    area = 0.0
    blank = 0
    long_walls = 0
    hosted_total = 0
    for w in walls:
        lo, hi = w.min, w.max
        size = hi - lo
        length = max(size[0], size[1])
        height = size[2]
        area += length * height
        hosted = sum(bool(np.all(o.min < hi + 0.05) and np.all(o.max > lo - 0.05)) for o in opens)
        hosted_total += hosted
        if length >= 3.0:
            long_walls += 1
            blank += hosted == 0
    return {
        "per_10m2": 10 * len(opens) / area if area else 0.0,
        "blank": blank,
        "long_walls": long_walls,
        "openings": len(opens),
    }


def summarise(rows):
    return {
        "per_10m2_median": float(np.median([r["per_10m2"] for r in rows])),
        "per_10m2_mean": float(np.mean([r["per_10m2"] for r in rows])),
        "blank_wall_share": sum(r["blank"] for r in rows) / max(1, sum(r["long_walls"] for r in rows)),
        "layouts_with_blank_wall": float(np.mean([r["blank"] > 0 for r in rows])),
    }


if __name__ == "__main__":
    from bb_usd.dataset.build import load_split
    from bb_usd.layout import Box

    recs = load_split(Path("data/blocks"), sys.argv[1] if len(sys.argv) > 1 else "val")[
        : int(sys.argv[2]) if len(sys.argv) > 2 else 200
    ]
    rows = [readings([Box(category=b.category, center=b.center, size=b.size) for b in r.boxes]) for r in recs]
    print(json.dumps(summarise(rows), indent=1))
