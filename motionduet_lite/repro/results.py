"""Stored run results: one JSON per evaluated model/setting, parsed and checked (format: repro/tables.py).

    results = load_results("runs/results")            # {key: Result}, a key per "name" and per "alias"
    save_protocol_results(dir, evaluate(...), names={"Real": "real_filtered"})   # one file per protocol row
Where a metric stores its replications ("values"), its interval is recomputed from them as the Student-t 95%
interval (eval/stats.py): files written before that change hold T2M's 1.96 * std / sqrt(n) in "interval".
Bad input (a missing or unknown metric, NaN, a key claimed twice, broken JSON) is an error naming the file.
Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .. import io as mio
from ..eval.stats import sampling_interval
from .keys import ResultKey
from .paper import METRICS

REQUIRED = METRICS[:-1]                    # MultiModality is optional (Real rows have none)


@dataclass
class Result:
    """One evaluated model/setting: metrics {name: (mean, interval)}."""
    name: str
    metrics: dict[str, tuple[float, float]]
    replications: int
    setting: dict = field(default_factory=dict)
    aliases: tuple[str, ...] = ()
    kind: str = "metrics"
    extra: dict = field(default_factory=dict)      # the whole JSON, for params / inference results
    source: str = ""                              # file it came from
    values: dict[str, tuple[float, ...]] = field(default_factory=dict)   # per metric: the replications, if stored


def _finite(x, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ValueError(f"{where}: expected a finite number, got {x!r}")
    return float(x)


def parse_result(d: Mapping, source: str = "<dict>") -> Result:
    """A result JSON (format in the module docstring) -> Result; clear errors for anything malformed."""
    if not isinstance(d, Mapping) or not isinstance(d.get("name"), str) or not d["name"]:
        raise ValueError(f"{source}: expected a JSON object with a non-empty string 'name'")
    kind, name = d.get("kind", "metrics"), d["name"]
    aliases = tuple(d.get("aliases", ()))
    if kind == "params":
        mods = d.get("modules")
        if not isinstance(mods, list) or not mods:
            raise ValueError(f"{source}: a params result needs a non-empty 'modules' list")
        for m in mods:
            if not isinstance(m, Mapping) or not isinstance(m.get("module"), str) or "params" not in m:
                raise ValueError(f"{source}: each module needs 'module' (str) and 'params' (int), got {m!r}")
            _finite(m["params"], f"{source}: module {m['module']!r} params")
        return Result(name, {}, 0, d.get("setting", {}), aliases, kind, dict(d), source)
    if kind == "inference":
        for k in ("aits_s", "poses_per_s"):
            _finite(d.get(k), f"{source}: inference '{k}'")
        for k in ("gflops", "gmacs"):
            if d.get(k) is not None:
                _finite(d[k], f"{source}: inference '{k}'")
        return Result(name, {}, 0, d.get("setting", {}), aliases, kind, dict(d), source)
    if kind != "metrics":
        raise ValueError(f"{source}: unknown kind {kind!r}; expected metrics | params | inference")
    for key in (name, *aliases):                      # every metrics result is named by a ResultKey (repro/keys.py)
        try:
            ResultKey.from_key(key)
        except ValueError as e:
            raise ValueError(f"{source}: {e}") from None
    metrics = d.get("metrics")
    if not isinstance(metrics, Mapping):
        raise ValueError(f"{source}: result {name!r} needs a 'metrics' object")
    unknown = sorted(set(metrics) - set(METRICS))
    if unknown:
        raise ValueError(f"{source}: result {name!r} has unknown metrics {unknown}; expected names from "
                         f"{', '.join(METRICS)}")
    missing = [m for m in REQUIRED if m not in metrics]
    if missing:
        raise ValueError(f"{source}: result {name!r} is missing metrics {missing} (required: {', '.join(REQUIRED)})")
    out, values = {}, {}
    for m, v in metrics.items():
        if not isinstance(v, Mapping) or "mean" not in v or "interval" not in v:
            raise ValueError(f"{source}: {name!r} {m}: expected {{'mean': x, 'interval': h}}, got {v!r}")
        mean = _finite(v["mean"], f"{source}: {name!r} {m} mean")
        half = _finite(v["interval"], f"{source}: {name!r} {m} interval")
        if half < 0:
            raise ValueError(f"{source}: {name!r} {m} interval must be >= 0, got {half}")
        if "values" in v:
            vals = v["values"]
            if not isinstance(vals, list) or not vals:
                raise ValueError(f"{source}: {name!r} {m} values: expected a non-empty list of numbers, got {vals!r}")
            values[m] = tuple(_finite(x, f"{source}: {name!r} {m} values[{i}]") for i, x in enumerate(vals))
            if len(values[m]) >= 2:      # the Student-t interval of the replications (older files: T2M's 1.96)
                half = sampling_interval(values[m]).half
        out[m] = (mean, half)
    n = d.get("replications")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"{source}: result {name!r} needs 'replications' >= 1, got {n!r}")
    return Result(name, out, n, dict(d.get("setting", {})), aliases, kind, {}, source, values)


def as_results(items) -> dict[str, Result]:
    """Results (dicts or Result) -> {key: Result}, one entry per name and per alias; a key claimed twice is an error."""
    out: dict[str, Result] = {}
    for i, it in enumerate(items):
        r = it if isinstance(it, Result) else parse_result(it, f"result #{i}")
        for key in (r.name, *r.aliases):
            if key in out:
                raise ValueError(f"result key {key!r} is claimed by both {out[key].source or out[key].name} "
                                 f"and {r.source or r.name}")
            out[key] = r
    return out


def load_results(results_dir) -> dict[str, Result]:
    """Every *.json under `results_dir` -> {key: Result}."""
    root = Path(results_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"expected a folder of result JSON files at {root}, found nothing")
    items = []
    for path in sorted(root.rglob("*.json")):
        r = parse_result(mio.load_json(path), str(path))
        r.source = str(path)
        items.append(r)
    return as_results(items)


def save_result(out_dir, name: str, metrics: Mapping, replications: int, setting: Mapping | None = None,
                aliases=()) -> Path:
    """Write one result JSON (validated first) as <out_dir>/<name>.json (':' in keys becomes '__')."""
    d = {"name": name, "aliases": list(aliases), "setting": dict(setting or {}), "replications": replications,
         "metrics": {m: dict(v) for m, v in metrics.items()}}
    parse_result(d, f"result {name!r}")
    return mio.save_json(Path(out_dir) / f"{name.replace(':', '__')}.json", d)


def save_protocol_results(out_dir, protocol_result: Mapping, names: Mapping[str, str] | None = None,
                          setting: Mapping | None = None, aliases: Mapping[str, list] | None = None) -> list[Path]:
    """One result JSON per row of eval/protocol.py `evaluate`'s output; `names` maps its row names to our keys."""
    rows = protocol_result.get("rows")
    if not isinstance(rows, Mapping) or not rows:
        raise ValueError("expected eval/protocol.py evaluate() output with a non-empty 'rows' object")
    n = protocol_result.get("protocol", {}).get("replications")
    names, aliases = dict(names or {}), dict(aliases or {})
    setting = {**dict(setting or {}), "protocol": dict(protocol_result.get("protocol", {}))}
    return [save_result(out_dir, names.get(row, row), metrics, n, setting, aliases.get(row, ()))
            for row, metrics in rows.items()]
