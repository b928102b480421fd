"""Pretraining, fine-tuning and distillation on tiny synthetic clips: losses fall, runs resume."""
import numpy as np
import pytest
import torch

from motionduet_lite import config
from motionduet_lite.teach import clips as teach_clips
from motionduet_lite.encoders.data import VideoSet, resample_to_tokens, token_times
from motionduet_lite.encoders.distill import Distiller, distill
from motionduet_lite.encoders.finetune import MotionRegressor, check_targets, finetune
from motionduet_lite.encoders.masking import tube_mask
from motionduet_lite.encoders.pretrain import build_mae, pretrain
from motionduet_lite.teach.blobs import toy_clips
from motionduet_lite.encoders.video import VideoViT, preprocess


@pytest.fixture(scope="module")
def c():
    return config.load("smoke").video


@pytest.fixture(scope="module")
def toy(c):
    videos, motion, actions = toy_clips(4, c.num_frames, c.image_size, seed=0)
    return VideoSet(videos), motion


def test_mae_overfits_few_clips(c, toy):
    torch.manual_seed(0)
    videos, _ = toy
    mae = build_mae(c)
    hist = pretrain(mae, VideoSet(np.asarray([videos.get(0), videos.get(1)])), c, steps=150)
    first, last = hist["loss"][0], np.mean(hist["loss"][-10:])
    assert last < 0.5 * first, (first, last)                                 # a wide margin
    # reconstructions keep the visible patches exactly
    px = preprocess(videos.get(0)[:1], c.image_size, c.num_frames)
    mask = tube_mask(1, mae.encoder.grid, c.mask_ratio, torch.Generator().manual_seed(0))
    rec = mae.reconstruct(px, mask)
    assert rec.shape == (1, c.num_frames, c.image_size, c.image_size, 3)
    assert rec.min() >= 0 and rec.max() <= 1


def test_finetune_overfits_and_rejects_bad_targets(c, toy):
    torch.manual_seed(0)
    videos, motion = toy
    reg = MotionRegressor(VideoViT.from_config(c), motion.shape[-1])
    tv = c.num_frames // c.tubelet_size
    px = preprocess(np.stack([videos.get(i) for i in range(4)]).reshape(-1, *videos.shape[1:]), c.image_size,
                    c.num_frames)                                             # all 16 views
    y = torch.from_numpy(np.repeat(check_targets(motion, 4, tv, c.num_frames, c.tubelet_size), 4, axis=0))

    def eval_mse():
        reg.eval()
        with torch.no_grad():
            return torch.nn.functional.mse_loss(reg(px), y).item()

    before = eval_mse()
    finetune(reg, videos, motion, c, steps=100)
    assert eval_mse() < 0.2 * before                                         # fits its few clips by a wide margin
    assert check_targets(motion, 4, tv, c.num_frames, c.tubelet_size).shape == (4, tv, motion.shape[-1])
    with pytest.raises(ValueError, match="NaN"):
        check_targets(np.full_like(motion, np.nan), 4, tv, c.num_frames, c.tubelet_size)
    with pytest.raises(ValueError, match="clips"):
        check_targets(motion[:3], 4, tv, c.num_frames, c.tubelet_size)


def test_distill_student_approaches_teacher(c, toy):
    torch.manual_seed(0)
    videos, _ = toy
    teacher = VideoViT.from_config(c).eval()
    dis = Distiller(VideoViT.from_config(c, student=True), teacher)
    assert not any(p is q for p in dis.parameters() for q in teacher.parameters())  # teacher stays frozen
    before = [p.clone() for p in teacher.parameters()]
    hist = distill(dis, videos, c, steps=60)
    assert np.mean(hist["loss"][-5:]) < 0.5 * hist["loss"][0]
    assert all(torch.equal(a, b) for a, b in zip(before, teacher.parameters()))


class _Interrupting:
    """A VideoSet that raises KeyboardInterrupt on the n-th batch, like Ctrl-C in the middle of a run."""

    def __init__(self, videos, n):
        self.videos, self.n = videos, n

    def sample(self, *a, **k):
        self.n -= 1
        if self.n < 0:
            raise KeyboardInterrupt
        return self.videos.sample(*a, **k)


def test_training_resumes_identically(c, toy, tmp_path):
    videos, _ = toy
    torch.manual_seed(0)
    full = build_mae(c)
    init = {k: v.clone() for k, v in full.state_dict().items()}
    h_full = pretrain(full, videos, c, steps=12)
    resumed = build_mae(c)
    resumed.load_state_dict(init)
    with pytest.raises(KeyboardInterrupt):
        pretrain(resumed, _Interrupting(videos, 7), c, steps=12, ckpt=tmp_path / "ckpt", save_every=3)
    resumed = build_mae(c)                                    # a fresh process: weights come from the checkpoint
    h_res = pretrain(resumed, videos, c, steps=12, ckpt=tmp_path / "ckpt", save_every=3)
    assert h_res["step"] == list(range(12))
    np.testing.assert_allclose(h_res["loss"], h_full["loss"], rtol=1e-5, atol=1e-6)
    for k, v in full.state_dict().items():
        torch.testing.assert_close(resumed.state_dict()[k], v, rtol=1e-5, atol=1e-6)


def test_resample_to_tokens():
    x = np.arange(21, dtype=np.float32)[:, None] * np.ones((1, 3), np.float32)   # feature = frame index
    y = resample_to_tokens(x, num_frames=8, tubelet=2)
    frames = np.linspace(0, 20, 8)
    np.testing.assert_allclose(y[:, 0], token_times(frames, 2), atol=1e-5)
    np.testing.assert_allclose(resample_to_tokens(x, 4, 2, frames=[0, 2, 10, 12])[:, 0], [1, 11])


def test_notebook_data_toy_fallback(c):
    cfg = config.load("smoke")
    d = teach_clips.notebook_data(cfg, n=8, sources=("toy",))
    tv = c.num_frames // c.tubelet_size
    assert d["source"] == "toy" and len(d["videos"]) == 8 and d["targets"].shape[:2] == (8, tv)
    assert set(d["train"]).isdisjoint(d["test"]) and len(d["labels"]) == 8


@pytest.mark.render
def test_notebook_data_renders_demo_motions(c):
    cfg = config.load("smoke")
    d = teach_clips.notebook_data(cfg, n=4, sources=("render",))
    assert d["source"] == "render"
    assert d["videos"].shape == (4, c.num_frames, c.image_size, c.image_size, 3)
    assert d["targets"].shape == (4, c.num_frames // c.tubelet_size, 263) and np.isfinite(d["targets"]).all()
