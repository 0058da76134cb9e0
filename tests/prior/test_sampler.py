"""Guidance and sampling: s = 1 equals the conditional model, composition, seeds, the hook."""

import torch

from diffusebot_cli.prior.sampler import GuidedDenoiser, sample
from diffusebot_cli.prior.train import denoising_loss

from .helpers import tiny_model


def test_guidance_scale_one_is_the_conditional_model():
    m = tiny_model()
    g = torch.Generator().manual_seed(0)
    x, c = torch.randn(3, 20, 3, generator=g), torch.randn(3, 8, generator=g)
    t = torch.tensor([10.0, 500.0, 900.0])
    with torch.no_grad():
        cond = m(x, t, c)
        torch.testing.assert_close(GuidedDenoiser(m, [c], [1.0])(x, t), cond)
        # the batched null/cond path at s = 1 gives the same numbers
        two = GuidedDenoiser(m, [c, c], [1.0, 0.0])(x, t)
        torch.testing.assert_close(two, cond, atol=1e-5, rtol=1e-5)
        # Eq. 3 at s = 0 is the unconditional model (zero null condition)
        torch.testing.assert_close(GuidedDenoiser(m, [c, c], [0.0, 0.0])(x, t), m(x, t, torch.zeros_like(c)),
                                   atol=1e-5, rtol=1e-5)


def test_guidance_is_linear_in_scale_and_composes():
    m = tiny_model(1)
    g = torch.Generator().manual_seed(1)
    x, c1, c2 = torch.randn(2, 16, 3, generator=g), torch.randn(2, 8, generator=g), torch.randn(2, 8, generator=g)
    t = torch.tensor([300.0, 300.0])
    with torch.no_grad():
        e0 = m(x, t, torch.zeros_like(c1))
        e1, e2 = m(x, t, c1), m(x, t, c2)
        got = GuidedDenoiser(m, [c1, c2], [3.0, 0.5])(x, t)
    torch.testing.assert_close(got, e0 + 3.0 * (e1 - e0) + 0.5 * (e2 - e0), atol=1e-5, rtol=1e-5)


def test_seeded_sampling_is_reproducible_and_seed_dependent():
    m = tiny_model(2)
    c = torch.randn(8)
    runs = [sample(m, c, n=2, steps=8, method=meth, generator=torch.Generator().manual_seed(s)).x0
            for meth, s in (("ddim", 5), ("ddim", 5), ("ddim", 6), ("ddpm", 5), ("ddpm", 5))]
    assert torch.equal(runs[0], runs[1]) and torch.equal(runs[3], runs[4])
    assert not torch.allclose(runs[0], runs[2])
    assert runs[0].shape == (2, 32, 3)


def test_hook_sees_every_step_and_can_rewrite_x_t():
    m = tiny_model(3)
    seen = []

    def hook(t, x_t, x0_hat):
        seen.append(t)
        assert x_t.shape == x0_hat.shape == (1, 32, 3)
        return torch.zeros_like(x_t) if t == 0 else None

    out = sample(m, torch.zeros(8), steps=6, hook=hook, generator=torch.Generator().manual_seed(0)).x0
    assert seen == sorted(seen, reverse=True) and len(seen) == 6 and seen[0] == 1023 and seen[-1] == 0
    # at t = 0 DDIM returns x0_hat of the rewritten x_t = 0 (abar_0 ~ 1, so it is ~0 itself)
    assert out.abs().max() < 0.05


def test_denoising_loss_trains_only_the_condition():
    m = tiny_model(4)
    for p in m.parameters():
        p.requires_grad_(False)
    c = torch.zeros(2, 8, requires_grad=True)
    g = torch.Generator().manual_seed(0)
    x0, noise = torch.rand(2, 32, 3, generator=g), torch.randn(2, 32, 3, generator=g)
    loss = denoising_loss(m, x0, c, torch.tensor([100, 800]), noise)
    loss.backward()
    assert c.grad is not None and c.grad.abs().sum() > 0
    # finite-difference check of d loss / d c along one coordinate
    h = 1e-3
    cp, cm = c.detach().clone(), c.detach().clone()
    cp[0, 0] += h
    cm[0, 0] -= h
    t = torch.tensor([100, 800])
    fd = (denoising_loss(m, x0, cp, t, noise) - denoising_loss(m, x0, cm, t, noise)) / (2 * h)
    assert abs(float(fd) - float(c.grad[0, 0])) < 1e-3 * max(1.0, abs(float(fd)))


def test_bf16_sampling_is_seeded_and_close_to_fp32():
    m = tiny_model(4)
    c = torch.randn(8)
    run = lambda precision: sample(m, c, n=2, steps=8, precision=precision,  # noqa: E731
                                   generator=torch.Generator().manual_seed(3)).x0
    fp32, bf16 = run("fp32"), run("bf16")
    assert torch.equal(bf16, run("bf16")) and bf16.dtype == torch.float32 and torch.isfinite(bf16).all()
    assert not torch.equal(bf16, fp32)  # the network really ran in bfloat16
    # 8 mantissa bits: the samples drift by about 0.5% of their size over the 8 steps (measured)
    assert (bf16 - fp32).abs().mean() < 0.02 * fp32.abs().mean()
