"""Shipped video encoders: reused on their inputs (settings, sources, splits, data) when this run's renders are
within the pixel tolerance of theirs, copied whole, refused when their bytes are wrong; and the committed lite
encoders name the inputs they were trained on."""
import json
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import config, paths
from motionduet_lite import io as mio
from motionduet_lite.repro import shipped
from motionduet_lite.encoders import store
from motionduet_lite.encoders.video import VideoViT
from motionduet_lite.render import job
from motionduet_lite.render.job import videos_digest


@pytest.fixture()
def world(tmp_path):
    """A render folder with a manifest, a dataset folder with splits and stats, and three trained stages."""
    cfg = config.load("smoke")
    renders = tmp_path / "renders"
    renders.mkdir()
    (renders / "videos").mkdir()
    rng = np.random.default_rng(0)
    clips = {}
    for i in range(4):
        video = rng.integers(0, 256, (4, 2, 8, 8, 3), dtype=np.uint8)          # views, frames, H, W, RGB
        np.save(renders / "videos" / f"{i:06d}.npy", video)
        clips[f"{i:06d}"] = {"sha256": mio.sha256_file(renders / "videos" / f"{i:06d}.npy"),
                             "source_sha256": f"{i + 7:064x}"}
    mio.save_json(renders / "manifest.json", {"config": {}, "clips": clips})
    data = tmp_path / "data"
    data.mkdir()
    (data / "train.txt").write_text("000000\n000001\n000002\n")
    (data / "test.txt").write_text("000003\n")
    np.save(data / "Mean.npy", np.zeros(263, np.float32))
    np.save(data / "Std.npy", np.ones(263, np.float32))
    out = tmp_path / "trained"
    for stage in store.STAGES:
        enc = VideoViT(cfg.video.image_size, cfg.video.patch_size, cfg.video.num_frames, cfg.video.tubelet_size,
                       16, num_layers=1, num_heads=2)
        store.save_encoder(out / stage, enc, {"stage": stage, "seconds": 1.5})
    return cfg, renders, data, out, tmp_path / "weights"


def test_digest_follows_every_clip(world):
    cfg, renders, data, out, dest = world
    d0 = videos_digest(renders)
    assert d0["clips"] == 4 and len(d0["digest"]) == 64
    m = mio.load_json(renders / "manifest.json")
    m["clips"]["000002"]["sha256"] = "f" * 64
    mio.save_json(renders / "manifest.json", m)
    assert videos_digest(renders)["digest"] != d0["digest"]
    assert videos_digest(renders.parent / "none") is None


def test_ship_find_restore(world):
    cfg, renders, data, out, dest = world
    shipped.ship(cfg, out, renders, data, dest)
    meta = mio.load_json(dest / shipped.MARK)
    assert set(meta["inputs"]) == {"video", "render", "sources", "splits", "data"}
    assert meta["seconds"]["finetuned"] == 1.5 and meta["renders"]["digest"] == videos_digest(renders)["digest"]
    assert (dest / shipped.LISTING).is_file() and (dest / shipped.REFERENCE).is_file()
    source, why = shipped.find(cfg, renders, data, dest)
    assert source == dest and why == ""
    cache = out.parent / "cache"
    assert shipped.restore(source, cache) == list(store.STAGES)
    for stage in store.STAGES:
        assert shipped.is_shipped(cache / stage) and store.is_done(cache / stage)
        assert (cache / stage / "model.safetensors").read_bytes() == (out / stage / "model.safetensors").read_bytes()
    assert shipped.restore(source, cache) == []                   # done stages are left alone
    with pytest.raises(ValueError, match="copied from shipped weights"):
        shipped.ship(cfg, cache, renders, data, out.parent / "again")


@pytest.mark.parametrize("change, field", [("video", "video"), ("sources", "sources"), ("render", "render"),
                                           ("split", "data")])
def test_other_inputs_train_here(world, change, field):
    cfg, renders, data, out, dest = world
    shipped.ship(cfg, out, renders, data, dest)
    if change == "video":
        cfg = config.load("smoke", ["video.lr=0.5"])
    elif change == "sources":
        m = mio.load_json(renders / "manifest.json")
        m["clips"]["000001"]["source_sha256"] = "0" * 64
        mio.save_json(renders / "manifest.json", m)
    elif change == "render":
        cfg = config.load("smoke", ["render.camera_height=1.2"])
    else:
        (data / "train.txt").write_text("000000\n000001\n")
    source, why = shipped.find(cfg, renders, data, dest)
    assert source is None and field in why and "differ" in why


def _touch_pixels(renders, n_values: int, clip: str = "000002"):
    """Change n_values pixel values of one clip's video (as another processor's rounding would) and its hash."""
    f = renders / "videos" / f"{clip}.npy"
    v = np.load(f, allow_pickle=False)
    flat = v.reshape(-1)
    flat[:n_values] = 255 - flat[:n_values]
    np.save(f, v)
    m = mio.load_json(renders / "manifest.json")
    m["clips"][clip]["sha256"] = mio.sha256_file(f)
    mio.save_json(renders / "manifest.json", m)


