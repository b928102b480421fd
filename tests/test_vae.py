"""MLD motion VAE: overfits one batch, respects padding, rejects bad input."""
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.models import MotionVAE, vae_training_step


def _vae(**over):
    torch.manual_seed(0)
    return MotionVAE(config.load("smoke", {"vae": {"dropout": 0.0, **over}}).vae)


@pytest.mark.parametrize("arch", ["cross_attention", "all_encoder", "film"])
def test_overfits_one_batch(arch):
    torch.set_num_threads(1)
    vae = _vae(decoder_arch=arch)
    g = torch.Generator().manual_seed(0)
    t = torch.arange(16).float()[None, :, None]                       # smooth per-sample curves, like motion
    x = torch.sin(torch.rand(4, 1, 263, generator=g) * 0.5 * t + torch.rand(4, 1, 263, generator=g) * 6.28)
    batch = {"motion": x, "lengths": torch.tensor([16, 12, 10, 8])}
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)
    first = None
    for step in range(120):                                           # no feature stats: no joint term
        out = vae_training_step(vae, batch, generator=torch.Generator().manual_seed(step))
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        first = float(out["rec"]) if first is None else first
    assert float(out["rec"]) < 0.1 * first, (first, float(out["rec"]))


@pytest.mark.parametrize("arch", ["cross_attention", "all_encoder", "film"])
def test_padding_is_masked(arch):
    vae = _vae(decoder_arch=arch).eval()
    x = torch.randn(2, 12, 263)
    lengths = torch.tensor([12, 7])
    mu1 = vae.encode(x, lengths, sample=False)[1]
    x2 = x.clone()
    x2[1, 7:] = 100.0                                    # garbage in the padded frames of sample 1
    mu2 = vae.encode(x2, lengths, sample=False)[1]
    assert torch.allclose(mu1, mu2, atol=1e-5)
    recon = vae.decode(mu1, lengths)
    assert recon.shape == (2, 12, 263) and recon[1, 7:].abs().max() == 0
    alone = vae.decode(mu1[1:], lengths[1:])                     # the padding of a batch changes nothing
    assert torch.allclose(alone, recon[1:, :7], atol=1e-5)


def test_decoder_arch_is_checked_and_every_field_counts_in_the_hash():
    from motionduet_lite import io as mio
    with pytest.raises(ValueError, match="decoder_arch"):
        config.load("smoke", ["vae.decoder_arch=unet"])
    lite = config.load("lite").vae
    assert lite.decoder_arch == "cross_attention"
    full = config.dataclasses.asdict(lite)
    # every field counts, except those added later (omit_default) while they hold their defaults
    later = mio.omit_default_fields(type(lite))
    assert set(later) == {"gait_weight", "restarts", "contact_weight"}
    assert mio.config_hash(lite) == mio.config_hash({k: v for k, v in full.items()
                                                     if not (k in later and v == later[k])})
    assert mio.config_hash(lite) != mio.config_hash(full)
    for k in ("decoder_arch", "finetune_balance"):                # no other field is left out of the hash
        assert mio.config_hash(lite) != mio.config_hash({x: v for x, v in full.items() if x != k})
    other = config.load("lite", ["vae.decoder_arch=all_encoder"]).vae
    assert mio.config_hash(other) != mio.config_hash(lite)


def test_latent_shape_configurable():
    vae = _vae(latent_tokens=3, latent_dim=16).eval()
    z, mu, logvar = vae.encode(torch.randn(2, 10, 263), torch.tensor([10, 5]))
    assert z.shape == mu.shape == logvar.shape == (2, 3, 16)
    assert vae.decode(z, torch.tensor([10, 5])).shape == (2, 10, 263)


def test_bad_inputs():
    vae = _vae().eval()
    with pytest.raises(ValueError, match="263"):
        vae.encode(torch.randn(2, 10, 100), torch.tensor([10, 10]))
    x = torch.randn(2, 10, 263)
    x[0, 3, 5] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        vae.encode(x, torch.tensor([10, 10]))
    with pytest.raises(ValueError, match="lengths"):
        vae.encode(torch.randn(2, 10, 263), torch.tensor([11, 10]))
    with pytest.raises(ValueError, match="latent"):
        vae.decode(torch.randn(2, 2, 32), torch.tensor([10, 10]))
    with pytest.raises(ValueError, match="odd"):
        MotionVAE(config.load("smoke", {"vae": {"n_layers": 4}}).vae)


def test_kl_mean_is_the_sum_over_the_latent_elements_divided_by_their_count():
    from motionduet_lite.models.vae import kl_divergence
    g = torch.Generator().manual_seed(0)
    mu, logvar = torch.randn(3, 2, 16, generator=g), torch.randn(3, 2, 16, generator=g) * 0.3
    mean, total = kl_divergence(mu, logvar, "mean"), kl_divergence(mu, logvar, "sum")
    assert torch.allclose(total, mean * 2 * 16)
    assert float(kl_divergence(torch.zeros(2, 1, 4), torch.zeros(2, 1, 4))) == 0.0     # q = prior
    with pytest.raises(ValueError, match="kl_reduction"):
        kl_divergence(mu, logvar, "max")


