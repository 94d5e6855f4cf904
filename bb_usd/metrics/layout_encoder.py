"""A layout encoder for layout-space FD / KID: a small permutation-invariant set encoder.

**Input.** A layout's slots in network space, `BoxLayout.to_array(n, padding="zero")`: per box
[l (3), s (3), c (14)] with l, s in [-1, 1] and c in {-1, +1}, plus the box's two corners
l -/+ s/2 (6 more numbers, so the network sees extents directly). Padding slots are masked
out; n is the largest box count in the batch, so no layout is ever truncated. A layout with no
boxes is encoded as its single `empty` padding slot, so it still gets a (distinct) feature.

**Network.** A per-slot MLP, two pre-norm self-attention blocks (width 64, 4 heads) with a
key-padding mask and no positional encoding, then masked mean- and max-pooling plus the log box
count, and a linear map to FEATURE_DIM = 128.
Nothing depends on slot order, so the feature is exactly invariant to permuting the boxes
(a test checks it).

**Training** (`train_layout_encoder`, on the *training split only*; the checkpoint records the
sorted ids it was trained on, so `check_disjoint` can prove a reference set was never seen):
* a SimCLR contrastive loss (NT-Xent, temperature 0.2) between two views of each building,
  each view one of the 8 D4 augmentations of ARCHITECTURE §2 (quarter turns about z x mirror in x,
  the same maps as `BoxLayout.augmented`) plus small jitter (centres sigma 0.01 of the
  building's extent, sizes x exp(N(0, 0.03))). The feature must tell buildings apart while
  ignoring what does not change a building;
* classification heads on the same feature predicting the grammar spec's labels: function,
  roof kind, footprint, storeys, porch, entrance stair, balcony count (0..4+), chimney count
  (0..3+). These make the feature carry what realism and faithfulness depend on. Records
  without a spec (imported layouts) only take part in the contrastive loss.

The feature used for FD / KID is the pooled 128-d vector *before* the contrastive projection
head, as usual for SimCLR features, standardised per dimension with the mean and std of the
training split's features (stored in the checkpoint), so FD / KID values have a stable scale.

The checkpoint is a torch file of plain tensors and JSON-like metadata (about 0.5 MB in fp32 at the default width 64).
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from bb_usd.errors import InputError
from bb_usd.layout import EMPTY_INDEX, SLOT_DIM
from bb_usd.metrics._threads import torch_threads
from bb_usd.metrics.common import LayoutLike, as_box_layout
from bb_usd.prompt import FOOTPRINTS, FUNCTIONS, ROOF_KINDS

FORMAT = "bb-usd-layout-encoder"
VERSION = 1
FEATURE_DIM = 128
INPUT_DIM = SLOT_DIM + 6
MAX_STOREYS = 12
BALCONY_BINS = 5  # 0, 1, 2, 3, 4+
CHIMNEY_BINS = 4  # 0, 1, 2, 3+
TEMPERATURE = 0.2
CENTRE_JITTER = 0.02  # network space ([-1, 1]), i.e. 0.01 of the building's largest extent
SIZE_LOG_JITTER = 0.03
DEFAULT_STEPS = 600
FEATURE_THREADS = 1  # small ops: one intra-op thread (see train_layout_encoder)

# head name -> number of classes
HEADS: dict[str, int] = {
    "function": len(FUNCTIONS),
    "roof": len(ROOF_KINDS),
    "footprint": len(FOOTPRINTS),
    "storeys": MAX_STOREYS,
    "has_porch": 2,
    "has_stair": 2,
    "balconies": BALCONY_BINS,
    "chimneys": CHIMNEY_BINS,
}
HEAD_LABELS: dict[str, tuple] = {
    "function": FUNCTIONS,
    "roof": ROOF_KINDS,
    "footprint": FOOTPRINTS,
    "storeys": tuple(range(1, MAX_STOREYS + 1)),
    "has_porch": (False, True),
    "has_stair": (False, True),
    "balconies": (0, 1, 2, 3, "4+"),
    "chimneys": (0, 1, 2, "3+"),
}


# --- Network ------------------------------------------------------------------------------------


class _Block(nn.Module):
    def __init__(self, width: int, heads: int):
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(width)
        self.qkv = nn.Linear(width, 3 * width)
        self.out = nn.Linear(width, width)
        self.norm2 = nn.LayerNorm(width)
        self.mlp = nn.Sequential(nn.Linear(width, 2 * width), nn.GELU(), nn.Linear(2 * width, width))

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        b, n, w = x.shape
        q, k, v = self.qkv(self.norm1(x)).view(b, n, 3, self.heads, w // self.heads).permute(2, 0, 3, 1, 4)
        attn = F.scaled_dot_product_attention(q, k, v, attn_mask=mask[:, None, None, :])
        x = x + self.out(attn.transpose(1, 2).reshape(b, n, w))
        return x + self.mlp(self.norm2(x))


class SetEncoder(nn.Module):
    """Slots (b, n, 20) + mask (b, n) -> feature (b, FEATURE_DIM); invariant to slot order."""

    # Registered buffers, which nn.Module's attribute lookup would type as Tensor | Module.
    feature_mean: torch.Tensor
    feature_std: torch.Tensor

    def __init__(self, width: int = 64, layers: int = 2, heads: int = 4, feature_dim: int = FEATURE_DIM):
        super().__init__()
        self.embed = nn.Sequential(nn.Linear(INPUT_DIM, width), nn.GELU(), nn.Linear(width, width))
        self.blocks = nn.ModuleList([_Block(width, heads) for _ in range(layers)])
        self.norm = nn.LayerNorm(width)
        self.feature = nn.Linear(2 * width + 1, feature_dim)
        self.projection = nn.Sequential(nn.GELU(), nn.Linear(feature_dim, feature_dim))
        self.heads = nn.ModuleDict({name: nn.Linear(feature_dim, k) for name, k in HEADS.items()})
        # Per-dimension mean and std of the training split's features, set after training:
        # `layout_features` returns standardised features, so FD / KID have a stable scale.
        self.register_buffer("feature_mean", torch.zeros(feature_dim))
        self.register_buffer("feature_std", torch.ones(feature_dim))

    def forward(self, slots: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        corners = torch.cat([slots[..., 0:3] - slots[..., 3:6] / 2, slots[..., 0:3] + slots[..., 3:6] / 2], -1)
        x = self.embed(torch.cat([slots, corners], -1))
        for block in self.blocks:
            x = block(x, mask)
        x = self.norm(x)
        m = mask[..., None].to(x.dtype)
        mean = (x * m).sum(1) / m.sum(1).clamp_min(1.0)
        big = torch.finfo(x.dtype).max
        peak = x.masked_fill(~mask[..., None], -big).amax(1)
        # Mean and max pooling alone cannot count; the box count goes in explicitly.
        count = torch.log1p(m.sum(1)) / math.log1p(64.0)
        return self.feature(torch.cat([mean, peak, count], -1))


# --- Slots ---------------------------------------------------------------------------------------


def layouts_to_slots(layouts: Sequence[LayoutLike]) -> tuple[np.ndarray, np.ndarray]:
    """(slots (b, n, 20) float32, mask (b, n) bool) with zero padding, n = max box count (>= 1).

    An empty layout keeps its first (padding) slot unmasked: it is encoded as one `empty` token.
    """
    units = [as_box_layout(layout) for layout in layouts]
    n = max([len(u.boxes) for u in units] + [1])
    slots = (
        np.stack([u.to_array(n, padding="zero") for u in units])
        if units
        else np.zeros((0, n, SLOT_DIM), dtype=np.float32)
    )
    mask = slots[..., 6 + EMPTY_INDEX] < 0
    mask[~mask.any(axis=1), 0] = True
    return slots.astype(np.float32), mask


def d4_augment(slots: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Apply D4 variant k (per layout, 0..7) in network space, the map of BoxLayout.augmented:
    k % 4 quarter turns (x, y) -> (-y, x) with the x/y sizes swapped, then x -> -x when k >= 4."""
    x, y, z = slots[..., 0], slots[..., 1], slots[..., 2]
    sx, sy, sz = slots[..., 3], slots[..., 4], slots[..., 5]
    turns = (k % 4).view(-1, 1)
    for t in range(1, 4):
        rot = turns >= t
        x, y = torch.where(rot, -y, x), torch.where(rot, x, y)
        sx, sy = torch.where(rot, sy, sx), torch.where(rot, sx, sy)
    x = torch.where((k >= 4).view(-1, 1), -x, x)
    return torch.cat([torch.stack([x, y, z, sx, sy, sz], -1), slots[..., 6:]], -1)


