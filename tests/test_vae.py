"""Tests of the beta-VAE density models (App. C.1, C.2, C.5)."""

import math
import os

import numpy as np
import pytest
import torch
from torch.distributions import MultivariateNormal, Normal

from sb3_skewfit.vae import (
    CHECKPOINT_FORMAT,
    ConvVAE,
    MlpVAE,
    as_tensor,
    build_vae,
    check_input_shape,
    find_vae_checkpoint,
    load_vae,
    save_vae,
)
from sb3_skewfit.vae import checkpoint as checkpoint_module
from sb3_skewfit.vae import conv as conv_module
from sb3_skewfit.vae import precision as precision_module


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)
    np.random.seed(0)


def random_images(n: int) -> np.ndarray:
    return np.random.randint(0, 256, size=(n, 48, 48, 3), dtype=np.uint8)


# ----------------------------------------------------------------------------- shapes
@pytest.mark.parametrize("latent_dim", [1, 8])
def test_mlp_shapes(latent_dim):
    model = MlpVAE(3, latent_dim=latent_dim, input_low=-2.0, input_high=[1.0, 2.0, 3.0])
    x = torch.rand(5, 3)
    mu, logvar = model.encode(x)
    assert mu.shape == logvar.shape == (5, latent_dim)
    assert model.decode(mu).shape == (5, 3)
    recon, mu2, _ = model(x)
    assert recon.shape == (5, 3) and mu2.shape == (5, latent_dim)
    assert model.sample(7).shape == (7, 3)
    assert model.sample(7, noise=False).shape == (7, 3)
    assert model.sample_prior(4).shape == (4, latent_dim)
    assert model.log_prob(x.numpy()).shape == (5,)
    assert model.latent_dim == latent_dim and model.device == torch.device("cpu")
    losses = model.loss(x.numpy())
    assert set(losses) == {"loss", "recon", "kl"}
    assert torch.allclose(losses["loss"], losses["recon"] + model.beta * losses["kl"])


def test_mlp_architecture_follows_app_c2():
    model = MlpVAE(2)
    linear_shapes = lambda seq: [(m.in_features, m.out_features) for m in seq if isinstance(m, torch.nn.Linear)]  # noqa: E731
    assert linear_shapes(model.encoder) == [(2, 400), (400, 300)]
    assert linear_shapes(model.decoder) == [(8, 400), (400, 300), (300, 2)]
    assert model.latent_dim == 8 and model.decoder_std == 0.1


def test_conv_shapes_and_formats():
    model = ConvVAE()
    images = random_images(4)
    mu, logvar = model.encode(images)
    assert mu.shape == logvar.shape == (4, 16)
    decoded = model.decode(mu)
    assert decoded.shape == (4, 3, 48, 48)
    # The float CHW format in [0, 1] is the same input as uint8 HWC.
    chw = torch.as_tensor(images).permute(0, 3, 1, 2).float() / 255.0
    assert torch.allclose(model.encode(chw)[0], mu, atol=1e-6)
    assert torch.allclose(model.encode(torch.as_tensor(images))[0], mu, atol=1e-6)
    samples = model.sample(3)
    assert samples.shape == (3, 48, 48, 3) and samples.dtype == torch.uint8
    assert model.sample(2, noise=True).shape == (2, 48, 48, 3)
    assert model.log_prob(images).shape == (4,)
    # denormalize inverts normalize on uint8 images.
    assert torch.equal(model.denormalize(model.normalize(images)), torch.as_tensor(images))


