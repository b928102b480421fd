"""The real-HumanML3D path: `reproduce --set data.root=<folder>` reads that folder in every stage.

The folder holds HumanML3D's example clip 012314 (features, joints, its Mean/Std) beside generated clips renamed
to real-style numeric IDs that the embedded dataset never uses, and no metadata.json (a real folder has none).
Every stage's output must name exactly that folder's IDs, and the embedded dataset must never be built.
"""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import cli, config
from motionduet_lite import io as mio

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "data" / "humanml3d"            # HumanML3D's example clip, shipped with its licence
REAL_ID = "012314"


def _real_source() -> Path:
    for sub in ("new_joint_vecs", "new_joints"):
        assert (SOURCE / sub / f"{REAL_ID}.npy").is_file(), f"missing {SOURCE / sub / REAL_ID}.npy (tests/data/humanml3d)"
    return SOURCE


def build_real_layout(tmp: Path) -> tuple[Path, dict[str, list[str]]]:
    """A HumanML3D-layout folder: the real clip + 16 generated clips under new 6-digit IDs; returns (root, splits)."""
    from motionduet_lite import synth
    src = _real_source()
    gen = synth.build_dataset(config.load("smoke", ["data.n_base=8"]).data, tmp / "generated", workers=1,
                              progress=False)
    root = tmp / "HumanML3D"
    for sub in ("new_joint_vecs", "new_joints", "texts"):
        (root / sub).mkdir(parents=True)
    old_ids = sorted((gen / "all.txt").read_text().split())
    rename = {old: f"{'M' if old.startswith('M') else ''}{7000 + 37 * k:06d}" for k, old in enumerate(old_ids)}
    for old, new in rename.items():
        for sub, ext in (("new_joint_vecs", "npy"), ("new_joints", "npy"), ("texts", "txt")):
            shutil.copyfile(gen / sub / f"{old}.{ext}", root / sub / f"{new}.{ext}")
    for sub in ("new_joint_vecs", "new_joints"):
        shutil.copyfile(src / sub / f"{REAL_ID}.npy", root / sub / f"{REAL_ID}.npy")
    (root / "texts" / f"{REAL_ID}.txt").write_text(
        "a person walks forward and stops.#a/DET person/NOUN walk/VERB forward/ADV and/CCONJ stop/VERB#0.0#0.0\n"
        "someone moves ahead.#someone/PRON move/VERB ahead/ADV#0.0#0.0\n")
    for name in ("Mean.npy", "Std.npy"):
        shutil.copyfile(src / name, root / name)
    ids = sorted([*rename.values(), REAL_ID])
    splits = {"train": [REAL_ID, *sorted(rename.values())[:11]], "val": sorted(rename.values())[11:12],
              "test": sorted(rename.values())[12:]}
    for name, part in splits.items():
        (root / f"{name}.txt").write_text("".join(f"{i}\n" for i in part))
    (root / "all.txt").write_text("".join(f"{i}\n" for i in ids))
    shutil.rmtree(gen)
    return root, splits


@pytest.mark.render
def test_reproduce_reads_the_given_humanml3d_folder_in_every_stage(tmp_path, monkeypatch):
    root, splits = build_real_layout(tmp_path / "user")
    ids = sorted(i for part in splits.values() for i in part)
    cache = tmp_path / "cache"
    monkeypatch.setenv("MOTIONDUET_CACHE", str(cache))
    argv = ["reproduce", "--profile", "smoke", "--only", "data", "render", "clean", "encoders",
            "--set", f"data.root={root}", "--set", "clean.sources=projected,skinned",
            "--set", "video.pretrain_steps=4", "video.finetune_steps=4", "video.distill_steps=2",
            "video.student_finetune_steps=2"]
    assert cli.main(argv) == 0
    smoke = cache / "smoke"
    log = mio.load_json(smoke / "reproduce" / "stages.json")
    assert list(log) == ["data", "render", "clean", "encoders"]
    assert log["data"]["summary"] == {"root": str(root), "clips": len(ids)}
    # render: exactly the folder's clips, from its joints files (the real one included, byte for byte)
    manifest = mio.load_json(smoke / "renders" / "manifest.json")
    assert manifest["config"]["data_root"] == str(root) and sorted(manifest["clips"]) == ids
    from motionduet_lite.render.job import source_sha256
    real = manifest["clips"][REAL_ID]
    assert real["source_sha256"] == source_sha256((root / "new_joints" / f"{REAL_ID}.npy").read_bytes(), None)
    assert np.load(smoke / "renders" / "videos" / f"{REAL_ID}.npy").shape[:2] == (4, 8)
    # clean: decisions for the folder's clips; the filtered split is a part of the folder's train split
    for source in ("projected", "skinned"):
        assert sorted(mio.load_json(smoke / "clean" / f"results_{source}.json")) == ids
    kept = (smoke / "clean" / "kept.txt").read_text().split()
    assert kept and set(kept) <= set(ids)
    assert set((smoke / "clean" / "train_filtered.txt").read_text().split()) <= set(splits["train"])
    # encoders: trained on those renders and that folder's splits; features for exactly its clips
    enc = smoke / "encoders"
    assert mio.load_json(enc / "inputs.json")["data"] == str(root)
    assert config.from_json(enc / "config.json").data.root == str(root)
    index = mio.load_json(enc / "features.json")
    assert set(index) == {"pretrained", "finetuned", "distilled"}
    for tag in index.values():
        assert sorted(p.stem for p in (enc / tag / "features").glob("*.npy")) == ids
    # nothing was built from generated data: no embedded dataset in the cache
    assert not (smoke / "data").exists() or not any((smoke / "data").iterdir())
    assert not list(smoke.glob("data.new-*"))
    # every --set was applied (the two later video overrides after one flag as well)
    assert mio.load_json(enc / "pretrained" / "history.json")["step"][-1] <= 4


def test_a_wrong_data_root_is_named_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path / "cache"))
    (tmp_path / "empty").mkdir()
    argv = ["reproduce", "--profile", "smoke", "--only", "data", "--set", f"data.root={tmp_path / 'empty'}"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "data.root=" in err and "new_joint_vecs" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "cache" / "smoke" / "data").exists()
