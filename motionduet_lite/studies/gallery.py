"""A gallery of 12 fixed prompts: the real test motion, the text-only baseline, ours with text only and ours
with text + video, each scored by the attribute checks (does the motion do what its caption says?).

    motionduet-lite study gallery [--profile lite] [--baseline weights/lite/baseline]
        [--ours weights/lite/ours_filtered] [--png figures/gallery.png] [--gif figures/gallery.gif]
        [--body-gif figures/gallery_body.gif] [--out results/lite/gallery.json]
        [--checks results/lite/attribute_checks.json]

The prompts are picked, not written: for each of 12 categories (walking forward and backward, a sidestep, a
run, raising the left and the right hand, kicking with the left and the right foot, a jump, sitting down, a
squat, a turn) the first test clip, in the split's order, whose caption is a single action of that category (no composition, no "and" or
"while") and
whose real motion passes every kept attribute check of its caption. Each model generates from that caption at
the real clip's length with seed 0 and its saved guidance; "text + video" also gets the video features of the
clip's evaluation view (the same view the protocol uses). Needs a lite run's cache (data and video features).
--body-gif also writes the same gallery on the skinned body (render/preview.py: the render stage's body and
headless renderer, one side camera per panel), which needs headless OpenGL.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import torch

from .. import config as C
from .. import io as mio
from .. import paths, viz
from ..dataset import load_joints
from ..pipeline import MotionDuetPipeline
from ..repro import attributes as A
from ..repro.bank import video_features, video_rows, view_of

REPO = paths.REPO_ROOT

# (label, pattern the caption must match); first match in the test split's order wins
CATEGORIES = (
    ("walk forward", r"\bwalk\w* (forward|ahead)\b(?!.*(curv|circle|arc))"),
    ("walk backward", r"\bwalk\w* backward\b(?!.*(curv|circle|arc))"),
    ("sidestep", r"\bsidestep\w* to the (left|right)\b"),
    ("run", r"\b(run|runs|running|ran|jog\w*)\b(?!.*(curv|circle|arc))"),
    ("left hand up", r"\b(left hand up|rais\w* (his|her|their|the) left (hand|arm))\b"),
    ("right hand up", r"\b(right hand up|rais\w* (his|her|their|the) right (hand|arm))\b"),
    ("kick, left foot", r"\bkick\w*\b.*\bleft\b"),
    ("kick, right foot", r"\bkick\w*\b.*\bright\b"),
    ("jump", r"\b(jump\w*|leap\w*|hop\w*)\b(?!.*jacks)"),
    ("sit down", r"\b(sits?|sat|sitting) down\b"),
    ("squat", r"\bsquat\w*\b"),
    ("turn", r"\bturn\w*\b.*\b(left|right|around|other way)\b"),
)
COLUMNS = ("real", "baseline (text)", "ours (text)", "ours (text + video)")


def pick(root: Path, checks: list[str]) -> list[dict]:
    """One test clip per category: {label, id, caption, attributes}."""
    ids = (root / "test.txt").read_text().split()
    out = []
    for label, pattern in CATEGORIES:
        for i in ids:
            cap = (root / "texts" / f"{i}.txt").read_text().split("\n")[0].split("#")[0].strip()
            if A.composed(cap) or re.search(r" (and|while) ", cap) or not re.search(pattern, cap.lower()):
                continue
            attrs = {k: v for k, v in A.parse_caption(cap).items() if k in checks}
            if not attrs or i in {o["id"] for o in out}:
                continue
            j = load_joints(root / "new_joints" / f"{i}.npy")
            if all(A.score(j, attrs).values()):
                out.append({"label": label, "id": i, "caption": cap, "attributes": attrs})
                break
        else:
            raise ValueError(f"{root / 'test.txt'}: no test clip for the category {label!r} ({pattern})")
    return out


def readme_sentence(data: dict) -> str:
    """The README's sentence on the gallery, generated from the JSON (tests/test_readme_numbers.py checks it)."""
    t = data["checks_passed"]
    return ", ".join(f"{name} {ok}/{of}" for name, (ok, of) in t.items())