def test_conv_rejects_bad_inputs():
    model = ConvVAE(latent_dim=4)
    with pytest.raises(ValueError, match=r"uint8 images of shape \(B, 48, 48, 3\)"):
        model.encode(np.zeros((2, 3, 48, 48), dtype=np.uint8))
    with pytest.raises(ValueError, match="got dtype"):
        model.encode(np.zeros((2, 48, 48, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"48x48x3.*\(64, 64, 3\)"):
        ConvVAE(image_shape=(64, 64, 3))


def test_check_input_shape():
    check_input_shape(MlpVAE(2), (2,))
    check_input_shape(ConvVAE(latent_dim=4), (48, 48, 3))
    with pytest.raises(ValueError, match=r"\(2,\).*achieved_goal has shape \(3,\)"):
        check_input_shape(MlpVAE(2), (3,), what="achieved_goal")
    with pytest.raises(ValueError, match=r"\(48, 48, 3\).*\(2,\)"):
        check_input_shape(ConvVAE(latent_dim=4), (2,))
    with pytest.raises(ValueError, match=r"MlpVAE expects inputs of shape \(B, 2\)"):
        MlpVAE(2).log_prob(np.zeros((4, 3)))


# ----------------------------------------------------------------------------- exact log density
# A linear Gaussian model in the normalised space: z ~ N(0, 1), x_n = a z + b + sigma * noise.
# Its posterior is Gaussian, v = 1 / (1 + |a|^2 / sigma^2), m = v a^T (x_n - b) / sigma^2, and
# both are linear in x_n, so a VAE without hidden layers represents the model exactly.
A = torch.tensor([0.8, -0.5])
B = torch.tensor([0.1, 0.2])
SIGMA = 0.3
HALF_RANGE = 10.0  # data in [-10, 10]^2


def linear_gaussian_vae(mu_shift: float = 0.0, logvar_offset: float = 0.0) -> MlpVAE:
    model = MlpVAE(2, latent_dim=1, hidden_sizes=(), decoder_std=SIGMA, input_low=-HALF_RANGE, input_high=HALF_RANGE)
    v = 1.0 / (1.0 + A.dot(A) / SIGMA**2)
    with torch.no_grad():
        model.mu_head.weight.copy_((v * A / SIGMA**2)[None])
        model.mu_head.bias.fill_(float(-v * A.dot(B) / SIGMA**2) + mu_shift)
        model.logvar_head.weight.zero_()
        model.logvar_head.bias.fill_(float(torch.log(v)) + logvar_offset)
        decoder_linear = model.decoder[-1]
        decoder_linear.weight.copy_(A[:, None])
        decoder_linear.bias.copy_(B)
    return model


def true_log_marginal(x: torch.Tensor) -> torch.Tensor:
    """log p(x) in the data space: N(b, a a^T + sigma^2 I) of x / 10, plus log(1/10^2)."""
    cov = torch.outer(A, A) + SIGMA**2 * torch.eye(2)
    return MultivariateNormal(B, cov).log_prob(x / HALF_RANGE) - 2.0 * math.log(HALF_RANGE)


def linear_gaussian_data(n: int) -> torch.Tensor:
    z = torch.randn(n, 1)
    return HALF_RANGE * (z * A + B + SIGMA * torch.randn(n, 2))


@pytest.mark.parametrize("n_samples", [1, 3, 10])
@pytest.mark.parametrize("estimator", ["iwae", "elbo"])
def test_log_prob_exact_with_true_posterior(n_samples, estimator):
    # With q(z|x) = p(z|x) every log-weight equals log p(x), so both estimators are exact for any
    # N; normalisation constants, the 1/N and the Jacobian of the input scaling all matter.
    model = linear_gaussian_vae()
    x = torch.cat([linear_gaussian_data(50), torch.tensor([[9.0, -9.0], [0.0, 0.0]])])
    estimate = model.log_prob(x, n_samples=n_samples, estimator=estimator)
    torch.testing.assert_close(estimate, true_log_marginal(x), rtol=0, atol=1e-4)


def test_iwae_bounds_with_mismatched_posterior():
    # q(z|x) off the posterior (shifted by ~1 posterior std, variance x e^0.5): the ELBO is
    # short by KL(q || p(z|x)) ~ 0.56, and the IWAE estimate climbs to log p(x) as N grows.
    model = linear_gaussian_vae(mu_shift=0.3, logvar_offset=0.5)
    x = linear_gaussian_data(1000)
    truth = true_log_marginal(x)
    eps = torch.randn(10, len(x), 1)
    iwae = model.log_prob(x, n_samples=10, eps=eps)
    elbo = model.log_prob(x, n_samples=10, estimator="elbo", eps=eps)
    # Jensen on the same draws: log mean exp >= mean log.
    assert torch.all(iwae >= elbo - 1e-5)
    assert (elbo - truth).mean() < -0.4
    gaps = [(model.log_prob(x, n_samples=n) - truth).mean().item() for n in (1, 10, 2000)]
    assert gaps[0] < -0.4 and gaps[0] < gaps[1] - 0.3 and gaps[1] < gaps[2] - 0.015
    assert abs(gaps[2]) < 0.005
    assert (model.log_prob(x, n_samples=2000) - truth).abs().max() < 0.15


# ----------------------------------------------------------------------------- vectorisation
def reference_log_prob(model, x, eps, estimator):
    """The App. C.1 estimate with an explicit loop over the N latents."""
    x_norm = model.normalize(x)
    mu, logvar = model.encode(x)
    std = (0.5 * logvar).exp()
    log_w = []
    for i in range(eps.shape[0]):
        z = mu + std * eps[i]
        mean = model.decode(z)
        log_px_z = Normal(mean.flatten(1), math.exp(model.decoder_log_std)).log_prob(x_norm.flatten(1)).sum(-1)
        log_pz = Normal(0.0, 1.0).log_prob(z).sum(-1)
        log_qz = Normal(mu, std).log_prob(z).sum(-1)
        log_w.append(log_pz + log_px_z - log_qz)
    log_w = torch.stack(log_w)
    if estimator == "iwae":
        estimate = torch.logsumexp(log_w, 0) - math.log(len(log_w))
    else:
        estimate = log_w.mean(0)
    return estimate + model.log_det_jacobian


@pytest.mark.parametrize("estimator", ["iwae", "elbo"])
@pytest.mark.parametrize("kind", ["mlp", "conv"])
def test_vectorised_log_prob_matches_loop(kind, estimator):
    if kind == "mlp":
        model = MlpVAE(3, latent_dim=4, hidden_sizes=(32, 16), input_low=[-1, -2, -3], input_high=[1, 2, 5])
        x = torch.rand(13, 3) * 2 - 1
    else:
        model = ConvVAE(latent_dim=6)
        x = random_images(5)
    eps = torch.randn(7, len(x), model.latent_dim)
    with torch.no_grad():
        expected = reference_log_prob(model, x, eps, estimator)
    actual = model.log_prob(x, n_samples=7, estimator=estimator, eps=eps, chunk_size=4)
    torch.testing.assert_close(actual, expected, rtol=1e-5, atol=1e-5)


def test_subpixel_decoder_is_the_deconvolution():
    """The sub-pixel form of the last deconvolution gives the decoder's images exactly."""
    model = ConvVAE(latent_dim=5)
    with torch.no_grad():
        model.decoder[-1].bias.uniform_(-0.5, 0.5)  # distinct per-channel biases
        z = torch.randn(7, 5)
        blocks = conv_module._SubPixelDecoder(model, torch.float32)(z)  # (B, 16, 16, 3, 3, 3)
        images = blocks.permute(0, 1, 3, 2, 4, 5).reshape(7, 48, 48, 3).permute(0, 3, 1, 2)
        torch.testing.assert_close(images, model.decode(z), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("layout", ["uint8_hwc", "float_chw"])
def test_bfloat16_log_prob_close_to_float32(layout):
    """precision="bfloat16" changes the estimate far less than its Monte-Carlo noise."""
    model = ConvVAE(latent_dim=6)
    images = random_images(40)
    x = images if layout == "uint8_hwc" else torch.as_tensor(images).permute(0, 3, 1, 2).float().contiguous() / 255.0
    eps = torch.randn(10, 40, 6)
    exact = model.log_prob(x, eps=eps)
    low = model.log_prob(x, eps=eps, precision="bfloat16")
    other_draw = model.log_prob(x)
    assert low.dtype == torch.float32 and torch.isfinite(low).all()
    # What SIR sees is the spread of log q over states: the error's spread must be far below
    # the Monte-Carlo noise's (a shift common to all states cancels in the normalised weights).
    error = low - exact
    noise = (other_draw - exact).std()
    assert error.abs().max() < 1.0 and error.std() < 0.1 * noise
    assert not torch.equal(low, exact)  # the decoder really ran in bfloat16
    mlp = MlpVAE(3, latent_dim=2, hidden_sizes=(16,))
    pts = torch.rand(20, 3)
    eps = torch.randn(10, 20, 2)
    torch.testing.assert_close(
        mlp.log_prob(pts, eps=eps, precision="bfloat16"), mlp.log_prob(pts, eps=eps), rtol=0.0, atol=0.5
    )


def test_precision_names(monkeypatch):
    assert isinstance(precision_module.native_bfloat16("cpu"), bool)
    assert precision_module.native_bfloat16("meta") is False
    assert precision_module.resolve_precision("float32", "cpu") == torch.float32
    assert precision_module.resolve_precision("bfloat16", "cpu") == torch.bfloat16
    monkeypatch.setattr(precision_module, "native_bfloat16", lambda device: False)
    assert precision_module.resolve_precision("auto", "cpu") == torch.float32
    monkeypatch.setattr(precision_module, "native_bfloat16", lambda device: True)
    assert precision_module.resolve_precision("auto", "cpu") == torch.bfloat16
    with pytest.raises(ValueError, match=r"precision must be one of \('float32', 'bfloat16', 'auto'\), got 'fp16'"):
        MlpVAE(2).log_prob(np.zeros((1, 2), dtype=np.float32), precision="fp16")


def test_native_bfloat16_on_cpu_needs_amx(monkeypatch):
    """'auto' claims CPU bfloat16 only with AMX: AVX-512 BF16 alone runs the decoder slower than float32."""
    monkeypatch.setattr(torch.backends.mkldnn, "is_available", lambda: True)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: True, raising=False)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False, raising=False)
    assert precision_module.native_bfloat16("cpu") is False
    assert precision_module.resolve_precision("auto", "cpu") == torch.float32
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: True)
    assert precision_module.native_bfloat16("cpu") is True
    assert precision_module.resolve_precision("auto", "cpu") == torch.bfloat16
    monkeypatch.setattr(torch.backends.mkldnn, "is_available", lambda: False)
    assert precision_module.native_bfloat16("cpu") is False
    monkeypatch.setattr(torch.backends.mkldnn, "is_available", lambda: True)
    monkeypatch.delattr(torch.cpu, "_is_amx_tile_supported")  # a torch build without the check
    assert precision_module.native_bfloat16("cpu") is False


