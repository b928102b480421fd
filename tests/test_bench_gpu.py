"""benchmarks/bench_gpu.py on the CPU at tiny sizes: the GPU script's code path (pipeline .to(device), every
model's training step, the JSON it writes) runs in CI even where no GPU is."""
import importlib.util
import json
import math
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_bench_gpu_runs_on_cpu(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_gpu", REPO / "benchmarks" / "bench_gpu.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "bench.json"
    res = bench.main(["--device", "cpu", "--profiles", "smoke", "--batch", "2", "--train-batch", "2", "--steps", "2",
                      "--length", "16", "--repeats", "1", "--out", str(out)])
    saved = json.loads(out.read_text())
    assert saved["device"] == "cpu" and saved["paper"]["aits_s"] == 0.092
    p = saved["profiles"]["smoke"]
    assert p["pipeline"]["finite"] and p["pipeline"]["full"]["aits_s"] > 0 and p["pipeline"]["loop"]["aits_s"] > 0
    assert set(p["train_step"]) == {"vae", "denoiser", "video_encoder_pretrain", "evaluator"}
    for model, r in p["train_step"].items():
        assert r["finite"] and math.isfinite(r["loss"]) and r["step_s"] > 0 and r["params"] > 0, model
    assert "paper_size_vs_paper" not in saved                     # only when the paper profile ran
    assert res["profiles"]["smoke"]["pipeline"]["params"] == p["pipeline"]["params"]
