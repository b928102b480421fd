"""The embedded default dataset: a procedural motion generator writing HumanML3D's exact folder layout.

    from motionduet_lite import synth
    root = synth.ensure_dataset("smoke")          # builds once into .cache/smoke/data, then reuses it
    root = synth.ensure_dataset(cfg)              # the dataset of a Config (cfg.data.root when set)
    synth.build_dataset(cfg.data, "some/dir")     # any size: cfg = config.load("lite", ["data.n_base=500"])

Modules: poses (pose channels -> joints, leg and arm IK), compose (gait planner, curves, sequencing),
actions (the registry of 32 actions: samplers, durations) with locomotion / gestures / whole_body (their
motions), captions (paraphrase grammar with POS tags), anomalies (labelled anomalies), clips (one clip from
(seed, index)), build (layout, splits, metadata), checks (skating / ground / joint-angle measures),
stats (dataset statistics), cli (`motionduet-lite data ...`). Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
from pathlib import Path

from .. import config, paths
from ..io import load_json
from .actions import ACTION_NAMES, ACTIONS
from .build import GENERATOR_VERSION, build_dataset, clean_leftovers, code_fingerprint, generation_config
from .clips import action_example, make_clip

__all__ = ["ACTIONS", "ACTION_NAMES", "action_example", "build_dataset", "dataset_matches", "ensure_dataset",
           "make_clip"]


def dataset_matches(root: Path, data_cfg) -> bool:
    """True when `root` holds a complete dataset made by this generator code with the same settings."""
    meta_path = Path(root) / "metadata.json"
    if not meta_path.is_file():
        return False
    try:
        gen = load_json(meta_path).get("generator", {})
    except ValueError:
        return False
    return (gen.get("version") == GENERATOR_VERSION and gen.get("code") == code_fingerprint()
            and gen.get("generation") == generation_config(data_cfg))


def ensure_dataset(cfg="smoke", overrides=None, progress: bool = False) -> Path:
    """The dataset of a Config (or of a profile name and overrides): cfg.data.root when set, else the cached
    build (made on first use).

    The cache is paths.stage_dir(profile, "data"), keyed by the data section (build.generation_config): a cache
    built with other generation settings or by other generator code (build.code_fingerprint) is replaced: the
    new one is built beside it, then swapped in. An interrupted build resumes on the next call, and folders
    left by killed builds are removed.
    """
    cfg = config.resolve(cfg, overrides)
    profile = cfg.profile
    if cfg.data.root:
        root = Path(cfg.data.root).expanduser()
        if not (root / "new_joint_vecs").is_dir():
            raise FileNotFoundError(f"data.root={root}: expected a HumanML3D-layout folder with new_joint_vecs/")
        return root
    target = paths.stage_dir(profile, "data")
    with _lock(target.parent):                 # one builder at a time per profile; the others wait, then reuse
        if dataset_matches(target, cfg.data):
            return target
        clean_leftovers(target)
        fresh = target.parent / f"{target.name}.new"       # complete but not swapped in when a kill came between
        old = target.parent / f"{target.name}.old"
        shutil.rmtree(old, ignore_errors=True)
        if not dataset_matches(fresh, cfg.data):
            shutil.rmtree(fresh, ignore_errors=True)
            clean_leftovers(fresh)
            build_dataset(cfg.data, fresh, progress=progress)  # resumes a build of the same settings
        if target.exists():
            os.rename(target, old)
        os.rename(fresh, target)
        shutil.rmtree(old, ignore_errors=True)
    return target


@contextlib.contextmanager
def _lock(folder: Path):
    """An exclusive advisory lock (flock) on a folder that is never renamed, waiting for it; released when the
    process dies, and no lock file is left behind."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)
