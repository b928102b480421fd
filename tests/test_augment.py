"""encoders/augment.py: framing and colour augmentation of the encoders' training clips."""
import numpy as np
import pytest
import torch

from motionduet_lite import config as C
from motionduet_lite.encoders import augment as A


def _clips(b=3, f=4, s=16):
    rng = np.random.default_rng(0)
    x = np.zeros((b, f, s, s, 3), np.uint8)
    x[..., : s // 2, :, 0] = 200                                    # a red sky over a green floor
    x[..., s // 2:, :, 1] = 150
    x[:, :, 5:11, 7:9] = rng.integers(0, 255, 3, dtype=np.uint8)    # a small "body" in the middle
    return x


def test_none_only_converts_and_draws_nothing():
    x = _clips()
    rng = np.random.default_rng(1)
    out = A.augment(x, rng, "none")
    assert out.dtype == torch.float32 and torch.equal(out, torch.from_numpy(x).float() / 255.0)
    assert rng.uniform() == np.random.default_rng(1).uniform()       # the step's stream is untouched


def test_same_draw_same_frames_and_one_draw_per_clip():
    x = _clips()
    a = A.augment(x, np.random.default_rng(5), "scale+colour")
    b = A.augment(x, np.random.default_rng(5), "scale+colour")
    assert torch.equal(a, b) and a.shape == (3, 4, 16, 16, 3)
    assert 0.0 <= float(a.min()) and float(a.max()) <= 1.0
    for clip in a:                                                    # identical frames stay identical
        assert all(torch.allclose(clip[0], fr) for fr in clip[1:])
    assert not torch.allclose(a[0], a[1])


def test_scale_zooms_out_with_the_border_continued_and_colour_keeps_grey_grey(monkeypatch):
    x = _clips(b=1)
    monkeypatch.setattr(A, "_draws", lambda rng, n: {"scale": np.full(n, 0.5), "shift": np.zeros((n, 2)),
                                                     "hue": np.full(n, 1.0), "saturation": np.ones(n),
                                                     "brightness": np.zeros(n)})
    out = A.augment(x, np.random.default_rng(0), "scale")
    body = (torch.from_numpy(x[0, 0]).float() / 255 - out[0, 0]).abs().sum(-1)
    assert float(body[5:11, 7:9].mean()) > 0.1                        # the body shrank towards the middle
    assert torch.allclose(out[0, 0, 0], torch.tensor([200 / 255, 0, 0]).expand(16, 3), atol=1e-5)  # sky continued
    grey = np.full((1, 2, 8, 8, 3), 128, np.uint8)
    g = A.augment(grey, np.random.default_rng(0), "colour")
    assert torch.allclose(g, torch.full_like(g, 128 / 255), atol=1e-3)  # hue turns leave grey alone


def test_the_config_names_the_kinds():
    assert C.load("smoke", ["video.augment=scale+colour"]).video.augment == "scale+colour"
    with pytest.raises(ValueError, match="video.augment"):
        C.load("smoke", ["video.augment=flip"])
    with pytest.raises(ValueError, match="one of"):
        A.augment(_clips(), np.random.default_rng(0), "flip")
    from motionduet_lite import io as mio
    assert mio.config_hash(C.load("smoke").video) == mio.config_hash(C.load("smoke", ["video.augment=none"]).video)
    assert C.CHOICES["video.augment"] == A.AUGMENTS
