"""The layout model: equivariance, losses, samplers, inpainting, checkpoints, training runs."""

from pathlib import Path

import numpy as np
import pytest
import torch

import bb_usd  # noqa: F401
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, EMPTY_INDEX, Box, BoxLayout
from bb_usd.model.checkpoint import load_checkpoint, save_checkpoint
from bb_usd.model.diffusion import GaussianDiffusion, Inpaint, box_iou, iou_pair_mask
from bb_usd.model.transformer import LayoutDenoiser

from model_helpers import randomised, text_condition

WALL, WINDOW, ROOF, CHIMNEY, BALCONY, RAILING = (
    CATEGORIES.index(c) for c in ("wall", "window", "roof", "chimney", "balcony", "railing")
)


def _slots(batch: int = 2, n: int = 16, seed: int = 0) -> torch.Tensor:
    return torch.randn(batch, n, 20, generator=torch.Generator().manual_seed(seed)).clamp(-1, 1)


def test_untrained_denoiser_predicts_zero():
    net = LayoutDenoiser(width=32, depth=2, heads=4)
    cond = text_condition(2)
    out = net(_slots(), torch.tensor([10, 500]), cond.tokens, cond.mask)
    assert torch.count_nonzero(out) == 0


def test_permuting_slots_permutes_the_output():
    net = randomised(LayoutDenoiser(width=32, depth=2, heads=4))
    x, cond, t = _slots(), text_condition(2), torch.tensor([3, 700])
    perm = torch.randperm(x.shape[1], generator=torch.Generator().manual_seed(1))
    out = net(x, t, cond.tokens, cond.mask)
    out_perm = net(x[:, perm], t, cond.tokens, cond.mask)
    assert out.abs().max() > 1e-3
    assert torch.allclose(out[:, perm], out_perm, atol=1e-5)


def test_dropped_text_uses_the_null_condition():
    net = randomised(LayoutDenoiser(width=32, depth=2, heads=4))
    x, t = _slots(), torch.tensor([3, 700])
    a, b = text_condition(2, seed=1), text_condition(2, seed=2)
    drop = torch.tensor([True, True])
    assert torch.allclose(net(x, t, a.tokens, a.mask, drop), net(x, t, b.tokens, b.mask, drop))
    assert not torch.allclose(net(x, t, a.tokens, a.mask), net(x, t, b.tokens, b.mask))


def test_iou_pair_mask_excludes_wall_vs_other_the_diagonal_and_empty():
    classes = torch.tensor([[WALL, WALL, WINDOW, ROOF, EMPTY_INDEX]])
    mask = iou_pair_mask(classes)[0]
    assert mask[0, 1] and mask[1, 0]  # wall-wall counts
    assert not mask[0, 2] and not mask[2, 0]  # a window in its wall does not
    assert mask[2, 3]  # window-roof counts
    assert not mask.diagonal().any()
    assert not mask[4].any() and not mask[:, 4].any()  # padding never counts


def test_box_iou():
    a = torch.tensor([[[0.5, 0.5, 0.5, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]]])
    b = torch.tensor([[[1.0, 0.5, 0.5, 1.0, 1.0, 1.0]]])
    iou = box_iou(a, b)[0, :, 0]
    assert iou[0] == pytest.approx(0.5 / 1.5) and iou[1] == 0


def _iou_loss(first: int, second: int, *, apart_in_truth: bool) -> float:
    """The IoU loss when the network's x̂0 puts two boxes of these classes on top of each other,
    while the ground truth has them apart or, likewise, on top of each other."""
    diffusion = GaussianDiffusion(prediction="eps")

    def slots(shift: float) -> torch.Tensor:
        x = -torch.ones(1, 2, 20)
        x[0, :, 0:3] = 0.0
        x[0, :, 3:6] = -0.5  # a quarter of the unit cube a side
        x[0, 1, 0] = shift
        x[0, 0, 6 + first] = 1
        x[0, 1, 6 + second] = 1
        return x

    truth, predicted = slots(0.8 if apart_in_truth else 0.0), slots(0.0)
    t = torch.tensor([10])
    noise = torch.randn(truth.shape, generator=torch.Generator().manual_seed(0))
    a = diffusion.alphas_cumprod[10]

    class Oracle(torch.nn.Module):  # the ε whose x̂0 is `predicted`
        def forward(self, x_t, t, text, mask, drop=None):
            return (x_t - a.sqrt() * predicted) / (1 - a).sqrt()

    return float(diffusion.loss(Oracle(), truth, text_condition(1), t=t, noise=noise, cond_drop=0)["iou"])


@pytest.mark.parametrize(
    "first, second, penalised", [(WALL, WINDOW, False), (WALL, ROOF, False), (WALL, WALL, True), (WINDOW, ROOF, True)]
)
def test_iou_loss_penalises_predicted_overlap_only_where_masked(first, second, penalised):
    assert (_iou_loss(first, second, apart_in_truth=True) > 0) == penalised


@pytest.mark.parametrize("first, second", [(WALL, WALL), (ROOF, CHIMNEY), (BALCONY, RAILING)])
def test_iou_loss_leaves_out_pairs_that_overlap_in_the_ground_truth(first, second):
    assert _iou_loss(first, second, apart_in_truth=True) > 0
    assert _iou_loss(first, second, apart_in_truth=False) == 0


def test_iou_pair_mask_leaves_out_ground_truth_overlaps():
    classes = torch.tensor([[WALL, WALL, WALL]])
    boxes = torch.tensor(
        [
            [
                [0.2, 0.5, 0.5, 0.1, 1.0, 1.0],  # two walls meeting at a corner
                [0.5, 0.2, 0.5, 1.0, 0.1, 1.0],
                [0.5, 0.5, 2.0, 1.0, 1.0, 0.2],
            ]
        ]
    )  # a third clear of both
    mask = iou_pair_mask(classes, boxes)[0]
    assert not mask[0, 1] and not mask[1, 0]
    assert mask[0, 2] and mask[2, 1]


