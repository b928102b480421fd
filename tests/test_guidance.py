"""CFG and auto-guidance: omega = 0 is the strong prediction, p = 0 makes weak = strong, one batched pass."""
import dataclasses

import pytest
import torch

from motionduet_lite import config
from motionduet_lite.guidance import combine, guided_prediction, make_prediction_fn, perturb
from motionduet_lite.losses import drop_conditions
from motionduet_lite.models import Denoiser


def _setup():
    torch.manual_seed(0)
    c = config.load("smoke", {"denoiser": {"dropout": 0.0}}).denoiser
    den = Denoiser(c, (1, 32)).eval()
    H, _ = den.encode_condition(torch.randn(4, c.text_dim), torch.randn(4, c.video_tokens, c.video_dim))
    return den, H, torch.randn(4, 1, 32), torch.tensor([981, 500, 21, 1])


@torch.no_grad()
@pytest.mark.parametrize("mode", ["cfg", "auto"])
def test_omega_zero_gives_strong(mode):
    den, H, z, t = _setup()
    strong = den(z, t, H)
    out = guided_prediction(den, z, t, H, mode, omega=0.0, H_null=den.null_condition(4))
    assert torch.equal(out, strong)
    assert torch.equal(combine(strong, torch.randn_like(strong), 0.0), strong)


@torch.no_grad()
@pytest.mark.parametrize("kind", ["dropout", "noise"])
def test_p_zero_makes_weak_equal_strong(kind):
    den, H, z, t = _setup()
    assert torch.equal(perturb(H, kind, 0.0), H)
    strong = den(z, t, H)
    assert torch.allclose(guided_prediction(den, z, t, H, "auto", omega=1.25, kind=kind, p=0.0), strong, atol=1e-5)


@torch.no_grad()
@pytest.mark.parametrize("mode,kind", [("auto", "dropout"), ("auto", "noise"), ("cfg", "dropout")])
def test_batched_equals_two_passes(mode, kind):
    den, H, z, t = _setup()
    H_null = den.null_condition(4)
    out = guided_prediction(den, z, t, H, mode, 1.25, kind, 0.1, H_null, torch.Generator().manual_seed(3))
    weak_H = H_null if mode == "cfg" else perturb(H, kind, 0.1, torch.Generator().manual_seed(3))
    strong, weak = den(z, t, H), den(z, t, weak_H)
    assert torch.allclose(out, 2.25 * strong - 1.25 * weak, atol=1e-4)
    assert not torch.allclose(out, strong, atol=1e-4)


def test_one_forward_pass_per_step():
    den, H, z, t = _setup()
    calls = []
    def model(zz, tt, hh):
        calls.append(zz.shape[0])
        return den(zz, tt, hh)
    for mode in ("auto", "cfg"):
        guided_prediction(model, z, t, H, mode, 1.0, H_null=den.null_condition(4))
    assert calls == [8, 8]
    with pytest.raises(ValueError, match="H_null"):
        guided_prediction(den, z, t, H, "cfg", 1.0)
    with pytest.raises(ValueError, match="mode"):
        guided_prediction(den, z, t, H, "classifier", 1.0)


def test_perturbations_have_the_stated_size():
    H = torch.randn(8, 16, 64) * 3
    g = torch.Generator().manual_seed(0)
    dropped = perturb(H, "dropout", 0.1, g)
    assert abs(float((dropped == 0).float().mean()) - 0.1) < 0.02
    noisy = perturb(H, "noise", 0.1, g)
    assert abs(float((noisy - H).std()) - 0.3) < 0.02           # 10% of the feature scale (std 3)
    with pytest.raises(ValueError, match="perturbation"):
        perturb(H, "blur", 0.1)


def test_condition_dropout_rates():
    text = torch.ones(4000, 3)
    t2, mask = drop_conditions(text, torch.ones(4000, dtype=torch.bool), 0.1, 0.2, torch.Generator().manual_seed(0))
    dropped_all = t2[:, 0] == 0
    assert abs(float(dropped_all.float().mean()) - 0.1) < 0.02
    assert not mask[dropped_all].any()                           # dropping the condition drops the video too
    assert abs(float((~mask).float().mean()) - (0.1 + 0.9 * 0.2)) < 0.03


@torch.no_grad()
@pytest.mark.parametrize("mode", ["none", "cfg", "auto"])
def test_make_prediction_fn_matches_guided_prediction(mode):
    den, H, z, t = _setup()
    g = config.load("smoke").guidance
    H_null = den.null_condition(4)
    omega = {"none": 0.0, "cfg": g.cfg_scale, "auto": g.omega}[mode]
    a = make_prediction_fn(den, H, g, H_null, torch.Generator().manual_seed(5), mode=mode)(z, t)   # cached tokens
    b = guided_prediction(den, z, t, H, mode, omega, g.perturb, g.p, H_null, torch.Generator().manual_seed(5))
    assert torch.allclose(a, b, atol=1e-5)
    plain = lambda zz, tt, hh: den(zz, tt, hh)                          # any model(z, t, H) works too
    c = make_prediction_fn(plain, H, g, H_null, torch.Generator().manual_seed(5), mode=mode)(z, t)
    assert torch.allclose(a, c, atol=1e-5)