def test_log_prob_chunks_and_generator():
    model = MlpVAE(2, input_low=-10, input_high=10)
    x = np.random.uniform(-10, 10, size=(10, 2)).astype(np.float32)
    eps = torch.randn(10, 10, 8)
    whole = model.log_prob(x, eps=eps, chunk_size=100)
    for chunk_size in (1, 3, 7, 10):
        torch.testing.assert_close(model.log_prob(x, eps=eps, chunk_size=chunk_size), whole)
    first = model.log_prob(x, chunk_size=3, generator=torch.Generator().manual_seed(5))
    second = model.log_prob(x, chunk_size=3, generator=torch.Generator().manual_seed(5))
    assert torch.equal(first, second)
    assert model.log_prob(x[:0]).shape == (0,)
    assert not model.log_prob(torch.as_tensor(x)).requires_grad


def test_encode_mean_chunks_on_cpu(monkeypatch):
    # On CPU the default chunk is ConvVAE.cpu_encode_chunk_size (256), not 8 * default_chunk_size
    # (2048): 600 frames take 3 encoder calls of at most 256, and the means do not depend on it.
    model = ConvVAE(latent_dim=4)
    images = random_images(600)
    calls = []
    net = model._encoder_net
    monkeypatch.setattr(model, "_encoder_net", lambda x: calls.append(len(x)) or net(x))
    default = model.encode_mean(images)
    assert calls == [256, 256, 88]
    calls.clear()
    torch.testing.assert_close(model.encode_mean(images, chunk_size=600), default)
    assert calls == [600]
    assert MlpVAE(2, input_low=-1, input_high=1).cpu_encode_chunk_size is None  # 8 * 4096 per call
    with pytest.raises(ValueError, match="chunk_size"):
        model.encode_mean(images, chunk_size=0)


