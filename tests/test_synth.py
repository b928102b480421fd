"""The procedural generator (motionduet_lite.synth): layout, determinism, plausibility, anomalies, captions."""
import hashlib

import numpy as np
import pytest

from motionduet_lite import config
from motionduet_lite import features as F
from motionduet_lite import skeleton as sk
from motionduet_lite.synth import actions as A
from motionduet_lite.synth import anomalies as AN
from motionduet_lite.synth import build_dataset, captions as CAP, checks as K, clips, compose as C
from motionduet_lite.synth import poses as P
from motionduet_lite.synth.stats import dataset_stats, parse_text_line, read_ids

UPOS = {"ADJ", "ADP", "ADV", "AUX", "CCONJ", "DET", "INTJ", "NOUN", "NUM", "PART", "PRON", "PROPN", "SCONJ",
        "VERB"}


def small_cfg(**kw):
    over = {"n_base": 12, "anomaly_rate": 0.5, "compose_prob": 0.5, **kw}
    return config.load("smoke", {"data": over}).data


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth") / "a"
    build_dataset(small_cfg(), root, workers=1, progress=False)
    return root


def _digest(root):
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def one(name, i=0, seed=3):
    """One sample of an action on its own: (joints (T, 22, 3), params, end context)."""
    rng = np.random.default_rng([seed, i])
    a = A.ACTIONS[name]
    p = a.sample(rng)
    ctx = C.Context(rng)
    tr = a.make(ctx, p, int(round(a.seconds(p) * 20)) + 1)
    return P.build_joints(tr), p, ctx


def test_same_seed_same_bytes_any_worker_count(built, tmp_path):
    other = tmp_path / "b"
    build_dataset(small_cfg(), other, workers=2, progress=False)
    assert _digest(built) == _digest(other)
    changed = tmp_path / "c"
    build_dataset(small_cfg(seed=1), changed, workers=1, progress=False)
    assert _digest(changed)["new_joint_vecs/000000.npy"] != _digest(built)["new_joint_vecs/000000.npy"]


def test_layout_compliance(built):
    ids = read_ids(built, "all")
    assert len(ids) == 24 and sum(i.startswith("M") for i in ids) == 12
    for cid in ids:
        v = np.load(built / "new_joint_vecs" / f"{cid}.npy")
        j = np.load(built / "new_joints" / f"{cid}.npy")
        assert v.dtype == np.float32 and v.ndim == 2 and v.shape[1] == 263
        assert 40 <= len(v) <= 196
        assert j.shape == (len(v), 22, 3)
        lines = (built / "texts" / f"{cid}.txt").read_text().splitlines()
        whole = 0
        for line in lines:
            cap, toks, s, e = parse_text_line(line)
            assert cap == cap.lower() and cap.endswith(".") and toks
            assert all(pos in UPOS and w.isalpha() for w, pos in toks)
            whole += (s, e) == (0.0, 0.0)
            assert 0.0 <= s <= e <= len(v) / 20 + 0.05
        assert whole >= 3
    for name in ("Mean", "Std"):
        a = np.load(built / f"{name}.npy")
        assert a.shape == (263,) and a.dtype == np.float32 and np.isfinite(a).all()
    assert (np.load(built / "Std.npy") > 0).all()
    splits = {k: set(read_ids(built, k)) for k in ("train", "val", "test", "train_val")}
    assert splits["train"] | splits["val"] | splits["test"] == set(ids)
    assert not (splits["train"] & splits["val"]) and not (splits["train"] & splits["test"]) and not (splits["val"] & splits["test"])
    assert splits["train_val"] == splits["train"] | splits["val"]
    for k in ("train", "val", "test"):                    # a clip and its mirror share the split
        assert {i.lstrip("M") for i in splits[k]} == {i for i in splits[k] if not i.startswith("M")}
        assert all(("M" + i) in splits[k] for i in splits[k] if not i.startswith("M"))


