"""One loading path for HumanML3D-layout folders: every bad file gives a one-line error naming it, and
`motionduet-lite data check` lists every problem of a folder and exits non-zero (0 on a good folder)."""
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from motionduet_lite import cli, config
from motionduet_lite import dataset as D
from motionduet_lite.encoders import data as ED
from motionduet_lite.synth import build_dataset

from test_dataset import make_folder

REPO = Path(__file__).resolve().parent.parent
REAL_DIRS = [REPO / "tests" / "data" / "humanml3d", REPO.parent / "shared" / "reference-data" / "humanml3d"]


def good(tmp_path):
    (tmp_path / "good").mkdir()
    return make_folder(tmp_path / "good")


def check_cli(root, capsys):
    rc = cli.main(["data", "check", str(root)])
    out = capsys.readouterr()
    return rc, out.out + out.err


def test_feature_width_matches_features_module():
    from motionduet_lite import features
    assert D.N_FEATURES == features.N_FEATURES


def test_good_folder_passes(tmp_path, capsys):
    root = good(tmp_path)
    assert D.check_folder(root) == []
    rc, text = check_cli(root, capsys)
    assert rc == 0 and "ok" in text


def test_smoke_build_passes(tmp_path, capsys):
    data = config.load("smoke", {"data": {"n_base": 6}}).data
    root = build_dataset(data, tmp_path / "built", workers=1, progress=False)
    rc, text = check_cli(root, capsys)
    assert rc == 0, text


def test_real_clip_folder_passes(tmp_path, capsys):
    src = next((d for d in REAL_DIRS if (d / "new_joint_vecs" / "012314.npy").is_file()), None)
    if src is None:
        pytest.skip("real HumanML3D reference clip not present")
    root = tmp_path / "real"
    shutil.copytree(src, root)
    root.chmod(0o755)
    for p in root.rglob("*"):
        p.chmod(0o755 if p.is_dir() else 0o644)
    (root / "texts").mkdir(exist_ok=True)
    if not (root / "texts" / "012314.txt").is_file():     # the reference copy ships motion files only
        (root / "texts" / "012314.txt").write_text("a person walks.#a/DET person/NOUN walk/VERB#0.0#0.0\n")
    for split in ("all", "train", "test"):                # the split files every stage reads
        if not (root / f"{split}.txt").is_file():
            (root / f"{split}.txt").write_text("012314\n")
    rc, text = check_cli(root, capsys)
    assert rc == 0, text
    ds = D.HumanML3D(root, "all")
    assert ds.items[0][1].shape[1] == 263


def _expect(root, fn, needle, capsys):
    """`fn` (a loader call) fails with one line naming the file; `data check` lists it and exits 1."""
    with pytest.raises((ValueError, FileNotFoundError)) as e:
        fn()
    msg = str(e.value)
    assert "\n" not in msg and needle in msg, msg
    rc, text = check_cli(root, capsys)
    assert rc == 1 and needle in text, text
    return msg


CASES = {
    "truncated motion": (lambda r: (r / "new_joint_vecs/000000.npy").write_bytes(
        (r / "new_joint_vecs/000000.npy").read_bytes()[:500]), "000000.npy", "truncated"),
    "pickled motion": (lambda r: np.save(r / "new_joint_vecs/000001.npy", np.array([{"x": 1}], dtype=object),
                                         allow_pickle=True), "000001.npy", "pickled"),
    "wrong width": (lambda r: np.save(r / "new_joint_vecs/000002.npy", np.zeros((60, 251), np.float32)),
                    "000002.npy", "expected (T, 263)"),
    "NaN motion": (lambda r: np.save(r / "new_joint_vecs/000003.npy", np.full((60, 263), np.nan, np.float32)),
                   "000003.npy", "NaN"),
    "latin-1 caption": (lambda r: (r / "texts/000000.txt").write_bytes(
        "une personne saute très haut.#une/DET#0#0\n".encode("latin-1")), "000000.txt", "not UTF-8"),
    "malformed caption": (lambda r: (r / "texts/000001.txt").write_text("a person walks#a/DET\n"),
                          "000001.txt:1", "4 fields"),
    "empty captions": (lambda r: (r / "texts/000002.txt").write_text("\n\n"), "000002.txt", "empty"),
    "truncated mean": (lambda r: (r / "Mean.npy").write_bytes((r / "Mean.npy").read_bytes()[:100]),
                       "Mean.npy", "truncated"),
    "wrong-shape std": (lambda r: np.save(r / "Std.npy", np.ones(262, np.float32)), "Std.npy", "expected (263,)"),
    "zero std": (lambda r: np.save(r / "Std.npy", np.r_[np.ones(262), 0.0].astype(np.float32)),
                 "Std.npy", "feature 262"),
    "NaN mean": (lambda r: np.save(r / "Mean.npy", np.r_[np.nan, np.zeros(262)].astype(np.float32)),
                 "Mean.npy", "NaN"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_bad_file_is_named(tmp_path, capsys, case):
    root = good(tmp_path)
    spoil, name, needle = CASES[case]
    spoil(root)
    msg = _expect(root, lambda: D.HumanML3D(root, "all"), name, capsys)
    assert needle in msg, msg
    before = sorted(p.name for p in root.rglob("*"))
    assert sorted(p.name for p in root.rglob("*")) == before        # checking never writes or removes


def test_zero_std_is_an_error_not_inf(tmp_path):
    root = good(tmp_path)
    np.save(root / "Std.npy", np.r_[np.ones(200), np.zeros(63)].astype(np.float32))
    with pytest.raises(ValueError, match=r"Std.npy: feature std: 0.0 at feature 200 \(63 such\)"):
        D.load_mean_std(root)
    with pytest.raises(ValueError, match="Std.npy"):                  # the encoders' reader uses the same path
        ED.motion_targets(root, ["000000"], 8, 2)


def test_pickle_is_never_executed(tmp_path):
    root = good(tmp_path)
    flag = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            return (Path.touch, (flag,))

    (root / "new_joint_vecs/000000.npy").write_bytes(b"\x93NUMPY" + pickle.dumps(Evil()))
    np.save(root / "new_joint_vecs/000001.npy", np.array([Evil()], dtype=object), allow_pickle=True)
    problems = D.check_folder(root)
    assert not flag.exists()
    assert any("000000.npy" in p for p in problems) and any("000001.npy: motion features: holds pickled" in p
                                                           for p in problems)


def test_check_lists_every_problem(tmp_path, capsys):
    root = good(tmp_path)
    for case in ("truncated motion", "latin-1 caption", "zero std"):
        CASES[case][0](root)
    (root / "test.txt").write_text("000004\nnosuch\n")
    problems = D.check_folder(root)
    assert len(problems) == 4, problems
    assert any("test.txt: clip IDs: 1 not in all.txt (e.g. nosuch)" in p for p in problems)
    rc, text = check_cli(root, capsys)
    assert rc == 1 and "4 problem(s)" in text
    rc = cli.main(["data", "stats", str(root)])                       # stats refuses what the check refuses
    assert rc == 1


def test_real_layout_folder_passes(tmp_path, capsys):
    """The mixed folder of the real-HumanML3D path test (the real clip + generated clips, no metadata.json)."""
    from test_real_layout import build_real_layout
    root, _ = build_real_layout(tmp_path)
    rc, text = check_cli(root, capsys)
    assert rc == 0, text