def test_log_prob_finite_far_out_of_distribution():
    model = MlpVAE(2, input_low=-10, input_high=10)
    x = torch.tensor([[1e4, -1e4], [1e6, 1e6], [0.0, 0.0], [-10.0, 10.0]])
    for estimator in ("iwae", "elbo"):
        assert torch.isfinite(model.log_prob(x, estimator=estimator, chunk_size=3)).all()
    conv = ConvVAE(latent_dim=4)
    images = np.stack([np.zeros((48, 48, 3), np.uint8), np.full((48, 48, 3), 255, np.uint8), random_images(1)[0]])
    assert torch.isfinite(conv.log_prob(images, chunk_size=2)).all()
    assert torch.isfinite(conv.log_prob(torch.full((2, 3, 48, 48), 1e3))).all()


# ----------------------------------------------------------------------------- training
def test_mlp_training_learns_a_blob():
    model = MlpVAE(2, input_low=-10, input_high=10)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    center, std = torch.tensor([3.0, -2.0]), 1.5
    losses = []
    for _ in range(200):
        batch = center + std * torch.randn(256, 2)
        loss = model.loss(batch)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert np.mean(losses[-20:]) < 0.7 * np.mean(losses[:20])
    inside = model.log_prob(center + std * torch.randn(500, 2))
    outside = model.log_prob(torch.tensor([[-9.0, 9.0], [9.0, 9.0], [-9.0, -9.0], [9.0, -9.0]]))
    assert outside.max() < inside.median()