def test_new_joints_are_recovered_from_features(built):
    for cid in read_ids(built, "all")[:8]:
        v = np.load(built / "new_joint_vecs" / f"{cid}.npy")
        assert np.array_equal(F.features_to_joints(v), np.load(built / "new_joints" / f"{cid}.npy"))


def test_mean_std_equal_features_mean_std(built):
    train = [np.load(built / "new_joint_vecs" / f"{cid}.npy") for cid in read_ids(built, "train")]
    mean, std = F.mean_std(train)
    np.testing.assert_allclose(np.load(built / "Mean.npy"), mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.load(built / "Std.npy"), std, rtol=1e-4, atol=1e-6)


def test_every_action_is_physically_plausible():
    """Clean motions: feet still while planted, nothing below the floor, bones uniform, angles human, smooth."""
    assert len(A.ACTION_NAMES) >= 25
    for name in A.ACTION_NAMES:
        for i in range(2):
            J, p, _ = one(name, i)
            assert K.bone_length_error(J) < 1e-9, name
            skate, ground = K.foot_skating(J), K.ground_contact(J)
            assert skate["contact_speed_mean"] < 0.12, (name, p, skate)     # m/s on the floor (real clip: 0.08)
            assert skate["skate_ratio"] < 0.2, (name, p, skate)            # real clip: 0.13
            assert ground["penetration"] < 1e-6 and ground["float_p05"] < 1e-6, (name, p, ground)
            assert ground["min_non_foot_height"] > 0.1, (name, p, ground)
            assert all(v == 0 for v in K.angle_violations(J).values()), (name, p, K.angle_violations(J))
            assert np.abs(np.diff(J, 3, axis=0)).max() < 1.0, name          # m / frame^3 (real clip: 0.39)


def test_built_clips_plausible(built):
    stats = dataset_stats(built, plausibility_sample=24)
    pl = stats["plausibility"]
    assert pl["penetration_max_m"] < 1e-4 and pl["toe_float_max_m"] < 1e-3
    assert pl["contact_speed_mean_mps"] < 0.1 and pl["skate_ratio_mean"] < 0.15
    assert pl["clips_with_angle_violations"] == 0


def test_captions_carry_side_and_direction_the_motion_shows():
    J, p, _ = one("wave", seed=1)
    rng = np.random.default_rng(0)
    for i in range(20):
        J, p, _ = one("wave", i)
        if p["side"] == "both":
            continue
        s, o = (20, 21) if p["side"] == "left" else (21, 20)
        assert J[:, s, 1].max() > J[:, o, 1].max() + 0.3
        Jm = sk.mirror_joints(J)
        assert Jm[:, o, 1].max() > Jm[:, s, 1].max() + 0.3            # the mirror raises the other hand
        toks = CAP.parse(CAP.phrase("wave", p, 1, "his/DET", rng), "3sg")
        words = [w for w, _, _ in toks]
        if p["side"] in words:
            assert A.mirror_params(p)["side"] in [w for w, _, _ in CAP.mirror_tokens(toks)]
    for d, sign in (("left", 1.0), ("right", -1.0)):                    # +X is the subject's left
        rng = np.random.default_rng(0)
        ctx = C.Context(rng)
        tr = A.ACTIONS["side_step"].make(ctx, {"direction": d, "speed_mps": 0.45, "steps_seconds": 3.0}, 61)
        assert sign * (tr.root[-1, 0] - tr.root[0, 0]) > 0.5
        tr = A.ACTIONS["turn"].make(C.Context(rng), {"turn": d, "angle": 90, "cadence": 2.0}, 50)
        assert np.isclose(tr.yaw[-1] - tr.yaw[0], sign * np.pi / 2)


