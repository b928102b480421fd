"""MotionDuetPipeline: batched with lengths, save_pretrained -> from_pretrained bit-exact, .to(dtype), the output
dataclass, guidance per call, warnings and clear errors."""
import dataclasses
import json
import warnings

import numpy as np
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.pipeline import MotionDuetOutput, MotionDuetPipeline, weights_hash


def _pipe(text=None, **den):
    torch.manual_seed(0)
    over = {"denoiser": den} if den else {}
    if text:
        over["text"] = text
    cfg = config.load("smoke", over or None)
    mean, std = np.linspace(-1, 1, 263).astype(np.float32), np.linspace(0.5, 2, 263).astype(np.float32)
    return MotionDuetPipeline.from_config(cfg, mean, std), cfg


@pytest.mark.parametrize("mode", ["none", "cfg", "auto"])
def test_batched_with_lengths(mode):
    pipe, cfg = _pipe()
    c = cfg.denoiser
    text, video = torch.randn(3, c.text_dim), torch.randn(3, c.video_tokens, c.video_dim)
    out = pipe(text, [20, 12, 8], video=video, mode=mode, progress=False)
    assert isinstance(out, MotionDuetOutput) and out.texts is None
    assert out.features.shape == (3, 20, 263) and out.joints.shape == (3, 20, 22, 3)
    assert out["features"] is out.features and out.lengths.tolist() == [20, 12, 8]     # dict-style access kept
    assert out.features[1, 12:].abs().max() == 0 and out.features[2, 8:].abs().max() == 0
    assert torch.isfinite(out.features).all() and torch.isfinite(out.joints).all()
    again = pipe(text, [20, 12, 8], video=video, mode=mode, progress=False)       # seeded: reproducible
    assert torch.equal(out.features, again.features)
    with pytest.raises(KeyError):
        out["nothing"]


def test_text_only_and_video_differ():
    pipe, cfg = _pipe()
    c = cfg.denoiser
    text = torch.randn(2, c.text_dim)
    a = pipe(text, 10, progress=False, return_joints=False).features
    b = pipe(text, 10, video=torch.randn(2, c.video_tokens, c.video_dim), progress=False, return_joints=False).features
    assert a.shape == b.shape == (2, 10, 263) and not torch.allclose(a, b)


def test_texts_in_the_output_and_a_generator():
    pipe, _ = _pipe(text={"name": "hash"})
    texts = ["a person walks forward", "a man waves"]
    out = pipe(texts, 8, progress=False, return_joints=False)
    assert out.texts == texts
    gen = pipe(texts, 8, progress=False, return_joints=False, generator=torch.Generator(pipe.device).manual_seed(0))
    assert torch.equal(out.features, gen.features)                # seed=0 is a generator seeded 0 on pipe.device


@pytest.mark.parametrize("fusion", ["duet", "none"])
def test_save_load_bit_exact(tmp_path, fusion):
    pipe, cfg = _pipe(fusion=fusion)
    c = cfg.denoiser
    pipe.save_pretrained(tmp_path / "p")
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == [
        "README.md", "config.json", "denoiser.safetensors", "stats.safetensors", "vae.safetensors"]
    saved = json.loads((tmp_path / "p" / "config.json").read_text())
    assert saved["denoiser"]["fusion"] == fusion and saved["profile"] == "smoke" and saved["max_frames"] == 196
    back = MotionDuetPipeline.from_pretrained(tmp_path / "p")
    assert not hasattr(MotionDuetPipeline, "load") and not hasattr(MotionDuetPipeline, "save")   # one name each
    for a, b in ((pipe.vae, back.vae), (pipe.denoiser, back.denoiser)):
        sa, sb = a.state_dict(), b.state_dict()
        assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    assert np.array_equal(pipe.mean, back.mean) and np.array_equal(pipe.std, back.std)
    assert back.profile == "smoke" and back.source == tmp_path / "p"
    text, video = torch.randn(2, c.text_dim), torch.randn(2, c.video_tokens, c.video_dim)
    x = pipe(text, [9, 6], video=video, seed=3, progress=False, return_joints=False).features
    y = back(text, [9, 6], video=video, seed=3, progress=False, return_joints=False).features
    assert torch.equal(x, y)
    # saving again writes the same bytes (the weights hash is stable)
    h = weights_hash(tmp_path / "p")
    back.save_pretrained(tmp_path / "p")
    assert weights_hash(tmp_path / "p") == h


def test_model_card(tmp_path):
    pipe, _ = _pipe()
    card = {"data": "the embedded smoke data", "quality": {"FID": {"mean": 4.2168, "interval": 0.2072}},
            "quality_source": "results/x.json"}
    pipe.save_pretrained(tmp_path / "p", card=card)
    text = (tmp_path / "p" / "README.md").read_text()
    assert text.startswith("---\nlicense: mit")
    for piece in ("`smoke`", "the embedded smoke data", "| FID |", "4.217 ± 0.207", "results/x.json", "## Licence",
                  "MIT", "1..196 frames"):
        assert piece in text, piece
    back = MotionDuetPipeline.from_pretrained(tmp_path / "p")
    assert back.card["data"] == "the embedded smoke data"         # the card survives a round trip
    pipe2, _ = _pipe()
    pipe2.save_pretrained(tmp_path / "q")
    assert "No evaluation recorded" in (tmp_path / "q" / "README.md").read_text()


