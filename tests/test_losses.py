"""DASH: zero when aligned beyond the margins, positive otherwise, and its gradient reaches the denoiser."""
import pytest
import torch
import torch.nn.functional as F

from motionduet_lite import config
from motionduet_lite.diffusion import Diffusion
from motionduet_lite.losses import alignment_loss, dash_loss, denoiser_training_step, infonce_loss, pair_loss, token_loss
from motionduet_lite.models import Denoiser


def test_zero_when_aligned_beyond_margins():
    v = torch.randn(16, 32)
    out = dash_loss(v * 2.5, v, m_cos=0.2, m_pair=0.1)                  # same directions
    assert float(out["loss"]) == 0.0
    z = v + 0.01 * torch.randn(16, 32)                                   # nearly aligned: inside both margins
    assert float(dash_loss(z, v, 0.2, 0.1)["loss"]) == 0.0


def test_positive_when_misaligned():
    torch.manual_seed(0)
    v = torch.randn(16, 32)
    assert float(token_loss(-v, v, 0.2)) == pytest.approx(1.8)          # ReLU(1 - 0.2 - (-1))
    z = torch.randn(16, 32)
    out = dash_loss(z, v, 0.2, 0.1)
    assert out["token"] > 0 and out["pair"] > 0
    # a rotation keeps the pairwise structure (pair = 0) while breaking token alignment
    q, _ = torch.linalg.qr(torch.randn(32, 32))
    out = dash_loss(v @ q, v, 0.2, 0.1)
    assert float(out["pair"]) < 1e-6 and out["token"] > 0


def test_margin_is_a_hinge():
    v = F.normalize(torch.randn(1, 2), dim=-1)
    angle = torch.tensor(0.5)                                           # cos = 0.8776 > 0.8: inside margin 0.2
    rot = torch.stack([torch.stack([angle.cos(), -angle.sin()]), torch.stack([angle.sin(), angle.cos()])])
    z = v @ rot
    assert float(token_loss(z, v, 0.2)) == 0.0
    assert float(token_loss(z, v, 0.1)) == pytest.approx(0.9 - float(angle.cos()), abs=1e-5)


def test_infonce_prefers_matching_pairs():
    v = torch.randn(8, 16)
    assert infonce_loss(v, v) < infonce_loss(v[torch.randperm(8)], v)
    with pytest.raises(ValueError, match="same shape"):
        pair_loss(torch.randn(4, 3), torch.randn(5, 3), 0.1)


@pytest.mark.parametrize("kind", ["dash", "token", "infonce"])
def test_gradient_reaches_the_denoiser(kind):
    torch.manual_seed(0)
    cfg = config.load("smoke", {"denoiser": {"dash_loss": kind, "dash_weight": 1.0, "dash_layer": 1}})
    den = Denoiser(cfg.denoiser, (1, 32))
    c = cfg.denoiser
    batch = {"latent": torch.randn(8, 1, 32), "text": torch.randn(8, c.text_dim),
             "video": torch.randn(8, c.video_tokens, c.video_dim)}
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), batch, torch.Generator().manual_seed(0))
    assert float(out["dash"]) > 0
    out["loss"].backward()                                               # the full Eq. 18 loss trains
    assert den.dash_head[0].weight.grad.abs().sum() > 0
    # the alignment term alone must reach the layers up to d and the fusion module
    den.zero_grad()
    H, _ = den.encode_condition(batch["text"], batch["video"])
    _, hidden = den(batch["latent"], torch.full((8,), 500), H, return_hidden=True)
    alignment_loss(kind, den.dash_head(hidden), batch["video"].mean(1), c.m_cos, c.m_pair).backward()
    first_block = den.transformer.input_blocks[0]
    assert first_block.linear1.weight.grad.abs().sum() > 0
    assert den.latent_in.weight.grad.abs().sum() > 0
    assert den.fusion.proj.video.weight.grad.abs().sum() > 0
    assert den.transformer.output_blocks[0].linear1.weight.grad is None or \
        den.transformer.output_blocks[0].linear1.weight.grad.abs().sum() == 0   # beyond layer d: untouched


