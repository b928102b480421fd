import json
"""The quality ladder (studies/quality.py) end to end in the smoke profile: real, VAE reconstruction, the shipped
model and a run folder found in the cache; its JSON shape and its markdown table."""
import numpy as np
import pytest

from motionduet_lite import config as C
from motionduet_lite import io as mio
from motionduet_lite.studies import quality as Q
from motionduet_lite.pipeline import MotionDuetPipeline


def test_per_item_metrics_on_known_motions():
    t = np.linspace(0, 1, 40)
    src = np.zeros((40, 22, 3))
    src[:, :, 2] = 2.0 * t[:, None]                                    # every joint travels 2 m along +Z
    half = src * 0.5
    assert Q.travel_ratios([half], [src]).tolist() == [0.5]
    assert Q.travel_ratios([half], [src * 0.1]).size == 0              # sources under 0.5 m are not counted
    moved = src.copy()
    moved[:, 5] += np.array([0.0, 0.03, 0.04])                         # one joint 50 mm off: 50 / 22 mm
    assert Q.mpjpe_mm(moved, src) == pytest.approx(50 / 22)
    assert Q.bootstrap_median_ci(np.ones(10)) == 0.0
    m, half_ci = Q.mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and half_ci == pytest.approx(4.302653 / np.sqrt(3), rel=1e-6)     # Student-t, 2 df


def _walker(speed: float, lead: float, frames: int = 60) -> np.ndarray:
    """A body facing +Z (hips and shoulders across X) moving at `speed` m/s, its ankles leading each other by
    +-`lead` m along the facing in a sine over the clip (0: a glide)."""
    j = np.zeros((frames, 22, 3))
    j[:, 1, 0], j[:, 2, 0], j[:, 16, 0], j[:, 17, 0] = 0.1, -0.1, 0.2, -0.2   # left at +X: facing +Z
    j[:, :, 1] = 1.0
    j[:, [7, 8, 10, 11], 1] = 0.05
    j[:, :, 2] = speed * np.arange(frames)[:, None] / 20.0
    swing = lead * np.sin(np.linspace(0, 6 * np.pi, frames))
    j[:, 7, 2] += swing
    j[:, 8, 2] -= swing
    return j


def test_gait_metrics_measure_steps_and_pace():
    walks = [_walker(1.5, 0.3), _walker(0.8, 0.3), _walker(1.5, 0.0), _walker(0.8, 0.3)]
    caps = ["a person walks forward quickly.", "a person walks forward slowly.", "a person waves.",
            "a person walks forward slowly."]
    g = Q.gait_metrics(walks, caps, [True] * 4)
    assert g["stride_items"] == 3 and g["stride_m"] == pytest.approx(0.6 * np.sqrt(0.5), rel=0.05)   # sd of 2 x 0.3 sin
    assert g["pace_items"] == [1, 2] and g["pace_ratio"] == pytest.approx(1.5 / 0.8, rel=0.02)
    glide = Q.gait_metrics([_walker(1.5, 0.0)], ["a person walks forward quickly."], [True])
    assert glide["stride_m"] < 0.01 and glide["pace_ratio"] is None                       # no slow walk to compare
    assert Q.gait_metrics(walks, caps, [False] * 4)["stride_items"] == 0                 # compositions not scored


def test_quality_ladder_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    cfg = C.load("smoke")
    run = tmp_path / "smoke" / "runs" / "denoisers" / "baseline-0123456789ab" / "pipeline"
    MotionDuetPipeline.from_config(cfg).save_pretrained(run)                      # an (untrained) run folder to be found
    out = tmp_path / "quality.json"
    res = Q.build("smoke", [], out=out, progress=False)
    assert mio.load_json(out)["rows"].keys() == res["rows"].keys() and set(res) >= {"config", "attribute_checks"}
    rows = res["rows"]
    assert list(rows)[:3] == ["real", "vae_reconstruction", "ours_filtered_text_only"]
    assert "baseline_text_only" in rows
    for name, row in rows.items():
        for k in ("r1", "r2", "r3", "fid", "mm_dist", "diversity", "skate_ratio", "attribute_accuracy"):
            assert k in row and f"{k}_ci" in row, (name, k)
        assert 0.0 <= row["r1"] <= row["r2"] <= row["r3"] <= 1.0
    assert "mpjpe_mm" in rows["vae_reconstruction"] and "mpjpe_mm" not in rows["real"]
    assert "multimodality" in rows["ours_filtered_text_only"] and "multimodality" not in rows["real"]
    assert rows["real"]["root_travel_ratio"] == 1.0
    v = res["attribute_checks"]
    assert all(v["checks"][k]["accuracy"] >= 0.95 for k in v["kept"])
    assert rows["real"]["attribute_accuracy"] >= 0.95                  # ground truth passes its own kept checks
    table = (tmp_path / "smoke" / "figures" / "table_quality.md").read_text()
    assert "| vae_reconstruction |" in table and "| baseline_text_only |" in table