def _jitter(slots: torch.Tensor, mask: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    out = slots.clone()
    m = mask[..., None].to(slots.dtype)
    noise = torch.randn(slots.shape[:-1] + (3,), generator=gen) * CENTRE_JITTER
    out[..., 0:3] = out[..., 0:3] + noise * m
    unit_size = (out[..., 3:6] + 1) / 2
    scale = torch.exp(torch.randn(slots.shape[:-1] + (3,), generator=gen) * SIZE_LOG_JITTER)
    unit_size = torch.where(m > 0, unit_size * scale, unit_size)
    out[..., 3:6] = unit_size * 2 - 1
    return out


# --- Labels --------------------------------------------------------------------------------------


def _labels(records: Sequence) -> dict[str, np.ndarray]:
    """Per head, the class index of each record (-1 where the record has no spec)."""
    out = {name: np.full(len(records), -1, dtype=np.int64) for name in HEADS}
    for i, record in enumerate(records):
        spec = getattr(record, "spec", None)
        if spec is None:
            continue
        out["function"][i] = FUNCTIONS.index(spec.function)
        out["roof"][i] = ROOF_KINDS.index(spec.roof)
        out["footprint"][i] = FOOTPRINTS.index(spec.footprint)
        out["storeys"][i] = min(spec.storeys, MAX_STOREYS) - 1
        out["has_porch"][i] = int(spec.has_porch)
        out["has_stair"][i] = int(spec.has_stair)
        out["balconies"][i] = min(spec.balconies, BALCONY_BINS - 1)
        out["chimneys"][i] = min(spec.chimneys, CHIMNEY_BINS - 1)
    return out


def _nt_xent(z1: torch.Tensor, z2: torch.Tensor, temperature: float = TEMPERATURE) -> torch.Tensor:
    z = F.normalize(torch.cat([z1, z2]), dim=1)
    sim = z @ z.T / temperature
    n = len(z1)
    sim = sim.masked_fill(torch.eye(2 * n, dtype=torch.bool), float("-inf"))
    target = torch.cat([torch.arange(n, 2 * n), torch.arange(0, n)])
    return F.cross_entropy(sim, target)


# --- The encoder object, training, checkpoints ---------------------------------------------------


@dataclass
class LayoutEncoder:
    """A trained SetEncoder with its config and provenance (`info`)."""

    network: SetEncoder
    config: dict
    info: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        sha = self.info.get("sha256", "")
        return f"layout-encoder:{sha[:12]}" if sha else "layout-encoder"

    def features(self, layouts: Sequence[LayoutLike], batch_size: int = 256) -> np.ndarray:
        return layout_features(self, layouts, batch_size)

    def predict(self, layouts: Sequence[LayoutLike], batch_size: int = 256) -> dict[str, list]:
        """The heads' predicted labels (HEAD_LABELS values) for each layout."""
        out: dict[str, list] = {name: [] for name in HEADS}
        for feats in _feature_batches(self, layouts, batch_size):
            with torch.no_grad():
                for name, head in self.network.heads.items():
                    index = head(feats).argmax(1).tolist()
                    out[name] += [HEAD_LABELS[name][i] for i in index]
        return out


def _feature_batches(encoder: LayoutEncoder, layouts: Sequence[LayoutLike], batch_size: int):
    net = encoder.network.eval()
    layouts = list(layouts)
    for start in range(0, len(layouts), batch_size):
        slots, mask = layouts_to_slots(layouts[start : start + batch_size])
        with torch.no_grad(), torch_threads(FEATURE_THREADS):
            feats = net(torch.from_numpy(slots), torch.from_numpy(mask))
        yield feats


def layout_features(encoder: LayoutEncoder, layouts: Sequence[LayoutLike], batch_size: int = 256) -> np.ndarray:
    """(n, FEATURE_DIM) float64 features, standardised per dimension with the training split's
    feature mean and std; layouts are BoxLayouts or boxes in metres."""
    net = encoder.network
    chunks = [
        ((f - net.feature_mean) / net.feature_std).double().numpy()
        for f in _feature_batches(encoder, layouts, batch_size)
    ]
    return np.concatenate(chunks) if chunks else np.zeros((0, encoder.config["feature_dim"]))


def train_layout_encoder(
    train_records: Sequence,
    out_path: str | Path,
    steps: int = DEFAULT_STEPS,
    seed: int = 0,
    *,
    batch_size: int = 64,
    lr: float = 2e-3,
    head_weight: float = 1.0,
    width: int = 64,
    layers: int = 2,
    heads: int = 4,
    threads: int | None = 1,
    progress: Callable[[int, float], None] | None = None,
) -> Path:
    """Train on the *training split's* records (BuildingRecord: .boxes in metres, .spec, .id)
    and write the checkpoint to out_path. Returns out_path.

    CPU, deterministic for a seed (up to thread scheduling). The defaults (width 64, 2 blocks,
    batch 64 buildings x 2 views, DEFAULT_STEPS steps) take a few minutes on 2 cores.

    `threads` (default 1) is torch's intra-op thread count during training: the network's ops
    are small, and on a shared 2-core machine one thread ran a step in 0.45 s where two took
    3.5 s (threads waiting on each other). None keeps torch's setting.
    """
    with torch_threads(threads):
        return _train(train_records, out_path, steps, seed, batch_size, lr, head_weight, width, layers, heads, progress)


def _train(train_records, out_path, steps, seed, batch_size, lr, head_weight, width, layers, heads, progress) -> Path:
    records = list(train_records)
    if len(records) < 2:
        raise InputError(f"layout encoder: need at least 2 training layouts, got {len(records)}")
    if steps < 1:
        raise InputError(f"layout encoder: steps must be at least 1, got {steps}")
    out_path = Path(out_path)
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    start_time = time.perf_counter()

    slots_np, mask_np = layouts_to_slots(
        [[b.to_box() if hasattr(b, "to_box") else b for b in r.boxes] for r in records]
    )
    slots_all, mask_all = torch.from_numpy(slots_np), torch.from_numpy(mask_np)
    labels = {k: torch.from_numpy(v) for k, v in _labels(records).items()}
    config = {"width": width, "layers": layers, "heads": heads, "feature_dim": FEATURE_DIM}
    net = SetEncoder(width, layers, heads, FEATURE_DIM)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    warmup = max(1, min(100, steps // 10))
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * min(s, steps) / steps))
    )
    batch = min(batch_size, len(records))
    net.train()
    last = {}
    for step in range(steps):
        idx = torch.from_numpy(rng.choice(len(records), batch, replace=False))
        s, m = slots_all[idx], mask_all[idx]
        views = []
        for _ in range(2):
            k = torch.randint(0, 8, (batch,), generator=gen)
            views.append(_jitter(d4_augment(s, k), m, gen))
        f1, f2 = net(views[0], m), net(views[1], m)
        loss_con = _nt_xent(net.projection(f1), net.projection(f2))
        loss_head = torch.zeros(())
        for name, head in net.heads.items():
            y = labels[name][idx]
            if (y >= 0).any():
                loss_head = loss_head + 0.5 * (
                    F.cross_entropy(head(f1), y, ignore_index=-1) + F.cross_entropy(head(f2), y, ignore_index=-1)
                )
        loss = loss_con + head_weight * loss_head / len(HEADS)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        last = {
            "loss": round(loss.item(), 4),
            "contrastive": round(loss_con.item(), 4),
            "heads": round(loss_head.item() / len(HEADS), 4),
        }
        if progress is not None:
            progress(step, last["loss"])

    ids = sorted(str(getattr(r, "id", "")) for r in records)
    info = {
        "trained_on": "train split",
        "records": len(records),
        "train_ids": ids,
        "train_ids_sha256": hashlib.sha256("\n".join(ids).encode()).hexdigest(),
        "steps": steps,
        "seed": seed,
        "batch_size": batch,
        "lr": lr,
        "head_weight": head_weight,
        "wall_s": round(time.perf_counter() - start_time, 2),
        "final_losses": last,
        "objective": "NT-Xent between D4+jitter views + spec-label heads",
    }
    net.eval()
    with torch.no_grad():
        raw = torch.cat([net(slots_all[i : i + 256], mask_all[i : i + 256]) for i in range(0, len(records), 256)])
        net.feature_mean.copy_(raw.mean(0))
        net.feature_std.copy_(raw.std(0).clamp_min(1e-6))
    state = {k: v.detach().clone().contiguous() for k, v in net.state_dict().items()}
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(out_path.name + ".partial")
    torch.save({"format": FORMAT, "version": VERSION, "config": config, "info": info, "state_dict": state}, tmp)
    tmp.replace(out_path)
    return out_path


