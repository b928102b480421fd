"""What the training-seed grid cost and covers, from the grid log and the stage logs of the runs that trained it.

    python scripts/seed_grid_report.py --stage-log LOG.json [--stage-log LOG2.json ...] [--out results/lite/seed_grid.json]

The seed grid is the denoisers stage with `--set exp.seeds=1,2,3,4 exp.seed_runs=claims`: every row a claim
compares, trained again with seeds 1-4 (`<run>@seed<k>`, same initialisation and batch order for every run of
one seed), so that the claims judge on intervals over training seeds. It does not fit the 3-hour lite budget
beside the rest of the pipeline, so it is its own command; this report gives its measured time. Each stage log
(`.cache/lite/reproduce/stages.json` after one invocation) gives the wall time of its denoisers stage and the
runs it was told to train; results/lite/runs/grid_log.json gives each run's training and evaluation seconds.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
# The stage logs of runs made before the stage log recorded the machine have no CPU: the report then names the
# CPU it runs on, so run it on the machine that trained the grid.


def report(grid_log: dict, stage_logs: list[dict]) -> dict:
    parts, names = [], []
    for log in stage_logs:
        d = log["denoisers"]
        runs = next((o.split("=", 1)[1].split(",") for o in d["overrides"] if o.startswith("exp.runs=")), [])
        seeds = next((o.split("=", 1)[1] for o in d["overrides"] if o.startswith("exp.seeds=")), "")
        parts.append({"overrides": d["overrides"], "runs": len(runs), "wall_s": d["seconds"],
                      "machine": d.get("machine")})
        names += runs
    logged = [grid_log[n] for n in names if n in grid_log]
    rows = sorted({n.split("@")[0] for n in names if "@seed" in n})
    from motionduet_lite.repro.reproduce import machine
    cpu = next((p["machine"]["cpu"] for p in parts if p.get("machine")), None) or machine()["cpu"]
    return {"command": "motionduet-lite reproduce --profile lite --only denoisers tables --set exp.seeds=1,2,3,4 "
                       "exp.seed_runs=claims",
            "seeds": seeds, "rows_with_replicas": rows,
            "replicas": sum("@seed" in n for n in names), "other_runs": [n for n in names if "@seed" not in n],
            "invocations": parts, "wall_s": round(sum(p["wall_s"] for p in parts), 1),
            "train_s": round(sum(e.get("trained_s", 0.0) for e in logged), 1),
            "eval_s": round(sum(e.get("eval_s", 0.0) for e in logged), 1),
            "workers": 2, "cpu": cpu}


def readme_sentence(d: dict) -> str:
    m = d["cpu"]
    return (f"This run's seed grid trained {d['replicas']} replicas (seeds {d['seeds'].replace(',', ', ')} of "
            f"{len(d['rows_with_replicas'])} rows) and {len(d['other_runs'])} other runs in "
            f"{d['wall_s'] / 3600:.2f} h on 2 cores ({m}; {d['train_s'] / 3600:.2f} core-hours of training and "
            f"{d['eval_s'] / 3600:.2f} of evaluation, `results/lite/seed_grid.json`).")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stage-log", action="append", required=True, help="a stage log of one invocation (repeatable)")
    ap.add_argument("--grid-log", default=str(REPO / "results" / "lite" / "runs" / "grid_log.json"))
    ap.add_argument("--out", default=str(REPO / "results" / "lite" / "seed_grid.json"))
    a = ap.parse_args()
    from motionduet_lite import io as mio
    d = report(json.loads(Path(a.grid_log).read_text()), [json.loads(Path(p).read_text()) for p in a.stage_log])
    mio.save_json(a.out, d)
    print(readme_sentence(d))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