def test_token_format_and_mirror_words():
    toks = CAP.parse("V:kick something/PRON with/ADP his/DET left/ADJ legs/NOUN/leg", "3sg")
    assert CAP.token_string(toks) == "kick/VERB something/PRON with/ADP his/DET left/ADJ leg/NOUN"
    assert CAP.caption_text(toks) == "kicks something with his left legs."
    m = CAP.mirror_tokens(CAP.parse("V:spin clockwise/ADV to/ADP the/DET right/NOUN", "ing"))
    assert CAP.caption_text(m) == "spinning counterclockwise to the left."
    with pytest.raises(ValueError, match="word/POS"):
        CAP.parse("kick", "3sg")
    with pytest.raises(ValueError, match="4 fields"):
        parse_text_line("a person walks.#a/DET person/NOUN walk/VERB#0.0")


def test_actions_are_distinguishable_in_features():
    """A nearest-centroid classifier on time-pooled 263-d features tells the actions apart."""
    names = A.ACTION_NAMES
    feats = {n: [] for n in names}
    for n in names:
        for i in range(4):
            J, _, _ = one(n, i, seed=11)
            v = F.joints_to_features(J, uniform=False)[:, :259]
            feats[n].append(np.concatenate([v.mean(0), v.std(0)]))
    allf = np.concatenate([np.stack(v) for v in feats.values()])
    mu, sd = allf.mean(0), allf.std(0) + 1e-6
    cent = np.stack([(np.stack(feats[n][:3]) - mu) / sd for n in names]).mean(1)
    hits = [int(np.argmin(((cent - (feats[n][3] - mu) / sd) ** 2).sum(1)) == k) for k, n in enumerate(names)]
    assert np.mean(hits) >= 0.7, dict(zip(names, hits))


def test_anomaly_tags_at_configured_rate(built):
    for n, rate in ((12, 0.5), (100, 0.2), (7, 0.0), (9, 1.0)):
        kinds = AN.assign_types(n, rate, (0.4, 0.3, 0.3), 0)
        assert sum(k is not None for k in kinds) == round(rate * n)
    meta = __import__("json").loads((built / "metadata.json").read_text())["clips"]
    base = {k: v for k, v in meta.items() if v["mirror_of"] is None}
    tagged = [v["anomaly"] for v in base.values() if v["anomaly"]]
    assert len(tagged) == 6
    assert {t["type"] for t in tagged} <= set(AN.TYPES)
    for cid, v in base.items():
        m = meta["M" + cid]["anomaly"]
        assert (m is None) == (v["anomaly"] is None)
        if m:
            side = v["anomaly"]["params"].get("side")
            assert m["params"].get("side") == {"left": "right", "right": "left"}.get(side, side)
        if v["anomaly"] and v["anomaly"]["type"] == "skinning_error":
            prm = v["anomaly"]["params"]
            assert prm["kind"] in ("swap", "invert", "collapse") and prm["limb"] in ("arm", "leg")


def test_anomalies_edit_only_their_window():
    for kind in ("data_quality", "mild_deviation"):
        for i in range(6):
            clean = clips.make_clip(i, 5, anomaly=None)
            bad = clips.make_clip(i, 5, anomaly=kind)
            a, b = bad.anomaly["params"]["window"]
            d = np.abs(bad.joints - clean.joints).max(axis=(1, 2))
            assert d[a:b + 1].max() > 0.01, (kind, bad.anomaly)
            outside = np.r_[d[:a], d[b + 2:]]
            assert outside.size == 0 or outside.max() < 1e-6, (kind, bad.anomaly)
            assert K.bone_length_error(bad.joints) < 1e-9
        skin = clips.make_clip(0, 5, anomaly="skinning_error")
        assert np.array_equal(skin.joints, clips.make_clip(0, 5).joints)     # applied at render time