def load_layout_encoder(path: str | Path) -> LayoutEncoder:
    """Load a checkpoint written by train_layout_encoder; one-line InputError naming the file
    when it is missing, corrupted or not a layout-encoder checkpoint."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: layout encoder checkpoint not found")
    data_bytes = path.read_bytes()
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - truncated, not a torch file, ...
        raise InputError(f"{path}: not a readable layout encoder checkpoint (corrupted or wrong file)") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"{path}: not a layout encoder checkpoint (format is not {FORMAT!r})")
    if data.get("version") != VERSION:
        raise InputError(f"{path}: layout encoder checkpoint version {data.get('version')!r}, expected {VERSION}")
    config = data.get("config") or {}
    try:
        net = SetEncoder(int(config["width"]), int(config["layers"]), int(config["heads"]), int(config["feature_dim"]))
        net.load_state_dict(data["state_dict"], strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        first = " ".join(str(exc).split())[:160]
        raise InputError(f"{path}: layout encoder checkpoint does not match the network: {first}") from None
    net.eval()
    info = dict(data.get("info") or {})
    info["path"] = str(path)
    info["sha256"] = hashlib.sha256(data_bytes).hexdigest()
    return LayoutEncoder(network=net, config=dict(config), info=info)


def check_disjoint(encoder: LayoutEncoder, records: Sequence, what: str = "reference set") -> None:
    """Raise InputError if any record id was in the encoder's training set (e.g. test ids)."""
    seen = set(encoder.info.get("train_ids") or [])
    overlap = sorted({str(getattr(r, "id", "")) for r in records} & seen)
    if overlap:
        raise InputError(
            f"layout encoder {encoder.info.get('path', '')}: was trained on "
            f"{len(overlap)} buildings of the {what} (e.g. {overlap[0]}); "
            "train it on the training split only"
        )