def test_conv_training_reduces_loss():
    model = ConvVAE(latent_dim=4, beta=1.0)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    images = random_images(16) // 2 + 64
    first = model.loss(images)["loss"].item()
    for _ in range(30):
        loss = model.loss(images)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert model.loss(images)["loss"].item() < 0.5 * first


def test_conv_reconstruction_term():
    """ "sum": the identity-variance Gaussian NLL (App. C.5); "mean": the 2019 code's per-pixel MSE."""
    x = torch.rand(3, 3, 48, 48)
    mean = torch.rand(3, 3, 48, 48)
    sq = (x - mean).pow(2).flatten(1)
    torch.testing.assert_close(ConvVAE()._recon_loss(x, mean), 0.5 * sq.sum(1))
    torch.testing.assert_close(ConvVAE(recon_reduction="mean")._recon_loss(x, mean), sq.mean(1))
    assert ConvVAE(recon_reduction="mean").config()["recon_reduction"] == "mean"
    with pytest.raises(ValueError, match="recon_reduction must be 'sum' or 'mean'"):
        ConvVAE(recon_reduction="median")


def moving_square_images(n: int, rng: np.random.Generator) -> np.ndarray:
    images = np.full((n, 48, 48, 3), 90, dtype=np.uint8)
    for image, (r, c) in zip(images, rng.integers(0, 36, size=(n, 2)), strict=False):
        image[r : r + 12, c : c + 12] = (230, 40, 40)
    return images


def test_default_conv_vae_uses_its_latents_where_table_3_beta_collapses():
    """The regression behind the default beta: with the 2019 loss and beta 20 the posterior
    collapses (KL -> 0, the policy's latents carry nothing); the default keeps it informative."""
    rng = np.random.default_rng(0)
    data = moving_square_images(256, rng)
    kls = {}
    for name, model in {
        "default": ConvVAE(latent_dim=4),
        "2019": ConvVAE(latent_dim=4, beta=20.0, recon_reduction="mean"),
    }.items():
        torch.manual_seed(0)
        optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
        for _ in range(150):
            loss = model.loss(data[rng.integers(0, 256, size=32)])["loss"]
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            kls[name] = model.loss(data)["kl"].item()
    assert kls["2019"] < 0.01 and kls["default"] > 0.3, kls


# ----------------------------------------------------------------------------- checkpoints
def trained_with_optimizer(model, x, steps=3):
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    for _ in range(steps):
        loss = model.loss(x)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return optimizer


