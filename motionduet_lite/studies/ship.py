"""Ship a model of the convergence study as weights/lite/<run> (a longer-trained model than the grid's).

    python scripts/ship_model.py "baseline[vae.finetune_steps=6000][vae.finetune_decay=1600]@12000"
    python scripts/ship_model.py "ours_filtered[vae.finetune_steps=6000][vae.finetune_decay=1600]@12000"
    python scripts/ship_model.py ROW --out weights/lite/elsewhere --notes "..."

Reads the row of results/lite/convergence.json (written by scripts/denoiser_convergence.py), loads the pipeline
its run saved in <cache>/lite/runs/denoisers/<folder>/pipeline, and saves it (default: weights/lite/<run>) with a
model card whose quality is that row's auto-guided result (denoiser_convergence.main_row: `<run>_auto` for a
text-only run, the run's own row, text + video, for a run with video; the pipeline samples with auto-guidance
by default). A folder shipped this way is not overwritten by scripts/collect_lite_results.py, which otherwise
copies the grid's ours_filtered there.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "scripts"))
from denoiser_convergence import main_row  # noqa: E402
from motionduet_lite import io as mio  # noqa: E402
from motionduet_lite import paths  # noqa: E402
from motionduet_lite.pipeline import MotionDuetPipeline  # noqa: E402

CONVERGENCE = REPO / "results" / "lite" / "convergence.json"
SOURCE = "results/lite/convergence.json"         # the card's quality_source for a model shipped by this script


def data_text(run_name: str) -> str:
    """What the run trained on, in the model card's words."""
    from motionduet_lite import config as C
    from motionduet_lite.repro.runs import find_run
    cfg = C.load("lite")
    n_clips = cfg.data.n_base * (2 if cfg.data.mirror else 1)
    _, run = find_run(cfg, run_name)
    split = ("training split filtered by the automated cleaning "
             f"(landmarks: {cfg.clean.landmarks})" if run.split == "filtered" else "all training clips")
    video = ("text only (no video)" if run.denoiser.get("fusion", cfg.denoiser.fusion) == "none"
             else f"video features from the {run.encoder} lite video encoder")
    return f"the project's generated HumanML3D-format data, profile lite ({n_clips:,} clips with mirrors), {split}; {video}"


def card(key: str, row: dict, notes: str) -> dict:
    res_key = main_row(row)
    what = "text only" if res_key.endswith("_auto") else "text + video"
    return {"data": data_text(row["run"]), "quality": row["rows"][res_key], "quality_source": SOURCE,
            "quality_row": key, "quality_note": f"row {key}, result {res_key}: {what}, guidance auto",
            "notes": notes}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("row", help="a row key of results/lite/convergence.json")
    p.add_argument("--notes", default="", help="the model card's notes")
    p.add_argument("--out", default=None, help="the folder (default weights/lite/<run>)")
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
    out = Path(a.out) if a.out else REPO / "weights" / "lite" / row["run"]
    out = pipe.save_pretrained(out, card(a.row, row, a.notes))
    print(f"shipped {a.row} ({src}) to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
