"""The weighted DASH term's share of the training loss, over training, for every run of the grid that uses it.

    motionduet-lite study dash_share [--curves results/lite/runs/curves] [--out results/lite/dash_share.json]
                                     [--figure figures/09_dash_share.png]

Reads the loss curves the grid commits (one CSV per run: step, loss, mld, dash[, dash_share]). The total loss
of a run is mld + lambda * dash, so the weighted term's share is (loss - mld) / loss at every step; runs whose
dash column is 0 throughout (no DASH) are left out. Writes, per run, the share averaged over windows of
training (the first 10%, 10-50%, the last 20%), the raw DASH term in the last 20%, and the first step from which the
share's trailing 50-step mean stays below 1% (None when it never does); and a figure of the share over training (moving mean over 50 steps, log scale).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .. import paths
from ..io import save_json
from ..viz import save_figure

REPO = paths.REPO_ROOT

WINDOWS = {"first_10pct": (0.0, 0.1), "10_to_50pct": (0.1, 0.5), "last_20pct": (0.8, 1.0)}
SMOOTH = 50
FLOOR = 0.01                       # "vanished": the share stays below 1% of the loss from some step on


def read_curve(path: Path) -> dict[str, np.ndarray]:
    """One losses.csv as arrays; names the file and the column when one is missing or not a number."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no rows")
    out = {}
    for col in ("step", "loss", "mld", "dash"):
        if col not in rows[0]:
            raise ValueError(f"{path}: no column {col!r} (columns: {', '.join(rows[0])})")
        try:
            out[col] = np.array([float(r[col]) for r in rows])
        except ValueError as e:
            raise ValueError(f"{path}: column {col!r}: {e}") from None
    return out


def share_of(curve: dict[str, np.ndarray]) -> np.ndarray:
    """(loss - mld) / loss per step: the weighted DASH term's share of the total loss."""
    loss = curve["loss"]
    return np.where(loss > 0, (loss - curve["mld"]) / np.maximum(loss, 1e-12), 0.0)


def summarise(curve: dict[str, np.ndarray]) -> dict:
    s, n = share_of(curve), len(curve["step"])
    out = {"steps": n}
    for name, (a, b) in WINDOWS.items():
        lo, hi = int(a * n), max(int(b * n), int(a * n) + 1)
        out[f"share_{name}"] = float(s[lo:hi].mean())
    lo = int(0.8 * n)
    out["dash_last_20pct"] = float(curve["dash"][lo:].mean())
    out["mld_last_20pct"] = float(curve["mld"][lo:].mean())
    lam = (curve["loss"] - curve["mld"])[lo:].sum() / max(curve["dash"][lo:].sum(), 1e-12)
    out["lambda"] = float(round(lam, 4))
    k = min(SMOOTH, n)
    trailing = np.convolve(s, np.ones(k) / k, mode="valid")          # index i: the mean of steps i .. i+k-1
    above = np.nonzero(trailing >= FLOOR)[0]
    # the first step from which the trailing mean stays below FLOOR (None: it never does)
    out["below_1pct_after_step"] = (None if len(above) and above[-1] == len(trailing) - 1 else
                                    int(curve["step"][above[-1] + k]) if len(above) else int(curve["step"][k - 1]))
    return out


def collect(curves: Path) -> dict[str, dict]:
    runs = {}
    for path in sorted(curves.glob("*.csv")):
        with open(path, newline="") as f:
            header = next(csv.reader(f), [])
        if "dash" not in header:                    # the VAE's and the encoders' curves
            continue
        curve = read_curve(path)
        if not np.any(curve["dash"] != 0):
            continue
        runs[path.stem.replace("__", ":")] = summarise(curve) | {"_curve": curve}
    return runs


def plot(runs: dict[str, dict], path: Path) -> Path:
    fig = Figure(figsize=(7.5, 4.2), dpi=100)
    ax = fig.subplots()
    seeds = [n for n in runs if "@seed" in n]
    for name, r in runs.items():
        if name in seeds:
            continue
        c = r["_curve"]
        s = share_of(c)
        k = min(SMOOTH, len(s))
        y = np.convolve(s, np.ones(k) / k, mode="valid")
        ax.plot(c["step"][k - 1:], np.maximum(y, 1e-6), lw=1.2, label=f"{name} (λ={r['lambda']:g})")
    ax.set_yscale("log")
    ax.axhline(FLOOR, color="0.5", ls=":", lw=1)
    ax.set_xlabel("training step")
    ax.set_ylabel("λ·DASH / total loss (moving mean, 50 steps)")
    ax.set_title("The weighted DASH term's share of the training loss")
    ax.legend(fontsize=7, ncol=2, loc="lower left")
    fig.tight_layout()
    return save_figure(fig, path)


def readme_sentence(data: dict, runs=("ours_filtered", "lambda_dash:100", "loss:token")) -> str:
    """The README's sentence on the DASH share, generated from the JSON (tests/test_readme_numbers.py checks it)."""
    parts = []
    for n in runs:
        r = data["runs"].get(n)
        if r is None:
            continue
        after = r["below_1pct_after_step"]
        tail = ("and stays below 1% from step " + f"{after:,}") if after is not None else "and never stays below 1%"
        parts.append(f"`{n}` (λ = {r['lambda']:g}) {100 * r['share_first_10pct']:.2f}% of the loss in the first 10% "
                     f"of training, {100 * r['share_last_20pct']:.3f}% in the last 20% {tail}")
    return "; ".join(parts)


def write(curves: str, out: str, figure: str) -> dict:
    """The study: the JSON `out` and the figure `figure` from the curves in `curves` (each relative to the
    repository or absolute; `curves` is stored as given)."""
    folder = Path(curves) if Path(curves).is_absolute() else REPO / curves
    runs = collect(folder)
    if not runs:
        raise ValueError(f"{folder}: no curve with a DASH term")
    plot(runs, REPO / figure)
    table = {n: {k: v for k, v in r.items() if k != "_curve"} for n, r in runs.items()}
    data = {"about": __doc__.split("\n")[0], "curves": curves, "floor": FLOOR, "smooth_steps": SMOOTH, "runs": table}
    save_json(REPO / out, data)
    return data


def add_arguments(p) -> None:
    p.add_argument("--curves", default="results/lite/runs/curves")
    p.add_argument("--out", default="results/lite/dash_share.json")
    p.add_argument("--figure", default="figures/09_dash_share.png")


def run(args) -> int:
    table = write(args.curves, args.out, args.figure)["runs"]
    for n, r in table.items():
        print(f"{n:34s} λ={r['lambda']:<6g} share first 10% {r['share_first_10pct']:.4f}  10-50% "
              f"{r['share_10_to_50pct']:.4f}  last 20% {r['share_last_20pct']:.4f}  (DASH {r['dash_last_20pct']:.4f})")
    return 0
