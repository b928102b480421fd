"""MLD denoiser: shapes, the layer-d hidden states for DASH, clear errors on bad input."""
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.models import Denoiser


def _den(**over):
    torch.manual_seed(0)
    c = config.load("smoke", {"denoiser": {"dropout": 0.0, **over}}).denoiser
    return Denoiser(c, (1, 32)).eval(), c


def test_shapes_and_hidden():
    den, c = _den()
    text, video = torch.randn(3, c.text_dim), torch.randn(3, c.video_tokens, c.video_dim)
    H, info = den.encode_condition(text, video)
    assert H.shape == (3, 2 * c.video_tokens, c.d_model)            # DUET: [R_DMM; R_fusion]
    z = torch.randn(3, 1, 32)
    eps, hidden = den(z, torch.tensor([0, 500, 999]), H, return_hidden=True)
    assert eps.shape == z.shape and hidden.shape == (3, c.d_model)
    assert torch.allclose(den(z, torch.tensor([0, 500, 999]), H), eps, atol=1e-6)
    assert torch.allclose(den(z, torch.tensor(7), H), den(z, torch.full((3,), 7), H), atol=1e-6)


def test_hidden_layer_is_selectable():
    den, c = _den(n_layers=3, dash_layer=1)
    H, _ = den.encode_condition(torch.randn(2, c.text_dim))
    z, t = torch.randn(2, 1, 32), torch.tensor([3, 4])
    h1 = den(z, t, H, return_hidden=True)[1]
    den.cfg.dash_layer = 3
    h3 = den(z, t, H, return_hidden=True)[1]
    assert not torch.allclose(h1, h3)
    with pytest.raises(ValueError, match="dash_layer"):
        Denoiser(config.load("smoke", {"denoiser": {"dash_layer": 9}}).denoiser, (1, 32))


def test_conditions_change_the_output():
    den, c = _den()
    z, t = torch.randn(2, 1, 32), torch.tensor([100, 100])
    text = torch.randn(2, c.text_dim)
    a = den(z, t, den.encode_condition(text)[0])
    b = den(z, t, den.encode_condition(text, torch.randn(2, c.video_tokens, c.video_dim))[0])
    assert not torch.allclose(a, b)


def test_bad_inputs():
    den, c = _den()
    H, _ = den.encode_condition(torch.randn(2, c.text_dim))
    with pytest.raises(ValueError, match="latent z_t"):
        den(torch.randn(2, 2, 32), torch.tensor([1, 2]), H)
    with pytest.raises(ValueError, match="condition H"):
        den(torch.randn(2, 1, 32), torch.tensor([1, 2]), H[:, :3])
    with pytest.raises(ValueError, match="condition H"):
        den(torch.randn(3, 1, 32), torch.tensor([1, 2, 3]), H)
    with pytest.raises(ValueError, match="timesteps"):
        den(torch.randn(2, 1, 32), torch.tensor([1, 2, 3]), H)
    with pytest.raises(ValueError, match="text features"):
        den.encode_condition(torch.randn(2, 10))
    with pytest.raises(ValueError, match="video features"):
        den.encode_condition(torch.randn(2, c.text_dim), torch.randn(2, c.video_tokens + 1, c.video_dim))
    z = torch.randn(2, 1, 32)
    z[1, 0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        den(z, torch.tensor([1, 2]), H)
    with pytest.raises(ValueError, match="NaN"):
        den.encode_condition(torch.full((2, c.text_dim), float("nan")))


def test_centred_video_input_ignores_what_stays_still_over_the_clip():
    """denoiser.video_input=centred: the fusion reads each clip's video tokens minus their mean over time, so a
    clip-wide offset (a look, on renders of many looks) changes nothing, while tokens that change over time do."""
    den, c = _den(video_input="centred")
    text = torch.randn(2, c.text_dim)
    video = torch.randn(2, c.video_tokens, c.video_dim)
    still = torch.randn(2, 1, c.video_dim)
    z, t = torch.randn(2, 1, 32), torch.tensor([100, 100])
    with torch.no_grad():
        a = den(z, t, den.encode_condition(text, video)[0])
        torch.testing.assert_close(den(z, t, den.encode_condition(text, video + still)[0]), a)
        assert not torch.allclose(den(z, t, den.encode_condition(text, video.flip(1) * 2)[0]), a)
        raw, _ = _den()
        assert not torch.allclose(raw(z, t, raw.encode_condition(text, video + still)[0]),
                                  raw(z, t, raw.encode_condition(text, video)[0]))
    with pytest.raises(ValueError, match="denoiser.video_input"):
        config.load("smoke", ["denoiser.video_input=mean"])