def test_kl_reduction_is_selectable_in_the_training_step():
    x, lengths = torch.randn(2, 10, 263), torch.tensor([10, 6])
    outs = {}
    for red in ("mean", "sum"):
        vae = _vae(kl_reduction=red, joint_weight=0.0)
        outs[red] = vae_training_step(vae, {"motion": x, "lengths": lengths}, torch.Generator().manual_seed(0))
    n, d = vae.latent_shape
    assert torch.allclose(outs["sum"]["kl"], outs["mean"]["kl"] * n * d, rtol=1e-5)
    assert torch.allclose(outs["mean"]["rec"], outs["sum"]["rec"])


def _real_features(T=24):
    """Features of a procedurally posed walk, normalised with their own stats (joints move, root travels)."""
    import numpy as np
    from motionduet_lite.features import joints_to_features
    from motionduet_lite.skeleton import rest_pose
    pose = rest_pose()
    t = np.arange(T + 1)[:, None, None]
    joints = pose[None] + np.array([0.0, 0.0, 0.04])[None, None] * t               # forward, 4 cm a frame
    joints = joints + 0.05 * np.sin(0.3 * t + np.arange(22)[None, :, None])         # limbs swing
    feats = joints_to_features(joints.astype(np.float32))
    mean, std = feats.mean(0), feats.std(0) + 0.1
    return torch.from_numpy((feats - mean) / std), torch.from_numpy(mean), torch.from_numpy(std)


def test_joint_loss_is_zero_on_identical_inputs_and_differentiable():
    from motionduet_lite.models.vae import joint_loss
    x, mean, std = _real_features()
    x = x[None].repeat(2, 1, 1)
    lengths = torch.tensor([x.shape[1], 10])
    assert float(joint_loss(x, x, lengths, mean, std)) == 0.0
    recon = (x + 0.1 * torch.randn_like(x)).requires_grad_(True)
    loss = joint_loss(recon, x, lengths, mean, std)
    assert float(loss) > 0
    loss.backward()
    assert torch.isfinite(recon.grad).all() and recon.grad.abs().sum() > 0
    assert recon.grad[1, 10:].abs().sum() == 0                                     # padded frames get none
    assert recon.grad[:, :, 0].abs().sum() > 0                                     # the root yaw velocity counts


def test_joint_term_uses_the_stored_feature_stats():
    x, mean, std = _real_features(16)
    batch = {"motion": x[None], "lengths": torch.tensor([x.shape[0]])}
    vae = _vae(joint_weight=1.0)
    vae.set_feature_stats(mean, std)
    out = vae_training_step(vae, batch, torch.Generator().manual_seed(0))
    assert float(out["joint"]) > 0
    assert torch.allclose(out["loss"], out["rec"] + vae.cfg.kl_weight * out["kl"] + out["joint"], rtol=1e-5)
    off = vae_training_step(_vae(joint_weight=0.0), batch, torch.Generator().manual_seed(0))
    assert float(off["joint"]) == 0.0
    with pytest.warns(UserWarning, match="no feature stats"):
        assert float(vae_training_step(_vae(joint_weight=1.0), batch)["joint"]) == 0.0
    given = vae_training_step(_vae(joint_weight=1.0), {**batch, "mean": mean, "std": std},
                              torch.Generator().manual_seed(0))
    assert torch.allclose(given["joint"], out["joint"])
    with pytest.raises(ValueError, match="shape"):
        vae.set_feature_stats(mean[:10], std)


def test_bf16_autocast_step_gives_a_close_finite_loss():
    x, lengths = torch.randn(2, 12, 263), torch.tensor([12, 8])
    fp = vae_training_step(_vae(), {"motion": x, "lengths": lengths}, torch.Generator().manual_seed(0))
    bf = vae_training_step(_vae(precision="bf16"), {"motion": x, "lengths": lengths}, torch.Generator().manual_seed(0))
    assert torch.isfinite(bf["loss"]) and abs(float(bf["loss"]) - float(fp["loss"])) < 0.05 * float(fp["loss"])
    with pytest.raises(ValueError, match="precision"):
        vae_training_step(_vae(precision="fp8"), {"motion": x, "lengths": lengths})


