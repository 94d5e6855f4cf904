"""The behaviour record a refactor must keep: the sha256 of every file that `generate` writes
for two prompts, seed 0, from the procedural layout source (the model's float kernels differ
between CPUs, the grammar's arithmetic does not).

    python -P tests/golden.py      # rewrite tests/data/golden_buildings.json (only on purpose)
"""

import hashlib
import json
import sys
import tempfile
from pathlib import Path

GOLDEN = Path(__file__).parent / "data" / "golden_buildings.json"
PROMPTS = {
    "townhouse": "a three-storey red brick townhouse with a gable roof and two balconies",
    "cottage": "a small stucco cottage with a clay tile roof and a chimney",
}


def building_hashes(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def generate_building(name: str, parent: Path) -> Path:
    from bb_usd.pipeline import generate

    out = parent / name  # the folder name is the asset name in assetInfo
    generate(PROMPTS[name], out, seed=0, layout_source="procedural")
    return out


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        record = {name: building_hashes(generate_building(name, Path(tmp))) for name in PROMPTS}
    GOLDEN.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{GOLDEN}: {sum(len(files) for files in record.values())} files", file=sys.stderr)