def add_arguments(p) -> None:
    p.add_argument("--profile", default="lite")
    p.add_argument("--baseline", default="weights/lite/baseline")
    p.add_argument("--ours", default="weights/lite/ours_filtered")
    p.add_argument("--png", default="figures/gallery.png")
    p.add_argument("--gif", default="figures/gallery.gif", help="'' for none")
    p.add_argument("--body-gif", default="", help="the gallery on the skinned body, e.g. figures/gallery_body.gif "
                                                  "(default '': none; needs headless OpenGL)")
    p.add_argument("--out", default="results/lite/gallery.json")
    p.add_argument("--checks", default="", help="the attribute checks' JSON, whose 'kept' checks score the prompts "
                                                "(default results/<profile>/attribute_checks.json)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--encoder", default="finetuned", help="whose video features ours was trained on")


def run(a) -> int:
    """The gallery of the options `a` (add_arguments): the figure, the GIF and the JSON."""
    torch.set_num_threads(1)
    if a.body_gif:                  # before any generation: a name that can be an animation, and OpenGL to draw it
        viz.check_body("skinned", REPO / a.body_gif, "--body-gif")
    cfg = C.load(a.profile)
    root = paths.stage_dir(a.profile, "data")
    checks = mio.load_json(REPO / (a.checks or f"results/{a.profile}/attribute_checks.json"))["kept"]
    chosen = pick(root, checks)
    caps = [c["caption"] for c in chosen]
    real = [load_joints(root / "new_joints" / f"{c['id']}.npy")[:cfg.data.max_frames] for c in chosen]
    lengths = [len(j) for j in real]
    base = MotionDuetPipeline.from_pretrained(REPO / a.baseline)
    ours = MotionDuetPipeline.from_pretrained(REPO / a.ours)
    vid_rows, feats, tag = video_features(cfg, a.encoder)
    rows = video_rows(vid_rows, [c["id"] for c in chosen])
    if (rows < 0).any():
        raise ValueError(f"no video features ({tag}) for {[c['id'] for c, r in zip(chosen, rows) if r < 0]}")
    views = np.array([view_of(c["id"], feats.shape[1]) for c in chosen])
    video = feats[rows, views]

    def gen(pipe, v=None):
        out = pipe(caps, lengths, video=v, seed=a.seed, progress=False)
        return [out["joints"][k, :lengths[k]].numpy() for k in range(len(caps))]

    motions = [real, gen(base), gen(ours), gen(ours, video)]
    table = []
    for k, c in enumerate(chosen):
        row = {"label": c["label"], "id": c["id"], "caption": c["caption"], "attributes": c["attributes"],
               "view": int(views[k]), "length": lengths[k]}
        for name, ms in zip(COLUMNS, motions):
            s = A.score(ms[k], c["attributes"])
            row[name] = {"passed": int(sum(s.values())), "checks": len(s), "by_check": s,
                         "net_travel_m": round(float(A.net_displacement(ms[k])), 3)}
        table.append(row)
    notes = [[f"{r[n]['passed']}/{r[n]['checks']} checks, {r[n]['net_travel_m']:.2f} m" for n in COLUMNS] for r in table]
    grid = [[motions[m][k] for m in range(len(COLUMNS))] for k in range(len(chosen))]
    fig = viz.strobe_grid(grid, [f"{c['label']}: \"{c['caption']}\"" for c in chosen], COLUMNS, notes=notes)
    viz.save_figure(fig, REPO / a.png)
    flat = [m for row in grid for m in row]
    titles = [f"{COLUMNS[m]}: {chosen[k]['caption']}" if m == 0 else COLUMNS[m]
              for k in range(len(chosen)) for m in range(len(COLUMNS))]
    if a.gif:
        viz.save(viz.gallery(flat, titles, ncols=len(COLUMNS), max_frames=30, panel=1.8, dpi=45), REPO / a.gif)
    if a.body_gif:                  # the same panels on the skinned body, seen from the side
        viz.save(viz.body_gallery(flat, titles, ncols=len(COLUMNS), max_frames=30, resolution=96, panel=1.8,
                                  dpi=54, fontsize=8), REPO / a.body_gif)
    total = {n: [sum(r[n]["passed"] for r in table), sum(r[n]["checks"] for r in table)] for n in COLUMNS}
    mio.save_json(REPO / a.out, {"about": __doc__.split("\n")[0], "profile": a.profile, "seed": a.seed,
                                 "baseline": a.baseline, "ours": a.ours, "video_features": tag,
                                 "checks_passed": total, "prompts": table})
    for n, (ok, of) in total.items():
        print(f"{n:22s} {ok}/{of} attribute checks passed")
    return 0

