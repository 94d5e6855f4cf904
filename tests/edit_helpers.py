"""A generated building shared by the edit tests, copied fresh for each test."""

import hashlib
import shutil
from pathlib import Path

from pxr import Usd

from bb_usd.options import BuildOptions
from bb_usd.pipeline import generate

OFFICE = "a modern glass office tower with metal window frames"


def generate_office(folder: Path) -> Path:
    generate(OFFICE, folder, seed=0, layout_source="procedural", options=BuildOptions(preview=False))
    return folder


def copy_building(source: Path, target: Path) -> Path:
    shutil.copytree(source, target)
    return target


def payload_writes(folder: Path) -> dict[str, int]:
    """Every geometry payload under `folder` -> its inode. A payload is written by renaming a new
    file over it, so a rewrite shows as a new inode even where the bytes come out the same."""
    return {str(p.relative_to(folder)): p.stat().st_ino for p in sorted((folder / "geometry").rglob("*.usdc"))}


def file_hashes(folder: Path) -> dict[str, str]:
    """Every file under `folder` -> its sha256, the edit history included."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def flattened(folder: Path) -> str:
    """The composed stage with payloads loaded, flattened: what a DCC would show."""
    return Usd.Stage.Open(str(folder / "building.usda")).Flatten().ExportToString()
