"""Same seed, same bytes: two `reproduce --profile smoke` runs in fresh caches agree on every weight file, every
result and the claims. Only what is measured rather than computed may differ: seconds (and the inference-time
table), and the absolute path of the cache the weights were written to (stripped before comparing).
Two smoke reproductions: about 3 minutes on a free 2-core machine (15 minutes measured on a busy one)."""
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


def _run(cache: Path, monkeypatch) -> dict[str, str]:
    monkeypatch.setenv("MOTIONDUET_CACHE", str(cache))
    assert cli.main(["reproduce", "--profile", "smoke"]) == 0
    return _digest(cache)


@pytest.mark.render
def test_two_fresh_smoke_reproductions_give_the_same_bytes(tmp_path, monkeypatch):
    a = _run(tmp_path / "a", monkeypatch)
    b = _run(tmp_path / "b", monkeypatch)
    assert any(k.endswith(".safetensors") and "encoders" in k for k in a)       # the video encoders are covered
    assert any("runs/results" in k for k in a) and any(k.endswith("claims.json") for k in a)
    assert sorted(a) == sorted(b), "the two runs wrote different files"
    differ = sorted(k for k in a if a[k] != b[k])
    assert not differ, f"{len(differ)} of {len(a)} files differ between two identical runs: {differ[:8]}"
