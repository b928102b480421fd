"""Same seed, same bytes: two `reproduce --profile smoke` runs in fresh caches agree on every weight file and every
result. Only what is measured rather than computed may differ: seconds (and the inference-time table), and the
absolute path of the cache the weights were written to (stripped before comparing).

The first run is the session's `smoke_reproduction` (the whole grid; shared with test_reproduce, whose resume must
not change a byte of it). The second runs every stage again in a new cache, but trains only a cross-section of
the grid (SECOND_RUNS: text-only, video with DASH on the filtered split, attention fusion, InfoNCE, the random-drop
control, the distilled encoder's features and the guidance sweep that samples a trained run); each of its weight
and result files must equal the first run's. The claims and tables are pure functions of the results (their
bytes are checked from the committed results in test_keys). About 1.5 minutes on a free 2-core machine.
"""
import hashlib
import json
from pathlib import Path

import pytest

from motionduet_lite import cli

VOLATILE = {"seconds", "weights", "runs_s", "aits_s", "poses_per_s", "device", "aits_interval"}


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [_strip(v) for v in x]
    return x


def _digest(root: Path) -> dict[str, str]:
    """{relative path: sha256} of every weight file, and of every result / claims JSON without volatile fields."""
    out = {}
    smoke = root / "smoke"
    for p in sorted(smoke.rglob("*.safetensors")):
        out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    for p in sorted((smoke / "runs" / "results").glob("*.json")) + [smoke / "figures" / "claims.json"]:
        text = json.dumps(_strip(json.loads(p.read_text())), sort_keys=True)
        out[str(p.relative_to(root))] = hashlib.sha256(text.encode()).hexdigest()
    for p in sorted((smoke / "figures").glob("table_*.csv")):
        if p.name == "table_inference.csv":                 # a timing measurement
            continue
        out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


SECOND_RUNS = ("ours_filtered", "baseline", "fusion:concat+cross_attn", "loss:infonce", "baseline_random_drop",
               "encoder_distilled", "sweep:cfg")


def _run(cache: Path, monkeypatch, overrides=()) -> dict[str, str]:
    monkeypatch.setenv("MOTIONDUET_CACHE", str(cache))
    assert cli.main(["reproduce", "--profile", "smoke", *overrides]) == 0
    return _digest(cache)


def _derived(key: str) -> bool:
    """Files computed from the whole set of results (differ when the second run trains only part of the grid)."""
    return key.endswith("claims.json") or "/figures/table_" in key


@pytest.mark.render
@pytest.mark.xdist_group("smoke_reproduction")
def test_two_fresh_smoke_reproductions_give_the_same_bytes(smoke_reproduction, tmp_path, monkeypatch):
    a = _digest(smoke_reproduction[0])
    b = _run(tmp_path / "b", monkeypatch, ["--set", "exp.runs=" + ",".join(SECOND_RUNS)])
    b = {k: v for k, v in b.items() if not _derived(k)}
    assert any(k.endswith(".safetensors") and "encoders" in k for k in b)       # the video encoders are covered
    assert sum("runs/results" in k for k in b) >= len(SECOND_RUNS)             # every run gave a result file
    missing = sorted(set(b) - set(a))
    assert not missing, f"the second run wrote files the first did not: {missing[:8]}"
    differ = sorted(k for k in b if a[k] != b[k])
    assert not differ, f"{len(differ)} of {len(b)} files differ between two identical runs: {differ[:8]}"