def test_perturbing_the_condition_tokens_reaches_the_transformer():
    from motionduet_lite.guidance import prediction_gap, weak_tokens
    den, H, z, t = _setup()
    gaps = {at: prediction_gap(den, z, t, H, "dropout", 0.3, at=at) for at in ("H", "tokens")}
    assert gaps["tokens"]["H_change"] == 0.0 and gaps["H"]["H_change"] > 0.3
    for g in gaps.values():
        assert g["gap"] > 0 and g["token_change"] > 0
    # dropout on the tokens changes what the transformer reads by about sqrt(p / (1 - p))
    assert abs(gaps["tokens"]["token_change"] - (0.3 / 0.7) ** 0.5) < 0.2
    assert prediction_gap(den, z, t, H, "dropout", 0.0, at="tokens")["gap"] == 0.0
    null = prediction_gap(den, z, t, H, "null", at="H", H_null=den.null_condition(H.shape[0]))
    assert null["gap"] > 0
    cond = weak_tokens(den, H, "noise", 0.1, torch.Generator().manual_seed(0))
    assert cond.shape == (2 * H.shape[0], den.n_cond, den.cfg.d_model)


def test_make_prediction_fn_perturbs_where_told():
    from motionduet_lite.guidance import weak_tokens
    den, H, z, t = _setup()
    g = config.load("smoke").guidance
    at_tokens = dataclasses.replace(g, mode="auto", perturb="dropout", p=0.2, perturb_at="tokens")
    eps = make_prediction_fn(den, H, at_tokens, generator=torch.Generator().manual_seed(3))(z, t)
    cond = weak_tokens(den, H, "dropout", 0.2, torch.Generator().manual_seed(3))
    both = den(torch.cat([z, z]), torch.cat([t, t]), cond=cond)
    B = z.shape[0]
    assert torch.allclose(eps, combine(both[:B], both[B:], g.omega), atol=1e-6)
    at_H = make_prediction_fn(den, H, dataclasses.replace(at_tokens, perturb_at="H"),
                       generator=torch.Generator().manual_seed(3))(z, t)
    assert not torch.allclose(eps, at_H)
    with pytest.raises(ValueError, match="perturb_at"):
        make_prediction_fn(den, H, dataclasses.replace(at_tokens, perturb_at="middle"))
    with pytest.raises(ValueError, match="condition_tokens"):
        make_prediction_fn(lambda z_t, t_, H_: z_t, H, at_tokens)


@torch.no_grad()
def test_dual_cfg_separate_weights_and_equal_weights_give_eq4():
    from motionduet_lite.guidance import dual_cfg
    g = torch.Generator().manual_seed(7)
    joint, video, text, null = (torch.randn(3, 1, 8, generator=g) for _ in range(4))
    out = dual_cfg(joint, video, text, null, omega_v=0.5, omega_t=2.0)
    assert torch.allclose(out, null + 1.5 * (video - null) + 3.0 * (joint - video))
    # the two weights act separately: the video weight moves along (video - null), the text weight along (joint - video)
    assert torch.allclose(dual_cfg(joint, video, text, null, 1.5, 2.0) - out, video - null)
    assert torch.allclose(dual_cfg(joint, video, text, null, 0.5, 3.0) - out, joint - video)
    for omega in (0.0, 1.25, 6.5):                       # equal weights: Eq. 4, (1 + omega) joint - omega null
        assert torch.allclose(dual_cfg(joint, video, text, null, omega, omega), combine(joint, null, omega), atol=1e-6)
    ind = dual_cfg(joint, video, text, null, 0.5, 2.0, reading="independent")
    assert torch.allclose(ind, null + 1.5 * (video - null) + 3.0 * (text - null))
    with pytest.raises(ValueError, match="reading"):
        dual_cfg(joint, video, text, null, 1.0, 1.0, reading="both")


@torch.no_grad()
def test_make_dual_fn_on_the_denoiser_matches_separate_passes():
    from motionduet_lite.guidance import dual_conditions, make_dual_fn
    torch.manual_seed(0)
    c = config.load("smoke", {"denoiser": {"dropout": 0.0}}).denoiser
    den = Denoiser(c, (1, 32)).eval()
    text, video = torch.randn(4, c.text_dim), torch.randn(4, c.video_tokens, c.video_dim)
    conds = dual_conditions(den, text, video)
    assert conds.shape == (16, *den.cond_shape)
    z, t = torch.randn(4, 1, 32), torch.tensor([981, 500, 21, 1])
    joint, vid, txt, null = (den(z, t, h) for h in conds.chunk(4))
    assert torch.allclose(joint, den(z, t, den.encode_condition(text, video)[0]), atol=1e-5)
    assert torch.allclose(null, den(z, t, den.null_condition(4)), atol=1e-5)
    out = make_dual_fn(den, conds, omega_v=0.5, omega_t=2.0)(z, t)
    assert torch.allclose(out, null + 1.5 * (vid - null) + 3.0 * (joint - vid), atol=1e-4)
    eq4 = make_prediction_fn(den, conds[:4], config.GuidanceConfig(mode="cfg"), conds[12:], mode="cfg", omega=1.25)(z, t)
    assert torch.allclose(make_dual_fn(den, conds, 1.25, 1.25)(z, t), eq4, atol=1e-4)
    with pytest.raises(ValueError, match="4 groups"):
        make_dual_fn(den, conds[:6])
