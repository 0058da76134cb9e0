"""Schedule identities: cosine alpha_bar, q_sample / x0_hat inversion, respacing, posterior."""

import numpy as np
import torch

from diffusebot_cli.prior.schedule import Schedule, cosine_betas


def test_cosine_alpha_bar_monotone_and_bounded():
    s = Schedule.cosine()
    assert s.T == 1024
    ab = s.alpha_bar
    assert np.all(np.diff(ab) < 0) and 0 < ab[-1] < 1e-4 and ab[0] > 0.999
    # closed form of the cosine schedule at the middle step
    f = lambda t: np.cos((t + 0.008) / 1.008 * np.pi / 2) ** 2  # noqa: E731
    assert np.isclose(ab[511], f(512 / 1024) / f(0), rtol=1e-9)
    assert np.all(cosine_betas() <= 0.999)


def test_x0_hat_inverts_q_sample_at_known_noise():
    s = Schedule.cosine()
    g = torch.Generator().manual_seed(0)
    x0 = torch.rand(4, 64, 3, generator=g) - 0.5
    noise = torch.randn(4, 64, 3, generator=g)
    t = torch.tensor([0, 100, 600, 1000])
    xt = s.q_sample(x0, t, noise)
    torch.testing.assert_close(s.x0_from_eps(xt, t, noise), x0, atol=2e-4, rtol=0)
    torch.testing.assert_close(s.eps_from_x0(xt, t, x0), noise, atol=1e-4, rtol=0)


def test_respaced_keeps_alpha_bar_at_its_timesteps():
    s = Schedule.cosine()
    r = s.respaced(64)
    assert r.T == 64 and r.timesteps[0] == 0 and r.timesteps[-1] == 1023
    np.testing.assert_allclose(r.alpha_bar, s.alpha_bar[r.timesteps], rtol=1e-9)


def test_posterior_mean_matches_ddpm_eq10():
    s = Schedule.cosine()
    g = torch.Generator().manual_seed(1)
    xt, eps = torch.randn(2, 10, 3, generator=g), torch.randn(2, 10, 3, generator=g)
    t = torch.tensor([5, 700])
    x0 = s.x0_from_eps(xt, t, eps)
    beta, ab = s._take(s.betas, t), s.alpha_bar_t(t)
    eq10 = (xt - beta / (1 - ab).sqrt() * eps) / (1 - beta).sqrt()
    torch.testing.assert_close(s.posterior_mean(x0, xt, t), eq10, atol=1e-4, rtol=1e-4)