def test_latent_scale_round_trip_and_every_buffer_is_needed():
    vae = _vae().eval()
    g = torch.Generator().manual_seed(0)
    latents = 0.3 * torch.randn(200, *vae.latent_shape, generator=g)
    scale = vae.set_latent_scale(latents)
    assert abs(float(vae.to_diffusion(latents).std()) - 1.0) < 1e-5 and abs(scale - 1 / 0.3) < 0.3
    assert torch.allclose(vae.from_diffusion(vae.to_diffusion(latents)), latents, atol=1e-6)
    fresh = _vae()
    fresh.load_state_dict(vae.state_dict())                                        # saved with the weights
    assert float(fresh.latent_scale) == float(vae.latent_scale)
    old = {k: v for k, v in vae.state_dict().items() if k != "latent_scale"}
    with pytest.raises(RuntimeError, match="latent_scale"):                        # no buffer is filled in
        fresh.load_state_dict(old)


def test_pipeline_decodes_through_the_latent_scale_and_keeps_it(tmp_path):
    from motionduet_lite.pipeline import MotionDuetPipeline
    cfg = config.load("smoke")
    torch.manual_seed(0)
    pipe = MotionDuetPipeline.from_config(cfg)
    pipe.vae.latent_scale.fill_(4.0)
    c = cfg.denoiser
    out = pipe(torch.randn(2, c.text_dim), 12, n_steps=2, progress=False, return_joints=False, mode="none")
    with torch.no_grad():
        ref = pipe.vae.decode(out["latent"] / 4.0, out["lengths"])
    assert torch.allclose(out["features_norm"], ref, atol=1e-6)
    loaded = MotionDuetPipeline.from_pretrained(pipe.save_pretrained(tmp_path / "p"))
    assert float(loaded.vae.latent_scale) == 4.0


def test_posterior_noise_zero_trains_on_the_posterior_mean():
    x, lengths = torch.randn(2, 10, 263), torch.tensor([10, 6])
    det = _vae(posterior_noise=0.0)
    z, mu, _ = det.encode(x, lengths, generator=torch.Generator().manual_seed(0))
    assert torch.equal(z, mu)
    vae = _vae()
    z, mu, _ = vae.encode(x, lengths, generator=torch.Generator().manual_seed(0))
    assert not torch.allclose(z, mu)
    with pytest.raises(ValueError, match="posterior_noise"):
        config.load("smoke", ["vae.posterior_noise=2"])


def test_film_decoder_starts_as_cross_attention_and_then_modulates_the_queries():
    """film: a zero-initialised map, so a fresh film VAE with the cross-attention VAE's weights decodes alike."""
    torch.manual_seed(0)
    cfg = config.load("smoke", {"vae": {"dropout": 0.0}}).vae
    plain = MotionVAE(cfg).eval()
    film = MotionVAE(config.load("smoke", {"vae": {"dropout": 0.0, "decoder_arch": "film"}}).vae).eval()
    missing = film.load_state_dict(plain.state_dict(), strict=False).missing_keys
    assert sorted(missing) == ["film.bias", "film.weight"]
    z = torch.randn(2, *plain.latent_shape)
    lengths = torch.tensor([10, 6])
    assert torch.allclose(plain.decode(z, lengths), film.decode(z, lengths), atol=1e-6)
    with torch.no_grad():
        film.film.weight.normal_()
    assert not torch.allclose(plain.decode(z, lengths), film.decode(z, lengths), atol=1e-3)


def test_contact_term_is_zero_on_planted_feet_and_grows_with_their_slide():
    """contact_weight: the reconstructed feet's velocity on the source's contact frames (MDM's foot-contact term)."""
    import numpy as np

    from motionduet_lite.features import features_to_joints, joints_to_features
    from motionduet_lite.models.vae import contact_loss, vae_loss
    from motionduet_lite.synth import clips
    j, _ = clips.action_example("walk")
    f = torch.from_numpy(joints_to_features(j).astype(np.float32))[None]          # (1, T, 263)
    lengths = torch.tensor([f.shape[1]])
    src = features_to_joints(f, check=False)
    assert float(f[..., 259:263].gt(0.5).float().mean()) > 0.2                     # a walk plants its feet
    assert float(contact_loss(src, f, lengths)) < 0.05                           # the source's own feet rest
    slid = f.clone()
    slid[..., 1] += 0.05                                                          # root forward +1 m/s: feet slide
    assert float(contact_loss(features_to_joints(slid, check=False), f, lengths)) > 0.3
    mean, std = torch.zeros(263), torch.ones(263)
    z = torch.zeros(1, 1, 4)
    base = vae_loss(slid, f, lengths, z, z, 0.0, joint_weight=0.0, mean=mean, std=std)
    with_c = vae_loss(slid, f, lengths, z, z, 0.0, joint_weight=0.0, mean=mean, std=std, contact_weight=2.0)
    assert "contact" not in base and float(with_c["loss"] - base["loss"]) == pytest.approx(2 * float(with_c["contact"]))
    with pytest.raises(ValueError, match="contact_weight"):
        config.load("smoke", ["vae.contact_weight=-1"])