@pytest.mark.parametrize("kind", ["mlp", "conv"])
def test_save_load_round_trip(tmp_path, kind):
    if kind == "mlp":
        model = MlpVAE(
            2, latent_dim=3, hidden_sizes=(16, 8), beta=0.5, decoder_std=0.2, input_low=[-10, -5], input_high=[10, 5]
        )
        x = torch.randn(32, 2)
    else:
        model = ConvVAE(latent_dim=4, beta=30.0)
        x = random_images(4)
    optimizer = trained_with_optimizer(model, x)
    path = tmp_path / "sub" / "vae.pt"
    save_vae(path, model, optimizer, extra={"vae_updates": 3, "losses": [1.0, 0.5]})

    loaded, checkpoint = load_vae(path)
    assert type(loaded) is type(model) and loaded.config() == model.config()
    assert checkpoint["format"] == CHECKPOINT_FORMAT
    assert checkpoint["extra"] == {"vae_updates": 3, "losses": [1.0, 0.5]}
    eps = torch.randn(5, len(x), model.latent_dim)
    assert torch.equal(loaded.log_prob(x, n_samples=5, eps=eps), model.log_prob(x, n_samples=5, eps=eps))
    z = torch.randn(6, model.latent_dim)
    assert torch.equal(loaded.decode(z), model.decode(z))

    new_optimizer = torch.optim.Adam(loaded.parameters(), lr=1e-3)
    new_optimizer.load_state_dict(checkpoint["optimizer"])
    old_state, new_state = optimizer.state_dict(), new_optimizer.state_dict()
    assert old_state["param_groups"] == new_state["param_groups"]
    for key, state in old_state["state"].items():
        for name, value in state.items():
            assert torch.equal(value, new_state["state"][key][name])
    # Training continues identically from the restored state.
    torch.manual_seed(1)
    trained_with_optimizer(model, x, steps=1).step()
    torch.manual_seed(1)
    trained_with_optimizer(loaded, x, steps=1).step()
    for p, q in zip(model.parameters(), loaded.parameters(), strict=False):
        assert torch.equal(p, q)


def test_save_without_optimizer_and_build_from_config(tmp_path):
    model = MlpVAE(4, latent_dim=2)
    save_vae(tmp_path / "vae.pt", model)
    _loaded, checkpoint = load_vae(str(tmp_path / "vae.pt"))
    assert checkpoint["optimizer"] is None and checkpoint["extra"] is None
    rebuilt = build_vae("MlpVAE", model.config())
    assert rebuilt.config() == model.config()
    assert MlpVAE.from_config(model.config()).config() == model.config()


def test_load_errors(tmp_path):
    good = tmp_path / "good.pt"
    save_vae(good, MlpVAE(2, latent_dim=2, hidden_sizes=(8,)))
    data = good.read_bytes()

    with pytest.raises(FileNotFoundError, match=r"missing.pt does not exist"):
        load_vae(tmp_path / "missing.pt")

    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(
        ValueError, match=r"truncated.pt is not a sb3_skewfit VAE checkpoint " r"\(corrupt or truncated\)"
    ) as info:
        load_vae(truncated)
    assert "\n" not in str(info.value)

    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(np.random.bytes(2000))
    with pytest.raises(ValueError, match=r"garbage.pt is not a sb3_skewfit VAE checkpoint") as info:
        load_vae(garbage)
    assert "\n" not in str(info.value)

    other = tmp_path / "other.pt"
    torch.save({"format": "something/else", "weights": torch.zeros(2)}, other)
    with pytest.raises(ValueError, match=r"other.pt is not a sb3_skewfit VAE checkpoint: format"):
        load_vae(other)
    torch.save([1, 2, 3], other)
    with pytest.raises(ValueError, match="format 'list'"):
        load_vae(other)
    torch.save({"format": CHECKPOINT_FORMAT, "obj": np.float64(1.0)}, other)
    with pytest.raises(ValueError, match=r"other.pt is not a sb3_skewfit VAE checkpoint") as info:
        load_vae(other)
    assert "\n" not in str(info.value) and "\x1b" not in str(info.value)

    unknown = tmp_path / "unknown.pt"
    checkpoint = torch.load(good, weights_only=True)
    torch.save({**checkpoint, "class": "FancyVAE"}, unknown)
    with pytest.raises(ValueError, match=r"unknown.pt holds an unknown VAE class 'FancyVAE'"):
        load_vae(unknown)

    mismatched = tmp_path / "mismatched.pt"
    torch.save({**checkpoint, "config": {**checkpoint["config"], "latent_dim": 5}}, mismatched)
    with pytest.raises(ValueError, match=r"mismatched.pt: cannot rebuild MlpVAE"):
        load_vae(mismatched)


