import numpy as np
import pytest

from motionduet_lite import dataset as D


def make_folder(tmp_path, n=6, T=80):
    rng = np.random.default_rng(0)
    (tmp_path / "new_joint_vecs").mkdir(); (tmp_path / "texts").mkdir()
    ids = [f"{i:06d}" for i in range(n)]
    for i, cid in enumerate(ids):
        np.save(tmp_path / "new_joint_vecs" / f"{cid}.npy", rng.normal(size=(T + 4 * i, 263)).astype(np.float32))
        lines = [f"a person walks {i}.#a/DET person/NOUN walk/VERB#0.0#0.0",
                 f"someone strolls.#someone/PRON stroll/VERB#0.0#0.0",
                 f"then waves.#then/ADV wave/VERB#1.0#3.5"]
        (tmp_path / "texts" / f"{cid}.txt").write_text("\n".join(lines) + "\n")
    np.save(tmp_path / "Mean.npy", np.zeros(263, np.float32)); np.save(tmp_path / "Std.npy", np.ones(263, np.float32))
    for split, part in [("train", ids[:4]), ("test", ids[4:]), ("val", ids[4:5]), ("train_val", ids[:5]), ("all", ids)]:
        (tmp_path / f"{split}.txt").write_text("\n".join(part) + "\n")
    return tmp_path


def test_parse_caption_line():
    c = D.parse_caption_line("a man kicks.#a/DET man/NOUN kick/VERB#0.0#2.5")
    assert c.text == "a man kicks." and c.tokens == ["a/DET", "man/NOUN", "kick/VERB"] and c.end == 2.5
    with pytest.raises(ValueError, match="4 fields"):
        D.parse_caption_line("no hashes here")
    with pytest.raises(ValueError, match="empty caption"):
        D.parse_caption_line(" #a/DET#0#0")


def test_items_segments_and_collate(tmp_path):
    root = make_folder(tmp_path)
    ds = D.HumanML3D(root, "train", seed=0)
    # 4 whole clips + 4 sub-segments of 2.5 s = 50 frames (>= 40)
    assert len(ds) == 8
    seg = [it for it in ds.items if "#" in it[0]]
    assert len(seg) == 4 and all(len(m) == 50 for _, m, _ in seg)
    item = ds[0]
    assert item["length"] % 4 == 0 and item["motion"].shape == (item["length"], 263)
    batch = D.collate([ds[i] for i in range(4)])
    assert batch["motion"].shape[0] == 4 and batch["mask"].sum(1).tolist() == batch["length"].tolist()
    assert (batch["motion"][~batch["mask"]] == 0).all()


def test_normalisation_uses_mean_std(tmp_path):
    root = make_folder(tmp_path)
    np.save(root / "Mean.npy", np.full(263, 2.0, np.float32)); np.save(root / "Std.npy", np.full(263, 4.0, np.float32))
    ds = D.HumanML3D(root, "test", random_crop=False, unit_length=1)
    raw = np.load(root / "new_joint_vecs" / f"{ds.items[0][0]}.npy")
    np.testing.assert_allclose(ds[0]["motion"], (raw - 2.0) / 4.0, rtol=1e-6)


def test_filter_ids_and_custom_split_file(tmp_path):
    root = make_folder(tmp_path)
    (tmp_path / "kept.txt").write_text("000000\n000002\n")
    ds = D.HumanML3D(root, tmp_path / "kept.txt")
    assert {i.split("#")[0] for i, _, _ in ds.items} == {"000000", "000002"}
    ds2 = D.HumanML3D(root, "train", ids=["000001"])
    assert {i.split("#")[0] for i, _, _ in ds2.items} == {"000001"}


def test_bad_inputs(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        D.HumanML3D(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="HumanML3D layout"):
        D.HumanML3D(tmp_path / "empty")
    (tmp_path / "x").mkdir()
    root = make_folder(tmp_path / "x")
    with pytest.raises(FileNotFoundError, match="split file"):
        D.HumanML3D(root, "nosuchsplit")
    np.save(root / "new_joint_vecs" / "000000.npy", np.zeros((50, 262), np.float32))
    with pytest.raises(ValueError, match="263"):
        D.HumanML3D(root, "train")
    with pytest.raises(ValueError, match="empty batch"):
        D.collate([])
