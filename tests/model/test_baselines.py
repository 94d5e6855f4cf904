"""The baselines: the DiffuScene-style 1×1-conv U-Net denoiser and the ATISS-style autoregressive
set transformer. Text tokens are random tensors (D = 384); MiniLM is never loaded here."""

import pytest
import torch

import bb_usd  # noqa: F401
from bb_usd.layout import EMPTY_INDEX, SLOT_DIM
from bb_usd.model.atiss import END, ATISSModel
from bb_usd.model.diffusion import Condition, GaussianDiffusion
from bb_usd.model.unet1d import DiffuSceneDenoiser

from model_helpers import randomised, text_condition

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

TINY_UNET = dict(width=32, channel_mults=(1, 2), heads=2, dim_head=16, groups=4, text_width=32)
TINY_ATISS = dict(width=64, depth=2, heads=4, bins=32, frequencies=4)


@pytest.fixture(autouse=True)
def one_thread():
    """Tiny networks are overhead-bound: one thread is faster, and immune to a busy machine."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _layouts(counts: list[int], n_slots: int, seed: int = 0) -> torch.Tensor:
    """Network-space slots: counts[b] random real boxes first, then zero padding (class empty)."""
    g = torch.Generator().manual_seed(seed)
    x = torch.full((len(counts), n_slots, SLOT_DIM), -1.0)
    x[..., :6] = 0
    x[..., 6 + EMPTY_INDEX] = 1
    for b, n in enumerate(counts):
        x[b, :n, :6] = torch.rand(n, 6, generator=g) * 1.6 - 0.8
        x[b, :n, 6 + EMPTY_INDEX] = -1
        x[b, torch.arange(n), 6 + torch.randint(0, EMPTY_INDEX, (n,), generator=g)] = 1
    return x


def _check_slots(out: torch.Tensor) -> torch.Tensor:
    """Assert valid slots (one-hot ±1 classes, real boxes first, empty slots zero) -> counts."""
    classes = out[..., 6:]
    assert torch.all((classes == 1).sum(-1) == 1) and torch.all((classes == 1) | (classes == -1))
    real = classes.argmax(-1) != EMPTY_INDEX
    counts = real.sum(1)
    assert torch.equal(real, torch.arange(out.shape[1])[None] < counts[:, None])
    assert torch.all(out[~real][:, :6] == 0)
    assert torch.all(out[real][:, :6].abs() <= 1)
    return counts


# --- DiffuScene-style U-Net ---------------------------------------------------------------------


def test_unet_shapes_and_zero_init():
    net = DiffuSceneDenoiser(n_slots=16, **TINY_UNET)
    cond = text_condition(2)
    x = torch.randn(2, 16, SLOT_DIM)
    out = net(x, torch.tensor([10, 900]), cond.tokens, cond.mask)
    assert out.shape == x.shape
    assert torch.count_nonzero(out) == 0  # zero-initialised output convolution
    # Fewer slots than built for works (the first instance embeddings are used).
    assert net(x[:, :9], torch.tensor([1, 2]), cond.tokens, cond.mask).shape == (2, 9, SLOT_DIM)


def test_unet_default_size_is_comparable_to_the_transformer():
    params = sum(p.numel() for p in DiffuSceneDenoiser().parameters())
    assert 4.5e6 < params < 8e6


def test_unet_is_not_permutation_equivariant_because_of_the_instance_embedding():
    net = randomised(DiffuSceneDenoiser(n_slots=16, **TINY_UNET))
    x, cond, t = torch.randn(2, 16, SLOT_DIM), text_condition(2), torch.tensor([3, 700])
    perm = torch.randperm(16, generator=torch.Generator().manual_seed(1))
    out = net(x, t, cond.tokens, cond.mask)
    out_perm = net(x[:, perm], t, cond.tokens, cond.mask)
    assert torch.isfinite(out).all() and torch.isfinite(out_perm).all()
    assert out.abs().max() > 1e-3
    assert (out[:, perm] - out_perm).abs().max() > 1e-2
    # The instance embedding is the only thing that breaks the symmetry: with every slot's
    # embedding equal, permuting the slots permutes the output.
    with torch.no_grad():
        net.instance_embed.weight.copy_(net.instance_embed.weight[:1].expand(16, -1))
    out = net(x, t, cond.tokens, cond.mask)
    assert torch.allclose(out[:, perm], net(x[:, perm], t, cond.tokens, cond.mask), atol=1e-5)


def test_unet_dropped_text_uses_the_null_condition():
    net = randomised(DiffuSceneDenoiser(n_slots=16, **TINY_UNET))
    x, t = torch.randn(2, 16, SLOT_DIM), torch.tensor([3, 700])
    a, b = text_condition(2, seed=1), text_condition(2, seed=2)
    drop = torch.tensor([True, True])
    assert torch.allclose(net(x, t, a.tokens, a.mask, drop), net(x, t, b.tokens, b.mask, drop))
    assert not torch.allclose(net(x, t, a.tokens, a.mask), net(x, t, b.tokens, b.mask))


def test_unet_overfits_one_batch():
    torch.manual_seed(0)
    net = DiffuSceneDenoiser(n_slots=8, **TINY_UNET)
    diffusion = GaussianDiffusion()
    x0, cond = _layouts([2, 3, 5, 4], 8), text_condition(4)
    opt = torch.optim.Adam(net.parameters(), lr=5e-3)

    def fixed_loss() -> float:
        with torch.no_grad():
            return float(
                diffusion.loss(
                    net,
                    x0.repeat(8, 1, 1),
                    Condition(cond.tokens.repeat(8, 1, 1), cond.mask.repeat(8, 1)),
                    iou_weight=0,
                    cond_drop=0,
                    generator=torch.Generator().manual_seed(123),
                )["total"]
            )

    before = fixed_loss()
    batch = Condition(cond.tokens.repeat(4, 1, 1), cond.mask.repeat(4, 1))
    for _ in range(100):
        loss = diffusion.loss(net, x0.repeat(4, 1, 1), batch, iou_weight=0, cond_drop=0)["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = fixed_loss()
    assert before == pytest.approx(2.0, abs=0.3)  # zero prediction: box + class ε MSE, each E[ε²] = 1
    assert after < before / 3


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(n_slots=0),
        dict(channel_mults=()),
        dict(channel_mults=(1, 0)),
        dict(width=30),
        dict(heads=5),
        dict(channel_mults=(1.5,)),
    ],
)
def test_unet_bad_constructor_args_raise(kwargs):
    with pytest.raises(ValueError):
        DiffuSceneDenoiser(**kwargs)


def test_unet_too_many_slots_raise():
    net = DiffuSceneDenoiser(n_slots=8, **TINY_UNET)
    cond = text_condition(1)
    with pytest.raises(ValueError, match="n_slots=8"):
        net(torch.zeros(1, 9, SLOT_DIM), torch.tensor([0]), cond.tokens, cond.mask)


# --- ATISS-style autoregressive set transformer ------------------------------------------------


def test_atiss_default_size():
    params = sum(p.numel() for p in ATISSModel().parameters())
    assert 4e6 < params < 7e6


def test_atiss_set_encoder_is_permutation_invariant():
    net = ATISSModel(**TINY_ATISS).eval()
    x, cond = _layouts([6, 4], 10), text_condition(2)
    placed = x[..., 6:].argmax(-1) != EMPTY_INDEX
    perm = torch.randperm(10, generator=torch.Generator().manual_seed(3))
    f = net.encode(x, placed, cond)
    assert f.shape == (2, TINY_ATISS["width"])
    assert torch.allclose(f, net.encode(x[:, perm], placed[:, perm], cond), atol=1e-5)
    # Unplaced slots are ignored whatever they hold.
    garbage = torch.where(placed[..., None], x, torch.randn_like(x))
    assert torch.allclose(f, net.encode(garbage, placed, cond), atol=1e-5)


def test_atiss_loss_parts_and_edge_cases():
    net = ATISSModel(**TINY_ATISS)
    x0, cond = _layouts([0, 1, 8, 3], 8), text_condition(4)  # an empty building and a full one
    g = torch.Generator().manual_seed(0)
    losses = net.loss(x0, cond, generator=g)
    assert set(losses) == {"class", "centre", "size", "total"}
    assert all(torch.isfinite(v) for v in losses.values())
    # Derived lengths and explicit lengths agree (same generator state).
    a = net.loss(x0, cond, generator=torch.Generator().manual_seed(5))["total"]
    b = net.loss(x0, cond, generator=torch.Generator().manual_seed(5), lengths=torch.tensor([0, 1, 8, 3]))["total"]
    assert torch.allclose(a, b)
    # Only empty buildings: every target is END and the box parts vanish.
    only_end = net.loss(_layouts([0, 0], 8), text_condition(2), generator=g)
    assert float(only_end["centre"].detach()) == 0 and float(only_end["size"].detach()) == 0
    only_end["total"].backward()


def test_atiss_overfits_one_batch():
    torch.manual_seed(0)
    net = ATISSModel(**TINY_ATISS)
    x0, cond = _layouts([2, 3, 5, 4], 8), text_condition(4)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    big_x0 = x0.repeat(16, 1, 1)
    big_cond = Condition(cond.tokens.repeat(16, 1, 1), cond.mask.repeat(16, 1))

    def fixed_loss() -> float:
        with torch.no_grad():
            return float(net.loss(big_x0, big_cond, generator=torch.Generator().manual_seed(123))["total"])

    before = fixed_loss()
    for _ in range(120):
        loss = net.loss(x0.repeat(4, 1, 1), Condition(cond.tokens.repeat(4, 1, 1), cond.mask.repeat(4, 1)))["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = fixed_loss()
    assert after < before / 5


def test_atiss_sample_is_valid_and_respects_n_slots():
    net = randomised(ATISSModel(**TINY_ATISS))
    cond = text_condition(3)
    out = net.sample(cond, n_slots=6, generator=torch.Generator().manual_seed(0))
    assert out.shape == (3, 6, SLOT_DIM)
    counts = _check_slots(out)
    assert torch.all((counts >= 1) & (counts <= 6))
    again = net.sample(cond, n_slots=6, generator=torch.Generator().manual_seed(0))
    assert torch.equal(out, again)


def test_atiss_sample_stops_at_end():
    net = ATISSModel(**TINY_ATISS).eval()
    cond = text_condition(2)
    with torch.no_grad():
        net.class_head.weight.zero_()
        net.class_head.bias.fill_(-30.0)
        net.class_head.bias[END] = 30.0  # END always, except where it is forbidden
    out = net.sample(cond, n_slots=5, generator=torch.Generator().manual_seed(0))
    assert torch.equal(_check_slots(out), torch.tensor([1, 1]))  # the first box, then END
    with torch.no_grad():
        net.class_head.bias.zero_()
        net.class_head.bias[END] = -30.0  # END never: fills every slot and stops there
    out = net.sample(cond, n_slots=5, generator=torch.Generator().manual_seed(0))
    assert torch.equal(_check_slots(out), torch.tensor([5, 5]))


@pytest.mark.parametrize("kwargs", [dict(width=30, heads=4), dict(depth=0), dict(bins=1), dict(frequencies=0)])
def test_atiss_bad_constructor_args_raise(kwargs):
    with pytest.raises(ValueError):
        ATISSModel(**kwargs)


def test_atiss_bad_sample_args_raise():
    net = ATISSModel(**TINY_ATISS)
    with pytest.raises(ValueError):
        net.sample(text_condition(1), n_slots=0)
    with pytest.raises(ValueError):
        net.sample(text_condition(1), n_slots=4, temperature=0)


def test_bench_sample_times_every_family_against_ours():
    from bb_usd.bench.model import bench_sample

    report = bench_sample(batch=2, steps=2, repeats=1, ddpm=False)
    assert set(report["results"]) == {
        "transformer ddim-2",
        "transformer ddim-2 + energy",
        "diffuscene ddim-2",
        "atiss autoregressive",
    }
    assert report["results"]["transformer ddim-2"]["ratio_to_ours_ddim"] == 1.0
    assert all(entry["layouts_per_s"] > 0 for entry in report["results"].values())