def test_save_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "vae.pt"
    model = MlpVAE(2, latent_dim=2, hidden_sizes=(8,))
    save_vae(path, model, extra={"version": 1})
    before = path.read_bytes()

    def crashing_save(obj, f, *args, **kwargs):
        f.write(b"half a checkpoint")
        raise RuntimeError("disk full")

    monkeypatch.setattr(checkpoint_module.torch, "save", crashing_save)
    with pytest.raises(RuntimeError, match="disk full"):
        save_vae(path, MlpVAE(2, latent_dim=2, hidden_sizes=(8,)), extra={"version": 2})
    monkeypatch.undo()

    assert path.read_bytes() == before
    assert load_vae(path)[1]["extra"] == {"version": 1}
    assert os.listdir(tmp_path) == ["vae.pt"]  # no temporary file left behind

    # Data that weights_only loading would refuse is rejected before anything is written.
    with pytest.raises(TypeError, match=r"checkpoint\['extra'\]\['bad'\] is a ndarray"):
        save_vae(path, model, extra={"bad": np.zeros(2)})
    with pytest.raises(TypeError, match=r"checkpoint\['extra'\]\['lr'\] is a float64"):
        save_vae(path, model, extra={"lr": np.float64(1e-3)})
    assert path.read_bytes() == before


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"latent_dim": 0}, "latent_dim"),
        ({"beta": -1.0}, "beta"),
        ({"decoder_std": 0.0}, "decoder_std"),
        ({"decoder_std": -0.1}, "decoder_std"),
        ({"input_dim": 0}, "input_dim"),
        ({"hidden_sizes": (400, 0)}, "hidden_sizes"),
        ({"input_low": [-1, -1]}, "input_low and input_high"),
        ({"input_low": [1, 1], "input_high": [1, 2]}, "input_high must be > input_low"),
        ({"input_low": [0, 0, 0], "input_high": 1}, "input_low"),
        ({"min_logvar": 3.0}, "min_logvar must be < max_logvar"),
    ],
)
def test_mlp_bad_params(kwargs, name):
    kwargs = {"input_dim": 2, **kwargs}
    with pytest.raises(ValueError, match=name):
        MlpVAE(**kwargs)


@pytest.mark.parametrize("kwargs, name", [({"latent_dim": 0}, "latent_dim"), ({"beta": -20.0}, "beta")])
def test_conv_bad_params(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ConvVAE(**kwargs)


def test_log_prob_bad_params():
    model = MlpVAE(2, latent_dim=2)
    x = np.zeros((3, 2), dtype=np.float32)
    with pytest.raises(ValueError, match=r"estimator must be one of \('iwae', 'elbo'\)"):
        model.log_prob(x, estimator="mean")
    with pytest.raises(ValueError, match="n_samples"):
        model.log_prob(x, n_samples=0)
    with pytest.raises(ValueError, match="chunk_size"):
        model.log_prob(x, chunk_size=0)
    with pytest.raises(ValueError, match=r"eps must have shape .* \(10, 3, 2\)"):
        model.log_prob(x, eps=torch.zeros(10, 4, 2))
    with pytest.raises(ValueError, match="unknown VAE class"):
        build_vae("NoSuchVAE", {})


def test_as_tensor():
    array = np.arange(6, dtype=np.float64).reshape(3, 2)
    tensor = as_tensor(array)
    assert tensor.dtype == torch.float32 and tensor.shape == (3, 2)
    assert as_tensor(np.zeros(2, np.uint8), dtype=None).dtype == torch.uint8
    assert as_tensor([[1, 2]]).dtype == torch.float32


def test_find_vae_checkpoint(tmp_path):
    """``<model>_vae.pt`` beside the model first, else the folder's ``vae.pt``; none: an error or None."""
    model = tmp_path / "rl_model_200_steps.zip"
    with pytest.raises(FileNotFoundError, match=r"no VAE checkpoint .* beside .*rl_model_200_steps.zip"):
        find_vae_checkpoint(str(model))
    assert find_vae_checkpoint(str(model), required=False) is None
    (tmp_path / "vae.pt").write_bytes(b"")
    assert find_vae_checkpoint(str(model)) == str(tmp_path / "vae.pt")
    (tmp_path / "rl_model_200_steps_vae.pt").write_bytes(b"")
    assert find_vae_checkpoint(str(model)) == str(tmp_path / "rl_model_200_steps_vae.pt")
    assert find_vae_checkpoint(str(tmp_path / "rl_model_200_steps"), required=False) == str(
        tmp_path / "rl_model_200_steps_vae.pt"
    )
