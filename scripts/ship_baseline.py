"""Ship a text-only baseline of the convergence study as weights/lite/baseline (the best text-only lite model).

    python scripts/ship_baseline.py "baseline[vae.finetune_steps=6000][vae.finetune_decay=1600]@12000"

Reads the row of results/lite/convergence.json (written by scripts/denoiser_convergence.py), loads the pipeline
its run saved in <cache>/lite/runs/denoisers/<folder>/pipeline, and saves it with a model card whose quality is
that row's auto-guided result (the pipeline samples with auto-guidance by default).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from motionduet_lite import io as mio  # noqa: E402
from motionduet_lite import paths  # noqa: E402
from motionduet_lite.pipeline import MotionDuetPipeline  # noqa: E402

CONVERGENCE = REPO / "results" / "lite" / "convergence.json"


def card(key: str, row: dict, notes: str) -> dict:
    from motionduet_lite import config as C
    data = C.load("lite").data
    n_clips = data.n_base * (2 if data.mirror else 1)
    res = row["rows"]["baseline_auto"]
    return {"data": f"the project's generated HumanML3D-format data, profile lite ({n_clips:,} clips with mirrors), "
                    "all training clips; text only (no video)",
            "quality": res, "quality_source": "results/lite/convergence.json",
            "quality_row": key,
            "quality_note": f"row {key}, result baseline_auto: text only, guidance auto",
            "notes": notes}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("row", help="a row key of results/lite/convergence.json")
    p.add_argument("--notes", default="", help="the model card's notes")
    p.add_argument("--out", default=str(REPO / "weights" / "lite" / "baseline"))
    a = p.parse_args(argv)
    rows = mio.load_json(CONVERGENCE)["rows"]
    if a.row not in rows:
        raise SystemExit(f"{CONVERGENCE}: no row {a.row!r}; rows: {', '.join(rows)}")
    row = rows[a.row]
    src = paths.cache_root() / "lite" / "runs" / "denoisers" / row["folder"] / "pipeline"
    if not (src / "config.json").is_file():
        raise SystemExit(f"{src}: no trained pipeline (run scripts/denoiser_convergence.py first)")
    pipe = MotionDuetPipeline.load(src)
    pipe.card = {}
    out = pipe.save_pretrained(Path(a.out), card(a.row, row, a.notes))
    print(f"shipped {a.row} ({src}) to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
