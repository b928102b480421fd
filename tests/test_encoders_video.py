"""Video encoder: shapes, tube masking, bad inputs, and agreement with transformers' VideoMAE."""
import numpy as np
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.encoders import hf
from motionduet_lite.encoders.masking import n_masked_per_frame, tube_mask
from motionduet_lite.encoders.pretrain import build_mae, patchify, unpatchify
from motionduet_lite.encoders.video import VideoViT, preprocess, sinusoid_table, unpreprocess

torch.manual_seed(0)


@pytest.fixture(scope="module")
def c():
    return config.load("smoke").video


def test_shapes(c):
    enc = VideoViT.from_config(c).eval()
    x = torch.randn(3, c.num_frames, 3, c.image_size, c.image_size)
    tv, h, w = enc.grid
    assert (tv, h, w) == (c.num_frames // c.tubelet_size, c.image_size // c.patch_size, c.image_size // c.patch_size)
    assert enc(x).shape == (3, tv * h * w, c.hidden_size)
    out = enc.encode(x)
    assert out.tokens.shape == (3, tv, c.hidden_size) and out.pooled.shape == (3, c.hidden_size)
    # equal-size tubelets: the mean over time steps of the space-pooled tokens is the VideoMAE mean pool
    torch.testing.assert_close(out.tokens.mean(1), out.pooled, atol=1e-5, rtol=1e-5)
    student = VideoViT.from_config(c, student=True)
    assert student.encode(x).tokens.shape == (3, tv, c.student_hidden_size)


def test_time_tokens_follow_time(c):
    """Without blocks, V_k depends on tubelet k alone: checks the (t, h, w) token order and the space pooling."""
    enc = VideoViT(c.image_size, c.patch_size, c.num_frames, c.tubelet_size, 16, num_layers=0, num_heads=2).eval()
    x = torch.randn(1, c.num_frames, 3, c.image_size, c.image_size)
    y = x.clone()
    y[:, 2:4] += 1.0                                                        # frames 2,3 = tubelet 1
    d = (enc.encode(y).tokens - enc.encode(x).tokens).abs().amax(-1)[0]
    assert d[1] > 1e-3 and torch.all(d[[0] + list(range(2, len(d)))] == 0)


def test_tube_mask_exact(c):
    grid = (4, 4, 4)
    m = tube_mask(16, grid, 0.9, torch.Generator().manual_seed(0))
    k = int(0.9 * 16)
    assert m.shape == (16, 64) and m.dtype == torch.bool
    per_step = m.view(16, 4, 16)
    assert torch.all(per_step.sum(-1) == k)                                  # exact count in every time step
    assert torch.all(per_step == per_step[:, :1])                            # same patches in every step: tubes
    assert len({tuple(r.tolist()) for r in per_step[:, 0]}) > 1              # differs between clips
    assert n_masked_per_frame(196, 0.9) == 176                               # VideoMAE 224 px: 176 of 196 hidden
    with pytest.raises(ValueError, match="ratio"):
        tube_mask(1, (2, 1, 1), 0.9)


def test_patchify_roundtrip(c):
    x = torch.randn(2, 8, 3, 32, 32)
    p = patchify(x, 2, 8)
    assert p.shape == (2, 4 * 4 * 4, 2 * 8 * 8, 3)
    torch.testing.assert_close(unpatchify(p, (4, 4, 4), 2, 8), x)


def test_preprocess_and_bad_inputs(c):
    video = np.random.default_rng(0).integers(0, 256, (4, c.num_frames, c.image_size, c.image_size, 3), np.uint8)
    px = preprocess(video, c.image_size, c.num_frames)
    assert px.shape == (4, c.num_frames, 3, c.image_size, c.image_size)
    torch.testing.assert_close(unpreprocess(px), torch.from_numpy(video).float() / 255, atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match=f"expected {c.num_frames} frames"):
        preprocess(video[:, :-1], c.image_size, c.num_frames)
    with pytest.raises(ValueError, match=f"{c.image_size}x{c.image_size}"):
        preprocess(video[:, :, :-2, :-2], c.image_size, c.num_frames)
    bad = video.astype(np.float32) / 255
    bad[0, 0, 0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        preprocess(bad)
    enc = VideoViT.from_config(c)
    with pytest.raises(ValueError, match="expected pixels shaped"):
        enc(px[:, :-2])
    with pytest.raises(ValueError, match="NaN"):
        enc(torch.full_like(px, float("nan")))


def test_sinusoid_table_matches_formula():
    t = sinusoid_table(10, 6).double()
    p, j = 7, 3
    assert abs(t[p, j] - np.cos(p / 10000 ** (2 * (j // 2) / 6))) < 1e-6
    assert abs(t[p, 2] - np.sin(p / 10000 ** (2 / 6))) < 1e-6


# ---------- Hugging Face equivalence ----------
transformers = pytest.importorskip("transformers")


def _hf_config(**kw):
    base = dict(image_size=32, patch_size=8, num_channels=3, num_frames=4, tubelet_size=2, hidden_size=32,
                num_hidden_layers=2, num_attention_heads=4, intermediate_size=48, decoder_hidden_size=16,
                decoder_num_hidden_layers=2, decoder_num_attention_heads=2, decoder_intermediate_size=24)
    base.update(kw)
    return transformers.VideoMAEConfig(**base)


def _randomise(model):
    # HF initialises biases and LayerNorms to 0/1; perturb everything so each weight's mapping matters.
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.05 * torch.randn_like(p))
    return model


def _as_4x(sd):
    """Spell a 5.x state dict with the transformers 4.x names (q_bias / v_bias)."""
    return {k.replace("attention.attention.query.bias", "attention.attention.q_bias")
             .replace("attention.attention.value.bias", "attention.attention.v_bias"): v for k, v in sd.items()}


@pytest.mark.parametrize("attn", ["sdpa", "eager"])
@pytest.mark.parametrize("mean_pooling", [True, False])
@pytest.mark.parametrize("names", ["5.x", "4.x"])
def test_hf_videomae_model_equivalence(mean_pooling, names, attn):
    torch.manual_seed(1)
    cfg = _hf_config(use_mean_pooling=mean_pooling)
    cfg._attn_implementation = attn           # eager: HF's own matmul-softmax path, not the fused kernel
    ref = _randomise(transformers.VideoMAEModel(cfg)).eval()
    sd = ref.state_dict() if names == "5.x" else _as_4x(ref.state_dict())
    if names == "4.x":
        assert any(k.endswith("q_bias") for k in sd) and not any(k.endswith("query.bias") for k in sd)
    ours = hf.encoder_from_hf(cfg.to_dict() if names == "5.x" else {**cfg.to_dict(), "qkv_bias": True}, sd).eval()
    x = torch.randn(2, 4, 3, 32, 32)
    with torch.no_grad():
        err = (ref(x).last_hidden_state - ours(x)).abs().max().item()
        mask = tube_mask(2, ours.grid, 0.75, torch.Generator().manual_seed(0))
        err_masked = (ref(x, bool_masked_pos=mask).last_hidden_state - ours(x, mask)).abs().max().item()
    assert err < 1e-5 and err_masked < 1e-5


def test_hf_pretraining_equivalence():
    torch.manual_seed(2)
    cfg = _hf_config()
    ref = _randomise(transformers.VideoMAEForPreTraining(cfg)).eval()
    for sd in (ref.state_dict(), _as_4x(ref.state_dict())):
        mae = hf.mae_from_hf(cfg, sd).eval()
        x = torch.randn(2, 4, 3, 32, 32)
        mask = tube_mask(2, mae.encoder.grid, 0.75, torch.Generator().manual_seed(3))
        with torch.no_grad():
            out = ref(x, bool_masked_pos=mask)
            assert (out.logits - mae(x, mask)).abs().max().item() < 1e-5     # same decoder, same token order
            assert abs(out.loss.item() - mae.loss(x, mask).item()) < 1e-5    # same per-patch normalised target


def test_hf_errors():
    cfg = _hf_config()
    ref = transformers.VideoMAEModel(cfg)
    with pytest.raises(ValueError, match="no decoder"):
        hf.mae_from_hf(cfg, ref.state_dict())
    with pytest.raises(ValueError, match="does not fit"):
        hf.encoder_from_hf(_hf_config(num_hidden_layers=3), ref.state_dict())


def test_delta_frames_read_motion_not_a_still_colouring(c, tmp_path):
    """video.frames=delta: the encoder reads each frame minus the clip's mean frame, so adding a still image (a
    background, a colouring that does not move) to every frame changes nothing, while moving pixels do; the
    choice travels with saved weights, and the MAE reconstructs what the encoder reads."""
    from dataclasses import replace

    from motionduet_lite.encoders import store
    d = replace(c, frames="delta")
    enc = VideoViT.from_config(d).eval()
    assert enc.arch["frames"] == "delta" and "frames" not in VideoViT.from_config(c).arch
    x = torch.randn(2, c.num_frames, 3, c.image_size, c.image_size)
    still = torch.randn(2, 1, 3, c.image_size, c.image_size)
    with torch.no_grad():
        torch.testing.assert_close(enc(x + still), enc(x), atol=1e-5, rtol=1e-5)
        assert not torch.allclose(enc(x), enc(x.roll(1, dims=1) * 2))
        rgb = VideoViT.from_config(c).eval()
        assert not torch.allclose(rgb(x + still), rgb(x))
    store.save_encoder(tmp_path / "e", enc)
    back = store.load_encoder(tmp_path / "e")
    assert back.frames == "delta"
    with torch.no_grad():
        torch.testing.assert_close(back(x), enc(x))
    mae = build_mae(d, enc)
    moving = mae.seen(x)
    assert moving.shape == x.shape and moving.min() >= -1 and torch.allclose(mae.seen(x + still), moving, atol=1e-5)
    with pytest.raises(ValueError, match="frames must be one of"):
        VideoViT(image_size=c.image_size, patch_size=c.patch_size, num_frames=c.num_frames, frames="flow")
    with pytest.raises(ValueError, match="video.frames"):
        config.load("smoke", ["video.frames=flow"])
