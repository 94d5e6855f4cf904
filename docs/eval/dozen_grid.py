"""The dozen grid: every building's preview.png of a `bb-usd city` folder side by side, four to a
row, each under the prompt its layout.json records. Run from the repository root:

    bb-usd city 12 --prompts docs/eval/dozen-own-words.txt --workers 1 --no-bake --out /tmp/dozen
    python docs/eval/dozen_grid.py /tmp/dozen docs/eval/dozen-own-words.png
"""

import json
import sys
from pathlib import Path

from PIL import Image, ImageDraw

COLUMNS, TILE, CAPTION = 4, 384, 28

city, out = Path(sys.argv[1]), Path(sys.argv[2])
folders = sorted(p for p in (city / "buildings").iterdir() if (p / "preview.png").exists())
rows = (len(folders) + COLUMNS - 1) // COLUMNS
grid = Image.new("RGB", (COLUMNS * TILE, rows * (TILE + CAPTION)), "white")
draw = ImageDraw.Draw(grid)
for n, folder in enumerate(folders):
    x, y = (n % COLUMNS) * TILE, (n // COLUMNS) * (TILE + CAPTION)
    grid.paste(Image.open(folder / "preview.png").convert("RGB").resize((TILE, TILE)), (x, y + CAPTION))
    prompt = json.loads((folder / "layout.json").read_text(encoding="utf-8"))["prompt"]
    draw.text((x + 4, y + 8), prompt[:60], fill="black")
grid.save(out)
print(out)