def test_cleaning_rules_catch_some_mild_deviations_but_not_all():
    """Paper App. C: head tilt > 30 deg from vertical, foot-knee angle outside [75, 180] deg."""
    caught = []
    for i in range(40):
        c = clips.make_clip(i, 9, anomaly="mild_deviation")
        j = c.joints
        a, b = c.anomaly["params"]["window"]
        mid = 0.5 * (j[:, 16] + j[:, 17])
        head = P.angle_between(j[:, 15] - mid, np.array([0.0, 1.0, 0.0]))
        fk = K.joint_angles(j)["foot_knee"]
        bad = (head > 30) | (fk < 75).any(-1) | (fk > 180).any(-1)
        caught.append(bool(bad[a:b + 1].mean() > 0.3))
    assert 0 < sum(caught) < len(caught)


def test_bad_inputs_give_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="n_base"):
        build_dataset(small_cfg(n_base=0), tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="n_base"):
        build_dataset(small_cfg(n_base=-3), tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="unknown profile"):
        config.load("huge")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "f.txt").write_text("x")
    with pytest.raises(ValueError, match="empty or missing folder"):
        build_dataset(small_cfg(), tmp_path / "full", progress=False)
    with pytest.raises(ValueError, match="is a file"):
        build_dataset(small_cfg(), tmp_path / "full" / "f.txt" / "sub", progress=False)
    with pytest.raises(ValueError, match="anomaly_rate"):
        build_dataset(small_cfg(anomaly_rate=1.5), tmp_path / "y", progress=False)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_ensure_dataset_builds_once(tmp_path, monkeypatch):
    from motionduet_lite import synth
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    root = synth.ensure_dataset("smoke", ["data.n_base=3"])
    stamp = (root / "metadata.json").stat().st_mtime_ns
    assert synth.ensure_dataset("smoke", ["data.n_base=3"]) == root
    assert (root / "metadata.json").stat().st_mtime_ns == stamp
    synth.ensure_dataset("smoke", ["data.n_base=4"])
    assert len(read_ids(root, "all")) == 8
    meta = __import__("json").loads((root / "metadata.json").read_text())
    meta["generator"]["code"] = "other-code"                               # made by another generator version
    (root / "metadata.json").write_text(__import__("json").dumps(meta))
    assert not synth.dataset_matches(root, config.load("smoke", ["data.n_base=4"]).data)
    synth.ensure_dataset("smoke", ["data.n_base=4"])
    assert synth.dataset_matches(root, config.load("smoke", ["data.n_base=4"]).data)
    assert not [p for p in root.parent.iterdir() if p.name != "data"]      # no temporary folders left


def test_cli_build_and_stats(tmp_path, capsys):
    from motionduet_lite.cli import main
    out = tmp_path / "d"
    assert main(["data", "build", "--profile", "smoke", "--set", "data.n_base=3", "--out", str(out), "--quiet"]) == 0
    assert main(["data", "stats", str(out), "--sample", "3"]) == 0
    assert "vocabulary_lemmas" in capsys.readouterr().out
    assert main(["data", "build", "--profile", "smoke", "--out", str(out), "--quiet"]) == 2


def test_every_phrase_parses_and_inflects():
    """Every action's phrases at every detail level parse into tagged tokens with correct verb forms."""
    assert [CAP.inflect(v, "ing") for v in ("jog", "dance", "tiptoe", "sidestep")] == ["jogging", "dancing", "tiptoeing", "sidestepping"]
    assert [CAP.inflect(v, "past") for v in ("run", "throw", "wind", "walk")] == ["ran", "threw", "wound", "walked"]
    rng = np.random.default_rng(0)
    for name in A.ACTION_NAMES:
        for i in range(6):
            p = A.ACTIONS[name].sample(np.random.default_rng([2, i]))
            for detail in (0, 1, 2):
                for form in ("3sg", "ing", "past"):
                    toks = CAP.parse(CAP.phrase(name, p, detail, "his/DET", rng).replace("{poss}", "his/DET"), form)
                    assert toks[0][1] == "VERB" and all(t[1] in UPOS for t in toks), (name, toks)