def test_test_clip_rows_of_a_text_only_model_have_no_video_row(tmp_path):
    from motionduet_lite import paths
    cfg = C.load("smoke", ["denoiser.fusion=none"])
    folder = tmp_path / "text_only"
    MotionDuetPipeline.from_config(cfg).save_pretrained(folder)
    import json
    from safetensors import safe_open
    from safetensors.torch import save_file
    with safe_open(str(paths.weights_dir() / "lite" / "test_clips.safetensors"), "pt") as f:   # two of the clips
        meta = f.metadata()
        save_file({k: f.get_tensor(k)[:2].contiguous() for k in f.keys()}, str(tmp_path / "clips.safetensors"),
                  {**meta, "ids": json.dumps(json.loads(meta["ids"])[:2]),
                   "captions": json.dumps(json.loads(meta["captions"])[:2])})
    clips = tmp_path / "clips.safetensors"
    mean, std = np.zeros(263, np.float32), np.ones(263, np.float32)
    rows = Q._test_clip_rows(folder, clips, {}, mean, std, [], 2)
    assert list(rows) == ["ours_filtered_text_only@test_clips"] and rows[list(rows)[0]]["video"] is False


def test_run_folders_name_every_length_and_prediction_of_one_run(tmp_path, monkeypatch):
    from motionduet_lite.studies import quality
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    root = tmp_path / "lite" / "runs" / "denoisers"
    for folder, steps, pred in (("baseline-aaa", 2000, "sample"), ("baseline-bbb", 12000, "epsilon"),
                                ("fusion__duet-ccc", 2000, "sample")):
        (root / folder / "pipeline").mkdir(parents=True)
        (root / folder / "pipeline" / "config.json").write_text(json.dumps(
            {"denoiser": {"steps": steps}, "diffusion": {"prediction": pred}}))
    found = quality.run_folders("lite")
    assert set(found) == {"baseline[x0, 2000 steps]_text_only", "baseline[eps, 12000 steps]_text_only",
                          "fusion:duet_text_only"}
    assert found["fusion:duet_text_only"].parent.name == "fusion__duet-ccc"
    # one folder of a run selected by its folder name keeps the plain name; the same settings twice (another VAE)
    # are told apart by folder name
    assert set(quality.run_folders("lite", ["baseline-bbb", "fusion:duet"])) == {"baseline_text_only",
                                                                                "fusion:duet_text_only"}
    (root / "baseline-ddd" / "pipeline").mkdir(parents=True)
    (root / "baseline-ddd" / "pipeline" / "config.json").write_text(json.dumps(
        {"denoiser": {"steps": 12000}, "diffusion": {"prediction": "epsilon"}}))
    assert set(quality.run_folders("lite", ["baseline-bbb", "baseline-ddd"])) == {
        "baseline[eps, 12000 steps]_text_only", "baseline-ddd_text_only"}


def test_the_reconstruction_row_must_come_from_the_configs_vae(tmp_path, monkeypatch):
    """A lite pipeline trained on another VAE than the lite profile's may not give the profile's ladder its VAE row
    unless told so, and the error names the settings that select that VAE."""
    import dataclasses
    import json

    from motionduet_lite import config
    from motionduet_lite.studies import quality
    monkeypatch.setenv("MOTIONDUET_CACHE", str(tmp_path))
    other = dataclasses.replace(config.load("lite").vae, finetune_cycles=2, restarts=())
    shipped = tmp_path / "ours_filtered"
    shipped.mkdir()
    (shipped / "config.json").write_text(json.dumps({"profile": "lite", "vae": dataclasses.asdict(other)}))
    with pytest.raises(ValueError, match=r"ours_filtered/config\.json: its VAE is not this config's "
                                         r"\(vae\.finetune_cycles=2, vae\.restarts=\"\" there\)"):
        quality.build("lite", [], shipped=shipped, protocol=False, include_runs=False, progress=False,
                      out=tmp_path / "q.json")