def test_float64_matches_float32():
    pipe, cfg = _pipe()
    c = cfg.denoiser
    text, video = torch.randn(2, c.text_dim), torch.randn(2, c.video_tokens, c.video_dim)
    a = pipe(text, [12, 7], video=video, mode="auto", seed=1, progress=False)
    assert pipe.to(torch.float64) is pipe and pipe.dtype == torch.float64
    assert all(p.dtype == torch.float64 for m in (pipe.vae, pipe.denoiser) for p in m.parameters())
    b = pipe(text, [12, 7], video=video, mode="auto", seed=1, progress=False)
    assert b.features.dtype == torch.float64 and b.joints.dtype == torch.float64
    torch.testing.assert_close(b.features.float(), a.features, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(b.joints.float(), a.joints, rtol=1e-4, atol=1e-4)
    assert not torch.equal(b.features.float(), a.features)        # it really ran in float64
    pipe.to(device="cpu", dtype=torch.float32)
    assert pipe.device == torch.device("cpu") and pipe.dtype == torch.float32
    with pytest.raises(ValueError, match="floating"):
        pipe.to(torch.int64)


def test_guidance_argument_leaves_the_pipeline_alone():
    pipe, cfg = _pipe()
    c = cfg.denoiser
    text, video = torch.randn(2, c.text_dim), torch.randn(2, c.video_tokens, c.video_dim)
    before = dataclasses.replace(pipe.guidance_cfg)
    none = pipe(text, 8, video=video, mode="none", progress=False, return_joints=False).features
    g = config.GuidanceConfig(mode="none")
    assert torch.equal(pipe(text, 8, video=video, guidance=g, progress=False, return_joints=False).features, none)
    strong = config.GuidanceConfig(mode="auto", omega=3.0, p=0.3)
    s = pipe(text, 8, video=video, guidance=strong, progress=False, return_joints=False).features
    d = pipe(text, 8, video=video, progress=False, return_joints=False).features        # the saved default
    assert not torch.equal(s, d) and not torch.equal(s, none)
    assert pipe.guidance_cfg == before
    with pytest.raises(ValueError, match="GuidanceConfig"):
        pipe(text, 8, guidance={"mode": "none"}, progress=False)


def test_warnings_for_cut_texts_and_long_lengths():
    pipe, _ = _pipe(text={"name": "hash", "max_tokens": 4})
    with pytest.warns(UserWarning, match=r"text 1 has 7 tokens; the text encoder reads only the first 4"):
        pipe(["a person walks", "a person walks forward then turns left"], 8, progress=False, return_joints=False)
    with pytest.warns(UserWarning, match=r"lengths \[200\] exceed the trained maximum of 196"):
        out = pipe(["walk"], 200, n_steps=1, progress=False, return_joints=False)
    assert out.features.shape == (1, 200, 263)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                            # short texts and lengths: no warning
        pipe(["a person walks"], 196, n_steps=1, progress=False, return_joints=False)


def test_bad_inputs(tmp_path):
    pipe, cfg = _pipe()
    c = cfg.denoiser
    t2 = torch.randn(2, c.text_dim)
    with pytest.raises(ValueError, match="non-empty"):
        pipe(["a person walks", " "], 10, progress=False)
    with pytest.raises(ValueError, match="lengths"):
        pipe(t2, [10, 10, 10], progress=False)
    with pytest.raises(ValueError, match=r"lengths\[1\]: expected a whole number of frames, got 7.5"):
        pipe(t2, [10, 7.5], progress=False)
    with pytest.raises(ValueError, match=r"lengths\[0\]: expected at least 1 frame, got 0"):
        pipe(t2, [0, 4], progress=False)
    with pytest.raises(ValueError, match="omega: expected a finite number >= 0"):
        pipe(t2, 10, omega=-0.5, progress=False)
    with pytest.raises(ValueError, match="guidance mode"):
        pipe(t2, 10, mode="bogus", progress=False)
    with pytest.raises(ValueError, match="video features"):
        pipe(t2, 10, video=torch.randn(2, 3, 5), progress=False)
    with pytest.raises(ValueError, match="NaN"):
        pipe(torch.full((2, c.text_dim), float("nan")), 10, progress=False)
    with pytest.raises(FileNotFoundError, match="config.json"):
        MotionDuetPipeline.from_pretrained(tmp_path / "nothing")


def test_progress_bar(capsys):
    pipe, cfg = _pipe()
    pipe(torch.randn(1, cfg.denoiser.text_dim), 8, progress=True, return_joints=False)
    assert "DDIM" in capsys.readouterr().err


def test_model_card_of_a_text_only_model_names_no_dash(tmp_path):
    """DASH acts only where there is video (losses.dash_acts): a fusion-none model's card must not claim it, even
    though its config keeps the profile's dash_loss; a model with video names its loss and weight."""
    pipe, cfg = _pipe(fusion="none")
    assert cfg.denoiser.dash_loss != "none" and cfg.denoiser.dash_weight > 0
    pipe.save_pretrained(tmp_path / "p")
    text = (tmp_path / "p" / "README.md").read_text()
    assert "fusion `none`, no DASH loss: text only, no video)" in text and "DASH loss `" not in text
    pipe, cfg = _pipe()
    pipe.save_pretrained(tmp_path / "q")
    text = (tmp_path / "q" / "README.md").read_text()
    assert f"DASH loss `{cfg.denoiser.dash_loss}` with weight {cfg.denoiser.dash_weight})" in text
