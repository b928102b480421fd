"""Each notebook's opening cell states how long it runs and shows its key figure, from committed files, so a
reader on the code host sees a plot without running anything and neither can go stale.

    python -m motionduet_lite.teach.run_times            # rewrite those two paragraphs of every notebook
    python -m motionduet_lite.teach.run_times --check    # exit 1, naming the notebook, where one disagrees

The measurements are results/notebook_times.tsv (benchmarks/time_notebooks.sh; teach/key_figures.read_times
reads it). A notebook's opening markdown cell holds one paragraph that starts with RUNS_IN; `sentence` writes
it from the notebook's row and its solutions' row, and `check` compares the two. A notebook without a row says
so instead of a number. The paragraph after it (KEY_FIGURE) shows the notebook's key figure
(teach/key_figures.py: drawn from the committed lite results, kept current by `motionduet-lite figures --check`).
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path

from .. import paths
from .key_figures import FIGURES, KEY_FIGURES, TIMES, read_times, shown

RUNS_IN = "**Runs in**"
OLDER = ("**Runs in:**", "**How long:**")      # earlier wordings that `write` replaces too
KEY_FIGURE = "**Key figure**"
NOTEBOOKS = paths.REPO_ROOT / "notebooks"


def _seconds(row: Mapping | None) -> str | None:
    if row is None:
        return None
    s = float(row["wall_s"])
    return f"{s:.0f} s" if s < 90 else f"{s / 60:.1f} min"


def sentence(times: Mapping[str, dict], notebook: str) -> str:
    """The run-time paragraph of notebook `notebook` (its stem, e.g. "05_duet") from `times` (read_times)."""
    own = _seconds(times.get(f"notebooks/{notebook}.ipynb"))
    sol = _seconds(times.get(f"notebooks/solutions/{notebook}_solutions.ipynb"))
    if own is None:
        return f"{RUNS_IN}: not measured yet (`{TIMES}` has no row for this notebook)."
    tail = f"; its solutions notebook {sol}" if sol else ""
    return (f"{RUNS_IN} {own} in the smoke profile{tail} (one headless run, `{TIMES}`, whose header says on "
            "which machine and with which caches).")


def figure_sentence(notebook: str) -> str | None:
    """The key-figure paragraph of notebook `notebook`: its title and the image, relative to notebooks/."""
    figs = [f for f in KEY_FIGURES if f.notebook == notebook]
    if not figs:
        return None
    f = figs[0]
    where = ("drawn from the committed lite results by `motionduet-lite figures`" if f.numbers is not None
             else f"made by `{f.made_by}`")
    return f"{KEY_FIGURE}: {f.title} ({where}).\n\n![{f.title}](../{FIGURES}/{shown(f)})"


def _paragraph_bounds(text: str, heads: tuple[str, ...] = (RUNS_IN,)) -> tuple[int, int] | None:
    """Where the run-time paragraph of a cell's text starts (a line starting with one of `heads`) and ends (a
    blank line, a line starting a new bold label, or the end)."""
    starts = [i for h in heads for i in [text.find(h)] if i >= 0 and (i == 0 or text[i - 1] == "\n")]
    if not starts:
        return None
    start = min(starts)
    ends = [i for i in (text.find("\n\n", start), text.find("\n**", start + 1)) if i >= 0]
    return start, min(ends) if ends else len(text)


def _first_markdown(nb: dict, path: Path) -> dict:
    cells = [c for c in nb.get("cells", []) if c.get("cell_type") == "markdown"]
    if not cells:
        raise ValueError(f"{path}: no markdown cell to state the run time in")
    return cells[0]


def check(times: Mapping[str, dict], folder: Path = NOTEBOOKS) -> list[str]:
    """One line per notebook whose opening cell lacks the run-time paragraph `sentence` gives."""
    bad = []
    for path in sorted(folder.glob("[0-9]*.ipynb")):
        text = "".join(_first_markdown(json.loads(path.read_text()), path)["source"])
        want = sentence(times, path.stem)
        span = _paragraph_bounds(text)
        if span is None:
            bad.append(f"{path}: the opening cell has no paragraph starting {RUNS_IN}")
        elif text[span[0]:span[1]] != want:
            bad.append(f"{path}: the run time says {text[span[0]:span[1]][:80]!r}..., {TIMES} gives {want[:80]!r}...")
        fig = figure_sentence(path.stem)
        if fig is not None and fig not in text:
            bad.append(f"{path}: the opening cell does not show its key figure as {fig.splitlines()[-1]!r}")
    return bad


def write(times: Mapping[str, dict], folder: Path = NOTEBOOKS) -> list[Path]:
    """Rewrite (or add, after the opening cell's first paragraph) each notebook's run-time paragraph."""
    changed = []
    for path in sorted(folder.glob("[0-9]*.ipynb")):
        raw = path.read_text()
        nb = json.loads(raw)
        cell = _first_markdown(nb, path)
        text = "".join(cell["source"])
        want = sentence(times, path.stem)
        span = _paragraph_bounds(text, (RUNS_IN, *OLDER))
        if span is None:
            cut = text.find("\n\n")
            new = text + "\n\n" + want if cut < 0 else text[:cut] + "\n\n" + want + text[cut:]
        else:
            new = text[:span[0]] + want + text[span[1]:]
        fig = figure_sentence(path.stem)
        if fig is not None and fig not in new:
            start = new.find(KEY_FIGURE)
            if start >= 0:                                   # the old paragraph and the image line after it
                end = new.find(")", new.find("![", start)) + 1
                new = new[:start] + fig + new[end:]
            else:
                at = new.find(want) + len(want)
                new = new[:at] + "\n\n" + fig + new[at:]
        if new == text:
            continue
        lines = new.split("\n")
        cell["source"] = [ln + "\n" for ln in lines[:-1]] + [lines[-1]]
        out = json.dumps(nb, indent=1, ensure_ascii=False) + "\n"
        tmp = path.with_suffix(".ipynb.partial")
        tmp.write_text(out)
        tmp.replace(path)
        changed.append(path)
    return changed


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--check", action="store_true", help="only compare; exit 1 where a notebook disagrees")
    p.add_argument("--times", default=str(paths.REPO_ROOT / TIMES))
    a = p.parse_args(argv)
    times = read_times(a.times)
    if a.check:
        bad = check(times)
        for line in bad:
            print(line, file=sys.stderr)
        return 1 if bad else 0
    for path in write(times):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
