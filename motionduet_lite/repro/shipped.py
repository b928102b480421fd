"""Video encoders shipped with the repository, reused when they were trained on this run's inputs.

    weights/<profile>/encoders/shipped.json            {"format_version", "inputs": {...}, "seconds": {stage: s},
                                                        "renders": {"digest", "clips"}, "note": ...}
    weights/<profile>/encoders/<stage>/model.safetensors, config.json, history.json
        stage = pretrained (the MAE's encoder; the pixel decoder is not shipped), finetuned, distilled
    weights/<profile>/encoders/videos_sha256.txt.gz    the render's per-clip video hashes (render.job listing)
    weights/<profile>/encoders/renders_reference.npz   the pixels of a few of its clips (render.job.write_reference)

The three stages take about an hour on two CPU cores, and a fresh machine has no cache, so `reproduce` copies
the shipped stages into the encoders cache instead of training them, when the inputs match:

    inputs = {"video":   hash of the video section (architecture, steps, learning rates, seed),
              "render":  hash of the render settings (render.job.render_settings: resolution, frames, cameras...),
              "sources": what was rendered: every clip's joints and anomaly tag (render.job.sources_digest),
              "splits":  hash of train.txt + test.txt,
              "data":    hash of the split lists and Mean/Std (repro.common.root_hash)}

The rendered bytes are not an input: processors round differently (docs/reproducibility.md). They are compared
instead (render_check): which clips' videos differ from the shipped render's listing, and on the reference clips
the share of pixel values that differ and the largest difference. The shipped encoders are reused when that
share is at most PIXEL_TOLERANCE; beyond it they are trained here. Any other input (another video or render
setting, a user's own HumanML3D) trains as before. The features and probes are always computed from the renders
of this run. `reproduce --retrain encoders` (or removing the
cache folder and passing shipped=False to cli.run_encoders) trains all three stages from scratch; since every
stage is seeded, the result is the shipped bytes when the machine's arithmetic is the same (README).
"""
from __future__ import annotations

from pathlib import Path

from .. import io as mio
from .. import paths
from .. import weights as W
from ..encoders import store
from ..render.job import (
    compare_clip_hashes,
    compare_reference,
    render_settings,
    sources_digest,
    videos_digest,
    write_clip_hashes,
    write_reference,
)
from .common import root_hash
from .training import copy_checkpoint

MARK = "shipped.json"        # <cache stage folder>/shipped.json: {"source": the folder it was copied from}
LISTING = "videos_sha256.txt.gz"
REFERENCE = "renders_reference.npz"
# Renders count as the same when at most this share of the reference clips' pixel values differ. Measured here:
# llvmpipe compiled for another instruction set (SSE4.1 or SSE2 instead of AVX2, the nearest a machine can get to
# another processor) changed 20 of 24 smoke clips but 4.2e-6 of their pixel values (largest difference 43 of
# 255, on edges): docs/reproducibility.md. The tolerance is about 240 times that.
PIXEL_TOLERANCE = 1e-3


def shipped_root(profile: str) -> Path:
    return paths.weights_dir() / profile / "encoders"


def inputs_key(cfg, render_root: Path, data_root: Path) -> dict | None:
    """What decides the encoders (module docstring); None when the renders have no manifest."""
    sources = sources_digest(render_root)
    if sources is None:
        return None
    split_bytes = b"".join((Path(data_root) / f"{s}.txt").read_bytes() for s in ("train", "test")
                           if (Path(data_root) / f"{s}.txt").is_file())
    return {"video": mio.config_hash(cfg.video), "render": mio.config_hash(render_settings(cfg)),
            "sources": sources[:16], "splits": mio.sha256_bytes(split_bytes)[:12], "data": root_hash(Path(data_root))}


def render_check(render_root: Path, source: Path) -> dict:
    """How this run's renders compare with the render the shipped encoders were trained on: the per-clip listing
    (clips whose video bytes differ) and, on the reference clips, the share of differing pixel values and the
    largest difference; "within_tolerance" says whether the share is at most PIXEL_TOLERANCE (None when the
    shipped folder keeps no reference pixels, so nothing could be measured)."""
    source = Path(source)
    out: dict = {"tolerance": PIXEL_TOLERANCE}
    digest = videos_digest(render_root)
    shipped = W.read_json(source / MARK).get("renders", {})
    out["digest"] = digest["digest"] if digest else None
    out["same_bytes"] = bool(digest and shipped.get("digest") == digest["digest"])
    if (source / LISTING).is_file():
        c = compare_clip_hashes(render_root, source / LISTING, show=10)
        out["clips"] = {k: c[k] for k in ("common", "differing", "differing_ids", "only_a", "only_b")}
    if (source / REFERENCE).is_file():
        ref = compare_reference(render_root, source / REFERENCE)
        out["reference"] = ref
        out["within_tolerance"] = (not ref["missing"] and ref["pixel_share"] is not None
                                   and ref["pixel_share"] <= PIXEL_TOLERANCE)
    else:
        out["within_tolerance"] = None
    return out


