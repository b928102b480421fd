"""Ship a model of the convergence study as weights/lite/<run> (a longer-trained model than the grid's).

    motionduet-lite study ship "baseline[vae.finetune_steps=6000][vae.finetune_decay=1600]@12000"
    motionduet-lite study ship "ours_filtered[vae.finetune_steps=6000][vae.finetune_decay=1600]@12000"
    motionduet-lite study ship ROW --out weights/lite/elsewhere --notes "..."

ROW is a row of results/lite/convergence.json (written by `motionduet-lite study convergence`), named by its
repro.keys.RunKey. The study loads the pipeline its run saved in <cache>/lite/runs/denoisers/<folder>/pipeline
and saves it (default: weights/lite/<run>) with a model card whose quality is that row's auto-guided result
(convergence.main_row: `<run>_auto` for a text-only run, the run's own row, text + video, for a run with video;
the pipeline samples with auto-guidance by default). A folder shipped this way is not overwritten by
`motionduet-lite collect`, which otherwise copies the grid's ours_filtered there.
"""
from __future__ import annotations

from pathlib import Path

from .. import config as C
from .. import io as mio
from .. import paths
from ..pipeline import MotionDuetPipeline
from ..repro.collect import CONVERGENCE_SOURCE
from ..repro.keys import RunKey
from ..repro.runs import find_run
from .convergence import RESULTS as CONVERGENCE
from .convergence import main_row

SOURCE = CONVERGENCE_SOURCE       # the card's quality_source for a model shipped by this study


def data_text(run_name: str) -> str:
    """What the run trained on, in the model card's words."""
    cfg = C.load("lite")
    n_clips = cfg.data.n_base * (2 if cfg.data.mirror else 1)
    _, run = find_run(cfg, run_name)
    split = ("training split filtered by the automated cleaning "
             f"(landmarks: {cfg.clean.landmarks})" if run.split == "filtered" else "all training clips")
    video = ("text only (no video)" if run.denoiser.get("fusion", cfg.denoiser.fusion) == "none"
             else f"video features from the {run.encoder} lite video encoder")
    return f"the project's generated HumanML3D-format data, profile lite ({n_clips:,} clips with mirrors), {split}; {video}"


def card(key: str, row: dict, notes: str) -> dict:
    """The model card of convergence row `key`: its data, its auto-guided result and where that comes from."""
    res_key = main_row(row)
    what = "text only" if res_key.endswith("_auto") else "text + video"
    return {"data": data_text(row["run"]), "quality": row["rows"][res_key], "quality_source": SOURCE,
            "quality_row": key, "quality_note": f"row {key}, result {res_key}: {what}, guidance auto",
            "notes": notes}


def ship(key: str, out: Path | None = None, notes: str = "", results: Path = CONVERGENCE) -> Path:
    """Save the pipeline of convergence row `key` (default weights/lite/<run>) with its card; the folder."""
    RunKey.from_key(key)                               # a row name that is not a run key is an error
    rows = mio.load_json(results)["rows"]
    if key not in rows:
        raise ValueError(f"{results}: no row {key!r}; rows: {', '.join(rows)}")
    row = rows[key]
    src = paths.cache_root() / "lite" / "runs" / "denoisers" / row["folder"] / "pipeline"
    if not (src / "config.json").is_file():
        raise FileNotFoundError(f"{src}: no trained pipeline (run `motionduet-lite study convergence` first)")
    pipe = MotionDuetPipeline.from_pretrained(src)
    pipe.card = {}
    return pipe.save_pretrained(out or paths.weights_dir() / "lite" / row["run"], card(key, row, notes))


def add_arguments(p) -> None:
    p.add_argument("row", help="a row of results/lite/convergence.json: <run>[<section.field=value>]...@<steps>")
    p.add_argument("--notes", default="", help="the model card's notes")
    p.add_argument("--out", default=None, help="the folder (default weights/lite/<run>)")


def run(args) -> int:
    out = ship(args.row, Path(args.out) if args.out else None, args.notes)
    print(f"shipped {RunKey.from_key(args.row).label} to {out}")
    return 0