def test_baseline_has_no_dash_and_text_only_batches_work():
    cfg = config.load("smoke", {"denoiser": {"fusion": "none"}})
    den = Denoiser(cfg.denoiser, (1, 32))
    c = cfg.denoiser
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), {"latent": torch.randn(4, 1, 32),
                                 "text": torch.randn(4, c.text_dim), "video": torch.randn(4, c.video_tokens, c.video_dim)})
    assert float(out["dash"]) == 0.0 and torch.equal(out["loss"].detach(), out["mld"])
    cfg = config.load("smoke")
    den = Denoiser(cfg.denoiser, (1, 32))
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), {"latent": torch.randn(4, 1, 32),
                                 "text": torch.randn(4, cfg.denoiser.text_dim)})
    assert torch.isfinite(out["loss"]) and float(out["dash"]) == 0.0


def _collinear_views(N=64, V=4, D=24, seed=0):
    """Clip features like the lite encoder's: one shared direction holds most of the energy."""
    g = torch.Generator().manual_seed(seed)
    shared = 5.0 * torch.randn(D, generator=g)
    clip = torch.randn(N, 1, D, generator=g)
    return shared + clip + 0.3 * torch.randn(N, V, D, generator=g)


def test_video_statistics_centre_whiten_and_margins_from_the_spread():
    from motionduet_lite.losses import video_statistics
    views = _collinear_views()
    paper = video_statistics(views, "paper")
    assert paper["raw_pairwise_cos"] > 0.9 and paper["mean_energy"] > 0.9
    assert torch.count_nonzero(paper["center"]) == 0
    cen = video_statistics(views, "centred")
    assert torch.allclose(cen["center"], views.reshape(-1, 24).mean(0), atol=1e-5)
    # views of one clip agree to about 1 / (1 + 0.3^2) after centring: the margin is that gap, not 0.2
    assert 0.03 < cen["m_cos"] < 0.2 and 0.0 < cen["m_pair"] < 0.3
    wh = video_statistics(views, "whitened")
    f = (views.reshape(-1, 24) - wh["center"]) @ wh["whiten"]
    assert torch.allclose(torch.cov(f.T), torch.eye(24), atol=0.05)
    unrelated = torch.randn(64, 4, 24, generator=torch.Generator().manual_seed(5))   # views that do not agree
    assert video_statistics(unrelated, "centred")["m_cos"] == 0.9                    # capped: the term still binds
    with pytest.raises(ValueError, match="dash_reading"):
        video_statistics(views, "rotated")
    with pytest.raises(ValueError, match="views"):
        video_statistics(views[:, :1], "centred")


def test_a_constant_head_meets_the_paper_margins_but_not_the_centred_ones():
    from motionduet_lite.losses import video_statistics
    views = _collinear_views()
    v = views[:, 0]
    const = v.mean(0, keepdim=True).expand_as(v)
    assert float(token_loss(const, v, 0.2)) == 0.0                      # the paper's reading: met by a constant
    st = video_statistics(views, "centred")
    vc = v - st["center"]
    const_c = vc.mean(0, keepdim=True).expand_as(vc) + 1e-6
    assert float(token_loss(const_c, vc, st["m_cos"])) > 0.5
    assert float(token_loss(views[:, 1] - st["center"], vc, st["m_cos"])) < 0.1   # another view nearly meets it


def _dash_den(reading, **over):
    torch.manual_seed(0)
    cfg = config.load("smoke", {"denoiser": {"dash_weight": 1.0, "dash_layer": 1, "dash_reading": reading, **over}})
    return Denoiser(cfg.denoiser, (1, 32)), cfg


def test_new_readings_skip_fully_dropped_conditions_and_report_the_share():
    outs = {}
    for reading in ("paper", "centred"):
        den, cfg = _dash_den(reading, cond_drop=1.0)                    # every condition dropped
        c = cfg.denoiser
        batch = {"latent": torch.randn(8, 1, 32), "text": torch.randn(8, c.text_dim),
                 "video": torch.randn(8, c.video_tokens, c.video_dim)}
        outs[reading] = denoiser_training_step(den, Diffusion(cfg.diffusion), batch, torch.Generator().manual_seed(0))
    assert float(outs["paper"]["dash"]) > 0 and float(outs["centred"]["dash"]) == 0.0
    p = outs["paper"]
    assert torch.allclose(p["dash_share"], p["dash"] / p["loss"].detach())
    assert float(outs["centred"]["dash_share"]) == 0.0