def find(cfg, render_root: Path, data_root: Path, source: Path | None = None) -> tuple[Path | None, str]:
    """(the shipped folder, "") when it holds all three stages trained on these inputs and this run's renders are
    within the tolerance of theirs, else (None, why not)."""
    found, why, _ = find_with_check(cfg, render_root, data_root, source)
    return found, why


def find_with_check(cfg, render_root: Path, data_root: Path,
                    source: Path | None = None) -> tuple[Path | None, str, dict | None]:
    """find, and the render_check it made (None when it stopped before comparing the renders)."""
    source = Path(source) if source is not None else shipped_root(cfg.profile)
    meta = source / MARK
    if not meta.is_file():
        return None, f"no shipped encoders in {source}", None
    missing = [s for s in store.STAGES if not store.is_done(source / s)]
    if missing:
        return None, f"{source} lacks {', '.join(missing)}", None
    shipped = W.read_json(meta)
    W.check_format(meta, shipped, source)
    want = inputs_key(cfg, render_root, data_root)
    have = shipped.get("inputs", {})
    if want is None:
        return None, f"{render_root} has no manifest.json", None
    diff = sorted(k for k in set(want) | set(have) if want.get(k) != have.get(k))
    if diff:
        return None, f"the shipped encoders were trained on other inputs ({', '.join(diff)} differ)", None
    check = render_check(render_root, source)
    if check["within_tolerance"] is False:
        ref = check["reference"]
        return None, (f"this run's renders are further from the shipped encoders' than the tolerance allows "
                      f"({ref['pixel_share']:.2e} of the reference clips' pixel values differ, at most "
                      f"{PIXEL_TOLERANCE:g} allowed; largest difference {ref['max_abs_diff']})"), check
    return source, "", check


def restore(source: Path, out: Path) -> list[str]:
    """Copy each shipped stage that `out` does not hold yet into out/<stage>/, whole (a temporary sibling,
    renamed), marked with out/<stage>/shipped.json. Returns the stages copied. The sha256 in each config.json is
    checked before anything is copied."""
    source, out = Path(source), Path(out)
    copied = []
    for stage in store.STAGES:
        dst = out / stage
        if store.is_done(dst):
            continue
        store.load_encoder(source / stage)                   # raises on weights that do not match their hash
        rel = source.relative_to(paths.REPO_ROOT) if source.is_relative_to(paths.REPO_ROOT) else source
        # replaces an interrupted training run's leftovers in dst
        copy_checkpoint(source / stage, dst, extra={MARK: {"source": str(rel / stage)}})
        copied.append(stage)
    return copied


def is_shipped(folder: Path) -> bool:
    """Was this stage folder copied from shipped weights (rather than trained here)?"""
    return (Path(folder) / MARK).is_file()


def ship(cfg, out: Path, render_root: Path, data_root: Path, dest: Path | None = None) -> Path:
    """Copy the trained stages in `out` (model, config, history) to `dest` (default weights/<profile>/encoders)
    with shipped.json naming their inputs. Stages that were themselves copied from shipped weights are refused:
    only weights trained here are shipped."""
    out = Path(out)
    dest = Path(dest) if dest is not None else shipped_root(cfg.profile)
    key = inputs_key(cfg, render_root, data_root)
    if key is None:
        raise ValueError(f"{render_root} has no manifest.json: render first")
    seconds = {}
    for stage in store.STAGES:
        if not store.is_done(out / stage):
            raise ValueError(f"{out / stage} is not finished: train the encoders first")
        if is_shipped(out / stage):
            raise ValueError(f"{out / stage} was copied from shipped weights, not trained here")
        for name in ("model.safetensors", "config.json", "history.json"):
            if (out / stage / name).is_file():
                mio.atomic_write_bytes(dest / stage / name, (out / stage / name).read_bytes())
        seconds[stage] = round(float(store.encoder_info(out / stage).get("meta", {}).get("seconds", 0.0)), 1)
    digest = videos_digest(render_root)
    write_clip_hashes(render_root, dest / LISTING)
    write_reference(render_root, dest / REFERENCE)
    mio.save_json(dest / MARK, {"format_version": W.FORMAT_VERSION, "inputs": key, "seconds": seconds,
                                "renders": {"digest": digest["digest"], "clips": digest["clips"]},
                                "note": "reused by `reproduce` when the inputs match and the renders are within "
                                        "the pixel tolerance; `--retrain encoders` trains them again"})
    return dest