def test_renders_within_the_tolerance_reuse_and_beyond_it_train(world):
    cfg, renders, data, out, dest = world
    shipped.ship(cfg, out, renders, data, dest)
    same = shipped.render_check(renders, dest)
    assert same["same_bytes"] and same["within_tolerance"] and same["reference"]["pixel_share"] == 0
    _touch_pixels(renders, 1)                                    # 1 of 4 x 1,536 values: 1.6e-4, inside 1e-3
    check = shipped.render_check(renders, dest)
    assert not check["same_bytes"] and check["clips"]["differing"] == 1 and check["clips"]["differing_ids"] == ["000002"]
    assert 0 < check["reference"]["pixel_share"] <= shipped.PIXEL_TOLERANCE and check["within_tolerance"]
    assert shipped.find(cfg, renders, data, dest) == (dest, "")
    _touch_pixels(renders, 40)                                   # 40 values: 6.5e-3, beyond
    source, why = shipped.find(cfg, renders, data, dest)
    assert source is None and "tolerance" in why and "pixel values differ" in why


def test_a_render_check_line_for_the_stage_log(world):
    from motionduet_lite.repro import encoder_stage
    cfg, renders, data, out, dest = world
    shipped.ship(cfg, out, renders, data, dest)
    assert encoder_stage._check_line(shipped.render_check(renders, dest)) == "byte for byte the same"
    _touch_pixels(renders, 1)
    line = encoder_stage._check_line(shipped.render_check(renders, dest))
    assert line.startswith("1 of 4 clips' videos differ; ") and "tolerance 0.001" in line and "\n" not in line


def test_corrupt_shipped_weights_are_refused(world):
    cfg, renders, data, out, dest = world
    shipped.ship(cfg, out, renders, data, dest)
    p = dest / "finetuned" / "model.safetensors"
    b = bytearray(p.read_bytes())
    b[-1] ^= 0xFF
    p.write_bytes(bytes(b))
    cache = out.parent / "cache"
    with pytest.raises(ValueError, match="does not match the hash"):
        shipped.restore(dest, cache)
    assert not (cache / "finetuned").exists() and not (cache / ".finetuned.tmp").exists()


def test_missing_stage_is_named(world):
    cfg, renders, data, out, dest = world
    shipped.ship(cfg, out, renders, data, dest)
    (dest / "distilled" / "config.json").unlink()
    source, why = shipped.find(cfg, renders, data, dest)
    assert source is None and "distilled" in why


def test_committed_lite_encoders_name_their_inputs():
    """weights/lite/encoders: three stages whose bytes match their hashes, trained with the lite video and render
    sections, on the renders whose digest results/lite/renders/videos_sha256.json records."""
    root = shipped.shipped_root("lite")
    meta = json.loads((root / shipped.MARK).read_text())
    cfg = config.load("lite")
    assert meta["inputs"]["video"] == mio.config_hash(cfg.video)
    assert meta["inputs"]["render"] == mio.config_hash(job.render_settings(cfg))
    digest = json.loads((paths.REPO_ROOT / "results" / "lite" / "renders" / "videos_sha256.json").read_text())
    assert meta["renders"]["digest"] == digest["digest"] and meta["renders"]["clips"] == digest["clips"]
    vae = json.loads((paths.weights_dir() / "lite" / "vae" / "config.json").read_text())
    assert meta["inputs"]["data"] == vae["data"]                   # the same dataset the shipped VAE was trained on
    for stage in store.STAGES:
        store.load_encoder(root / stage)                          # raises when the bytes do not match the hash


def test_committed_lite_evaluator_is_found_for_the_lite_key():
    """weights/lite/evaluator/<key>: the evaluator the seed grid was scored with, under the key of the lite eval
    section and data, loadable, with the loss history beside it."""
    from motionduet_lite.eval import evaluator as E
    from motionduet_lite.repro.training import SHIPPED
    cfg = config.load("lite")
    folders = sorted((SHIPPED / "lite" / "evaluator").iterdir())
    assert len(folders) == 1
    folder = folders[0]
    meta = json.loads((folder / "evaluator.json").read_text())
    vae = json.loads((paths.weights_dir() / "lite" / "vae" / "config.json").read_text())
    assert meta["data"] == vae["data"] and meta["config"] == json.loads(json.dumps(mio._to_jsonable(cfg.eval)))
    # the name is evaluator_dir's key: the eval section, the data hash and the length limit
    assert folder.name == mio.config_hash({"eval": cfg.eval, "data": vae["data"], "max_frames": cfg.data.max_frames})
    model = E.load(folder)
    assert sum(model.parameter_counts().values()) > 0
    history = json.loads((folder / "history.json").read_text())
    assert {h["stage"] for h in history} == {"movement", "contrastive"}


def test_committed_lite_weights_are_format_2_and_keyed_by_every_field():
    """Every shipped folder under weights/lite is in the current weights format (nothing left to convert), and each
    shipped VAE's config_hash is the hash of its full saved section; the profile's VAE is weights/lite/vae."""
    from motionduet_lite import weights as W
    from motionduet_lite.repro.training import SHIPPED
    root = SHIPPED / "lite"
    assert W.convert_weights(root) == []
    for meta_path in sorted(root.glob("vae*/config.json")):
        meta = json.loads(meta_path.read_text())
        assert meta["format_version"] == W.FORMAT_VERSION
        section = config.section_from_dict("vae", meta["vae"], str(meta_path))
        assert meta["config_hash"] == mio.config_hash(section) == mio.config_hash(meta["vae"])
    lite = json.loads((root / "vae" / "config.json").read_text())
    assert lite["config_hash"] == mio.config_hash(config.load("lite").vae)           # reproduce reuses it
    for name in ("ours_filtered", "baseline"):
        assert json.loads((root / name / "config.json").read_text())["format_version"] == W.FORMAT_VERSION