def test_dash_target_uses_the_stored_statistics_and_every_buffer_is_required():
    den, cfg = _dash_den("whitened")
    Dv = cfg.denoiser.video_dim
    v = torch.randn(5, Dv)
    center, whiten = torch.randn(Dv), 2 * torch.eye(Dv)
    den.set_dash_stats(center, whiten)
    assert torch.allclose(den.dash_target(v), 2 * (v - center))
    paper, _ = _dash_den("paper")
    assert torch.equal(paper.dash_target(v), v)
    old = {k: t for k, t in den.state_dict().items() if not k.startswith("dash_center") and k != "dash_whiten"}
    with pytest.raises(RuntimeError, match="dash_whiten"):              # no back-fill: convert-weights adds them
        paper.load_state_dict(old)
    fresh, _ = _dash_den("whitened")
    fresh.load_state_dict(den.state_dict())
    assert torch.equal(fresh.dash_center, center)


def test_dash_report_on_held_out_clips():
    from motionduet_lite.losses import dash_report
    den, cfg = _dash_den("centred")
    c = cfg.denoiser
    g = torch.Generator().manual_seed(1)
    rep = dash_report(den, Diffusion(cfg.diffusion), torch.randn(6, 1, 32, generator=g),
                      torch.randn(6, c.text_dim, generator=g), torch.randn(6, c.video_tokens, c.video_dim, generator=g),
                      timesteps=(10, 500))
    assert rep["token"] > 0 and rep["pair"] >= 0 and rep["constant_head_token"] > 0
    assert rep["reading"] == "centred" and rep["n"] == 6 and den.training                 # mode restored


def test_view_centring_removes_what_the_cameras_add():
    from motionduet_lite.losses import video_statistics
    g = torch.Generator().manual_seed(2)
    camera = 4.0 * torch.randn(1, 4, 24, generator=g)                  # each camera adds its own offset
    views = 5.0 * torch.randn(24, generator=g) + camera + torch.randn(64, 1, 24, generator=g) \
        + 0.3 * torch.randn(64, 4, 24, generator=g)
    glob, per = video_statistics(views, "centred"), video_statistics(views, "view_centred")
    assert per["view_cos"] > 0.8 > glob["view_cos"]                     # the motion is what is left
    assert abs(per["other_clip_cos"]) < 0.1 and per["view_center"].shape == (4, 24)
    den, cfg = _dash_den("view_centred")
    Dv = cfg.denoiser.video_dim
    centres = torch.randn(4, Dv)
    den.set_dash_stats(torch.zeros(Dv), torch.eye(Dv), centres)
    v = torch.randn(3, Dv)
    assert torch.allclose(den.dash_target(v, torch.tensor([0, 3, 3])), v - centres[[0, 3, 3]])
    with pytest.raises(ValueError, match="camera index"):
        den.dash_target(v)
    fresh, _ = _dash_den("view_centred")
    fresh.load_state_dict(den.state_dict())                             # the number of cameras comes with them
    assert torch.equal(fresh.dash_view_center, centres)
    c = cfg.denoiser
    batch = {"latent": torch.randn(8, 1, 32), "text": torch.randn(8, c.text_dim),
             "video": torch.randn(8, c.video_tokens, Dv), "video_view": torch.randint(0, 4, (8,))}
    out = denoiser_training_step(den, Diffusion(cfg.diffusion), batch, torch.Generator().manual_seed(0))
    assert float(out["dash"]) > 0


def test_config_choices_match_the_code():
    from motionduet_lite.guidance import PERTURB_AT
    from motionduet_lite.losses import DASH_READINGS
    from motionduet_lite.models.vae import KL_REDUCTIONS, PRECISIONS
    assert config.CHOICES["denoiser.dash_reading"] == DASH_READINGS
    assert config.CHOICES["guidance.perturb_at"] == PERTURB_AT
    assert config.CHOICES["vae.kl_reduction"] == KL_REDUCTIONS and config.CHOICES["vae.precision"] == PRECISIONS
    with pytest.raises(ValueError, match="dash_reading"):
        config.load("lite", ["denoiser.dash_reading=centered"])
