"""Video encoders shipped with the repository, reused when they were trained on exactly this run's inputs.

    weights/<profile>/encoders/shipped.json            {"format_version", "inputs": {...}, "seconds": {stage: s},
                                                        "note": ...}
    weights/<profile>/encoders/<stage>/model.safetensors, config.json, history.json
        stage = pretrained (the MAE's encoder; the pixel decoder is not shipped), finetuned, distilled

The three stages take about an hour on two CPU cores, and a fresh machine has no cache, so `reproduce` copies
the shipped stages into the encoders cache instead of training them, when the inputs match exactly:

    inputs = {"video":   hash of the video section (architecture, steps, learning rates, seed),
              "renders": the digest of every rendered clip (render.job.videos_digest: video bytes + sources),
              "splits":  hash of train.txt + test.txt,
              "data":    hash of the split lists and Mean/Std (repro.common.root_hash)}

Any other input (another video setting, other renders, a user's own HumanML3D) trains as before. The features
and probes are always computed from the renders of this run. `reproduce --retrain encoders` (or removing the
cache folder and passing shipped=False to cli.run_encoders) trains all three stages from scratch; since every
stage is seeded, the result is the shipped bytes when the machine's arithmetic is the same (README).
"""
from __future__ import annotations

from pathlib import Path

from .. import io as mio
from .. import paths
from .. import weights as W
from ..encoders import store
from ..render.job import videos_digest
from .common import root_hash
from .training import copy_checkpoint

MARK = "shipped.json"        # <cache stage folder>/shipped.json: {"source": the folder it was copied from}


def shipped_root(profile: str) -> Path:
    return paths.weights_dir() / profile / "encoders"


def inputs_key(cfg, render_root: Path, data_root: Path) -> dict | None:
    """What decides the encoders' bytes (module docstring); None when the renders have no manifest."""
    digest = videos_digest(render_root)
    if digest is None:
        return None
    split_bytes = b"".join((Path(data_root) / f"{s}.txt").read_bytes() for s in ("train", "test")
                           if (Path(data_root) / f"{s}.txt").is_file())
    return {"video": mio.config_hash(cfg.video), "renders": digest["digest"],
            "splits": mio.sha256_bytes(split_bytes)[:12], "data": root_hash(Path(data_root))}


def find(cfg, render_root: Path, data_root: Path, source: Path | None = None) -> tuple[Path | None, str]:
    """(the shipped folder, "") when it holds all three stages trained on exactly these inputs, else
    (None, why not)."""
    source = Path(source) if source is not None else shipped_root(cfg.profile)
    meta = source / MARK
    if not meta.is_file():
        return None, f"no shipped encoders in {source}"
    missing = [s for s in store.STAGES if not store.is_done(source / s)]
    if missing:
        return None, f"{source} lacks {', '.join(missing)}"
    shipped = W.read_json(meta)
    W.check_format(meta, shipped, source)
    want = inputs_key(cfg, render_root, data_root)
    have = shipped.get("inputs", {})
    if want is None:
        return None, f"{render_root} has no manifest.json"
    diff = sorted(k for k in set(want) | set(have) if want.get(k) != have.get(k))
    if diff:
        return None, f"the shipped encoders were trained on other inputs ({', '.join(diff)} differ)"
    return source, ""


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
    mio.save_json(dest / MARK, {"format_version": W.FORMAT_VERSION, "inputs": key, "seconds": seconds,
                                "note": "reused by `reproduce` when the inputs match; `--retrain encoders` "
                                        "trains them again"})
    return dest
