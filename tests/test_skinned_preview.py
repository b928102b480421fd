"""The skinned body for any motion (render/preview.py) through the render stage's own code, and where it is
drawn: viz.body_animation / body_gallery and `generate --out x.gif --body skinned` (headless EGL, llvmpipe)."""
import json

import numpy as np
import pytest
import torch
from PIL import Image

from motionduet_lite import cli, config, viz
from motionduet_lite import skeleton as sk
from motionduet_lite.pipeline import MotionDuetPipeline
from motionduet_lite.render import job, preview
from motionduet_lite.render.renderer import BACKGROUND


def walking(T=6):
    j = np.repeat(sk.rest_pose()[None], T, axis=0)
    t = np.arange(T) / 20.0
    j[:, :, 2] += 1.2 * t[:, None]
    j[:, [18, 20], 2] += 0.3 * np.sin(2 * np.pi * 2 * t)[:, None]
    return j


def test_body_frames_are_the_render_stages_pixels():
    j = walking(6)
    frames = preview.body_frames(j, frames=[0, 2, 5], resolution=32, views=("east", "south"))
    assert frames.shape == (3, 32, 64, 3) and frames.dtype == np.uint8        # views side by side
    bg = np.round(np.array(BACKGROUND) * 255)
    assert (np.abs(frames.astype(int) - bg).sum(-1) > 30).mean() > 0.1        # a body and a floor, not an empty frame
    # the same pixels as the render stage's render_motion with the same settings
    body, weights = preview.body_and_weights()
    with preview.BodyPreview(32, ("east", "south")) as p:
        cfg = preview.preview_config(32, ("east", "south"), n_frames=3)
        ref, idx = job.render_motion(j[[0, 2, 5]], None, {"cfg": cfg, "body": body, "weights": weights,
                                                           "renderer": p.renderer})
    assert idx.tolist() == [0, 1, 2]
    np.testing.assert_array_equal(frames, np.concatenate(list(ref), axis=2))
    assert np.abs(frames[0].astype(int) - frames[2]).sum() > 0                  # the arm moved
    with pytest.raises(ValueError, match="frames"):
        preview.body_frames(j, frames=[0, 6], resolution=16)


def test_body_animation_and_gallery(tmp_path):
    anim = viz.body_animation(walking(8), "a person walks forward", max_frames=4, resolution=32, size=1.5, dpi=40)
    assert anim.n_frames == 4 and anim.fps == pytest.approx(10.0)
    with Image.open(viz.save(anim, tmp_path / "body.gif")) as im:
        assert im.n_frames == 4
    g = viz.body_gallery([walking(6), walking(3)], ["long", "short"], ncols=2, max_frames=None, resolution=24,
                         panel=1.0, dpi=40)
    assert g.n_frames == 6
    with Image.open(viz.save(g, tmp_path / "gallery.gif")) as im:
        assert im.n_frames == 6 and im.size[0] > im.size[1]


def test_generate_draws_the_skinned_body(tmp_path):
    torch.manual_seed(0)
    cfg = config.load("smoke", {"text": {"name": "hash"}})
    mean, std = np.linspace(-0.1, 0.1, 263).astype(np.float32), np.full(263, 0.05, np.float32)
    MotionDuetPipeline.from_config(cfg, mean, std).save_pretrained(tmp_path / "pipe")
    base = ["generate", "--weights", str(tmp_path / "pipe"), "--text", "a person walks", "--length", "6",
            "--steps", "2"]
    assert cli.main(base + ["--out", str(tmp_path / "stick.gif")]) == 0
    assert cli.main(base + ["--body", "skinned", "--out", str(tmp_path / "body.gif")]) == 0
    side = json.loads((tmp_path / "body.gif.json").read_text())
    assert side["body"] == "skinned" and json.loads((tmp_path / "stick.gif.json").read_text())["body"] == "stick"
    with Image.open(tmp_path / "body.gif") as body, Image.open(tmp_path / "stick.gif") as stick:
        assert body.n_frames == stick.n_frames == 6
        assert body.size[0] > stick.size[0]                                   # the body's views beside the stick
        frame = np.asarray(body.convert("RGB")).astype(int)
    dark = np.round(np.array(BACKGROUND) * 255)
    assert (np.abs(frame - dark).sum(-1) < 20).mean() > 0.1                   # the render's background is there


def test_skinned_body_needs_an_animation(tmp_path, capsys):
    out = tmp_path / "walk.bvh"
    assert cli.main(["generate", "--weights", str(tmp_path / "none"), "--text", "x", "--body", "skinned",
                     "--out", str(out)]) == 2
    assert "--body skinned: draws .gif or .mp4 animations only" in capsys.readouterr().err
    assert not out.exists()


def test_gallery_body_gif_is_checked_before_any_generation(tmp_path, capsys):
    assert cli.main(["study", "gallery", "--profile", "smoke", "--body-gif", str(tmp_path / "g.png"),
                     "--out", str(tmp_path / "g.json")]) == 2
    assert "draws .gif or .mp4 animations only, got --body-gif" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
