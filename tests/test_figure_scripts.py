"""The studies behind the DASH-share figure, the gallery, the unseen-appearance figure and the VAE study's
scores: their pieces on known inputs (tests/test_studies.py runs each study end to end on smoke data)."""
import csv
import importlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

REPO = Path(__file__).resolve().parent.parent


def study(name):
    """The study module motionduet_lite/studies/<name>.py."""
    return importlib.import_module(f"motionduet_lite.studies.{name}")


def write_curve(path, rows, header=("step", "loss", "mld", "dash")):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def test_dash_share_reads_the_weighted_term_and_skips_runs_without_it(tmp_path):
    ds = study("dash_share")
    steps = np.arange(400)
    dash = np.where(steps < 100, 1.0, 1e-3)                  # the term collapses at step 100
    mld = np.full(400, 0.5)
    write_curve(tmp_path / "ours.csv", [(s, m + 0.1 * d, m, d) for s, m, d in zip(steps, mld, dash)])
    write_curve(tmp_path / "baseline.csv", [(s, 0.5, 0.5, 0.0) for s in steps])
    write_curve(tmp_path / "vae.csv", [(s, 1.0, 0.9, 0.1) for s in steps], header=("step", "loss", "rec", "kl"))
    runs = ds.collect(tmp_path)
    assert list(runs) == ["ours"]
    r = runs["ours"]
    assert r["lambda"] == pytest.approx(0.1)
    assert r["share_first_10pct"] == pytest.approx(0.1 / 0.6, rel=1e-6)      # steps 0..39: full term
    assert r["share_last_20pct"] == pytest.approx(1e-4 / 0.5001, rel=1e-6)
    assert r["dash_last_20pct"] == pytest.approx(1e-3)
    # the trailing 50-step mean holds 3 of the early steps (3 x 0.167 / 50 > 1%) until step 146
    assert r["below_1pct_after_step"] == 147
    write_curve(tmp_path / "bad.csv", [(0, "x", 0.5, 0.1)])
    with pytest.raises(ValueError, match=r"bad\.csv: column 'loss'"):
        ds.collect(tmp_path)


def test_committed_dash_share_is_what_the_committed_curves_give():
    ds = study("dash_share")
    for name in ("dash_share.json", "dash_share_before.json"):
        stored = json.loads((REPO / "results" / "lite" / name).read_text())
        runs = ds.collect(REPO / stored["curves"])
        assert set(runs) == set(stored["runs"]), name
        for n, r in runs.items():
            for k, v in stored["runs"][n].items():
                if v is None or isinstance(v, int):
                    assert r[k] == v, (name, n, k)
                else:
                    assert r[k] == pytest.approx(v, rel=1e-9, abs=1e-12), (name, n, k)


def test_motion_retrieval_ranks_each_generation_against_its_own_true_motion():
    ua = study("unseen_appearance")
    torch.manual_seed(0)
    true = torch.randn(64, 8)
    perfect = ua.retrieval(true.clone(), true)
    assert perfect["r1"] == 1.0 and perfect["r3"] == 1.0 and perfect["distance"] == 0.0 and perfect["n"] == 64
    shuffled = ua.retrieval(true[torch.randperm(64)], true)
    assert shuffled["r3"] < 0.3
    near = ua.retrieval(true + 0.05 * torch.randn(64, 8), true)
    assert near["r1"] == 1.0 and 0 < near["distance"] < 0.5


def test_recoloured_body_keeps_its_geometry_and_changes_every_part():
    ua = study("unseen_appearance")
    from motionduet_lite.render.body import build_body
    body = build_body()
    new = ua.recolour(body)
    assert np.array_equal(new.vertices, body.vertices) and np.array_equal(new.faces, body.faces)
    for i, p in enumerate(body.parts):
        m = body.part == i
        assert np.abs(new.colors[m].astype(int) - body.colors[m]).sum(1).mean() > 40, p.name
    left = [i for i, p in enumerate(body.parts) if p.side == "left" and p.name.endswith("thigh")][0]
    right = [i for i, p in enumerate(body.parts) if p.side == "right" and p.name.endswith("thigh")][0]
    assert not np.array_equal(new.colors[body.part == left][0], new.colors[body.part == right][0])  # sides differ


def test_gallery_categories_each_pick_a_single_action_caption():
    g = study("gallery")
    import re
    assert len(g.CATEGORIES) == 12 and len(g.COLUMNS) == 4
    cases = {"walk forward": "a person walks forward.", "walk backward": "walking backward.",
             "sit down": "the figure sits down.", "kick, right foot": "a person is kicking forward with the right foot.",
             "turn": "a man turning to face the other way.", "squat": "a man does three squats."}
    pats = dict(g.CATEGORIES)
    for label, cap in cases.items():
        assert re.search(pats[label], cap), label
    assert not re.search(pats["walk forward"], "walking forwards slowly while curving to the left.")
    assert not re.search(pats["jump"], "the man did four jumping jacks.")


class _EchoVAE(torch.nn.Module):
    """A stand-in VAE for the study's scores: the latent is the normalised input, decode returns f(latent)."""
    def __init__(self, f):
        super().__init__()
        self.f = f

    def encode(self, x, lengths, sample=False):
        return x, x, x

    def decode(self, z, lengths, max_len=None):
        return self.f(z)


def test_vae_study_side_gain_is_one_for_a_copy_and_zero_for_a_mirror_average():
    """side_gain: the share of the left/right height differences a reconstruction keeps (studies/vae.py)."""
    from motionduet_lite import features as F
    from motionduet_lite.skeleton import mirror_joints
    from motionduet_lite.synth import ACTION_NAMES, action_example
    vs = study("vae")
    name = next(a for a in ("punch", "kick", "wave") if a in ACTION_NAMES)
    joints, _ = action_example(name, seed=1)
    feats = F.joints_to_features(joints, uniform=False)           # no retargeting: an exact mirror
    mirrored = F.joints_to_features(mirror_joints(joints), uniform=False)
    mean, std = feats.mean(0), feats.std(0) + 1e-2
    norm = lambda f: torch.from_numpy(((f - mean) / std).astype(np.float32))[None]   # noqa: E731

    def Fake(out):                          # decode returns a fixed motion: the clip, or the clip/mirror average
        return _EchoVAE(lambda z: out)

    clip = [("a", feats)]
    copy = vs.score(Fake(norm(feats)), clip, mean, std)
    assert copy["side_gain"] == pytest.approx(1.0, abs=1e-4) and copy["mpjpe_mm"] == pytest.approx(0.0, abs=0.5)
    sym = vs.score(Fake(norm((feats + mirrored) / 2)), clip, mean, std)   # heights are linear in the features
    assert abs(sym["side_gain"]) < 0.02
    half = vs.score(Fake(norm((3 * feats + mirrored) / 4)), clip, mean, std)
    assert half["side_gain"] == pytest.approx(0.5, abs=0.02)