def test_ddim_with_one_step_runs():
    net = randomised(LayoutDenoiser(width=32, depth=1, heads=4))
    out = GaussianDiffusion().sample_ddim(net, (2, 16, 20), text_condition(2), steps=1, guidance=2.0)
    assert out.shape == (2, 16, 20) and torch.isfinite(out).all() and out.abs().max() <= 1


def test_ddim_timesteps_cover_the_chain():
    d = GaussianDiffusion()
    assert d.ddim_timesteps(1) == [999]
    steps = d.ddim_timesteps(50)
    assert len(steps) == 50 and steps[0] == 999 and steps[-1] == 0


@pytest.mark.parametrize("sampler", ["ddim", "ddpm"])
def test_inpainting_keeps_fixed_boxes_exactly(sampler):
    net = randomised(LayoutDenoiser(width=32, depth=1, heads=4))
    diffusion = GaussianDiffusion(steps=50) if sampler == "ddpm" else GaussianDiffusion()
    x0 = _slots(1, 16, seed=5)
    known = torch.zeros(1, 16, dtype=torch.bool)
    known[0, [0, 3, 7]] = True
    inpaint = Inpaint(x0=x0, known=known)
    if sampler == "ddpm":
        out = diffusion.sample_ddpm(net, (1, 16, 20), text_condition(1), inpaint=inpaint)
    else:
        out = diffusion.sample_ddim(net, (1, 16, 20), text_condition(1), steps=5, inpaint=inpaint)
    assert torch.equal(out[known], x0[known])
    assert not torch.equal(out[~known], x0[~known])


def test_tiny_overfit_loss_falls():
    torch.manual_seed(0)
    net = LayoutDenoiser(width=48, depth=2, heads=4)
    diffusion = GaussianDiffusion()
    unit = BoxLayout.from_metric(
        [
            Box(category="wall", center=(0, 0, 3), size=(10, 0.3, 6)),
            Box(category="window", center=(2, 0, 1.5), size=(1.2, 0.3, 1.4)),
            Box(category="roof", center=(0, 3, 7), size=(10, 6, 2)),
        ]
    )
    x0 = torch.from_numpy(np.stack([unit.augmented(k).to_array(8, padding="zero") for k in range(4)]))
    cond = text_condition(4)
    optimizer = torch.optim.AdamW(net.parameters(), lr=2e-3)

    def mean_loss(seed: int) -> float:
        g = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            return float(np.mean([diffusion.loss(net, x0, cond, generator=g, cond_drop=0)["total"] for _ in range(8)]))

    before = mean_loss(123)
    for step in range(150):
        loss = diffusion.loss(net, x0, cond, generator=torch.Generator().manual_seed(step))["total"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert mean_loss(123) < 0.5 * before


def _tiny_checkpoint(path: Path) -> Path:
    net = LayoutDenoiser(width=32, depth=1, heads=4)
    return save_checkpoint(
        path,
        family="transformer",
        network=net,
        model_kwargs={"width": 32, "depth": 1, "heads": 4},
        diffusion_kwargs={"steps": 1000},
        step=0,
        meta={"n_slots": 16},
    )


def test_checkpoint_round_trip(tmp_path):
    loaded = load_checkpoint(_tiny_checkpoint(tmp_path / "m.pt"))
    assert loaded.family == "transformer" and loaded.n_slots == 16 and len(loaded.sha256) == 64


def test_checkpoints_store_half_precision_and_load_float32(tmp_path):
    torch.manual_seed(0)
    net = LayoutDenoiser(width=32, depth=1, heads=4)
    for p in net.parameters():
        torch.nn.init.normal_(p)  # the zero-initialised layers too
    path = save_checkpoint(
        tmp_path / "m.pt",
        family="transformer",
        network=net,
        model_kwargs={"width": 32, "depth": 1, "heads": 4},
        diffusion_kwargs={"steps": 1000},
        step=0,
        meta={"n_slots": 16},
    )
    stored = torch.load(path, weights_only=True)["state_dict"]
    assert all(v.dtype == torch.float16 for v in stored.values() if v.is_floating_point())
    loaded = load_checkpoint(path).network.state_dict()
    for name, original in net.state_dict().items():
        assert loaded[name].dtype == torch.float32
        torch.testing.assert_close(loaded[name], original, rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize(
    "corrupt, message",
    [
        (lambda p: p.write_bytes(p.read_bytes()[:200]), "not a readable checkpoint"),
        (lambda p: p.write_bytes(b"hello"), "not a readable checkpoint"),
        (lambda p: torch.save({"format": "something-else"}, p), "not a bb-usd layout model checkpoint"),
        (
            lambda p: torch.save(
                {**torch.load(p, weights_only=True), "model": {"width": 64, "depth": 1, "heads": 4}}, p
            ),
            "weights do not match the model config",
        ),
        (
            lambda p: torch.save(
                {**torch.load(p, weights_only=True), "model": {"width": 32, "depth": 1, "heads": 4, "colour": "red"}}, p
            ),
            "model config does not fit this code",
        ),
        (lambda p: p.unlink(), "checkpoint not found"),
    ],
)
def test_bad_checkpoints_name_the_file(tmp_path, corrupt, message):
    path = _tiny_checkpoint(tmp_path / "m.pt")
    corrupt(path)
    with pytest.raises(InputError) as info:
        load_checkpoint(path)
    assert str(info.value).startswith(f"{path}: {message}")
    assert "\n" not in str(info.value)
