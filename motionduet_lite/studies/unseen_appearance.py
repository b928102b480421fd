"""Motion from videos of an appearance the video encoder never saw (the analogue of the paper's Figs. 4 and 7).

    motionduet-lite study unseen_appearance [--profile lite] [--ours weights/lite/ours_filtered] [--clips 96]
        [--out results/lite/unseen_appearance.json] [--png figures/unseen_appearance.png]
        [--checks results/lite/attribute_checks.json]

The first `--clips` test clips are rendered again, four views each as in the data, with
  recoloured      one palette for every part (left limbs orange, right limbs green, a teal chest, a grey back):
                  against the fixed look (left red, right blue, light chest, dark back) a new one, and greens
                  and teals are hues the varied looks (render.appearance=varied) never draw
  camera_high     the cameras at 1.4 m instead of the fixed look's 0.9, looking horizontally (the body sits lower
                  in frame; inside the varied looks' camera heights, though those look down at the body)
  both            the two together
beside the clip's own cached render ("seen"), and, when the render stage drew them (`render.held_out=True`), the
test clips under its held-out appearances ("held_out": colourings and cameras outside the training ranges of
render/appearance.py). The video encoder the model was trained on turns each into
features, and the model generates from the clip's caption and that video (the clip's evaluation view, seed 0,
its saved guidance), and once from the caption alone. Each generation is scored against the clip's true
motion: the evaluator's distance between the two motion embeddings, motion retrieval (is the true motion among
the 1 / 3 nearest of 32 true motions), and the attribute accuracy on the captions (kept checks). Needs a lite
run's cache (data, encoders, evaluator).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
from matplotlib.figure import Figure

from .. import config as C
from .. import io as mio
from .. import paths
from ..dataset import load_joints
from ..encoders import store
from ..encoders.cache import clip_features
from ..pipeline import MotionDuetPipeline
from ..render import job
from ..render.body import build_body
from ..render.renderer import Renderer
from ..render.skinning import skinning_weights
from ..repro import attributes as A
from ..repro.bank import video_features, video_rows, view_of
from ..repro.training import train_or_load_evaluator
from ..viz import save_figure

REPO = paths.REPO_ROOT

PALETTE = {"left": (235, 140, 30), "right": (40, 160, 70), "chest": (40, 150, 160), "back": (110, 110, 110),
           "pelvis": (60, 60, 60), "skin": (200, 160, 130), "hair": (230, 210, 120)}
VARIANTS = {"recoloured": dict(colours=True, camera_height=None),
            "camera_high": dict(colours=False, camera_height=1.4),
            "both": dict(colours=True, camera_height=1.4)}
BATCH = 32


def recolour(body):
    """The same body with PALETTE's colours by part (hands and feet darker, as in the original)."""
    colors = body.colors.copy()
    for i, p in enumerate(body.parts):
        m = body.part == i
        if p.side in ("left", "right"):
            c = PALETTE[p.side]
        elif p.name == "head":
            old = body.colors[m].astype(int)
            skin = old.sum(1) > 300                        # the face was the light part of the head
            colors[m] = np.where(skin[:, None], PALETTE["skin"], PALETTE["hair"])
            continue
        elif p.name in ("nose", "neck"):
            c = PALETTE["skin"]
        elif p.name == "pelvis":
            c = PALETTE["pelvis"]
        else:
            light = body.colors[m].astype(int).sum(1) > body.colors[m].astype(int).sum(1).mean()
            colors[m] = np.where(light[:, None], PALETTE["chest"], PALETTE["back"])
            continue
        c = np.array(c) * (0.6 if p.name.endswith(("hand", "foot")) else 1.0)
        colors[m] = c.astype(np.uint8)
    return dataclasses.replace(body, colors=colors)


def render_state(render_cfg, colours: bool, camera_height: float | None) -> dict:
    body = build_body()
    weights = skinning_weights(body)
    if colours:
        body = recolour(body)
    cfg = dataclasses.replace(render_cfg, camera_height=camera_height) if camera_height else render_cfg
    return {"cfg": cfg, "body": body, "weights": weights, "renderer": Renderer(body, cfg.resolution, cfg.backend)}


def retrieval(gen_emb: torch.Tensor, true_emb: torch.Tensor, batch: int = BATCH) -> dict:
    """In batches of `batch`, the rank of each generation's own true motion among the batch's true motions."""
    hits1, hits3, dist = [], [], []
    for s in range(0, len(gen_emb) - batch + 1, batch):
        g, t = gen_emb[s:s + batch], true_emb[s:s + batch]
        d = torch.cdist(g, t, compute_mode="donot_use_mm_for_euclid_dist")   # (B, B), exact
        rank = (d < d.diagonal()[:, None]).sum(1)                      # how many are nearer than its own
        hits1 += (rank < 1).tolist()
        hits3 += (rank < 3).tolist()
        dist += d.diagonal().tolist()
    return {"r1": float(np.mean(hits1)), "r3": float(np.mean(hits3)), "distance": float(np.mean(dist)),
            "distance_ci": float(1.96 * np.std(dist, ddof=1) / np.sqrt(len(dist))), "n": len(dist)}


def add_arguments(p) -> None:
    p.add_argument("--profile", default="lite")
    p.add_argument("--ours", default="weights/lite/ours_filtered")
    p.add_argument("--encoder", default="finetuned", help="whose video features the model was trained on")
    p.add_argument("--clips", type=int, default=96)
    p.add_argument("--out", default="results/lite/unseen_appearance.json")
    p.add_argument("--png", default="figures/unseen_appearance.png")
    p.add_argument("--checks", default="", help="the attribute checks' JSON, whose 'kept' checks score the "
                                                "captions (default results/<profile>/attribute_checks.json)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--batch", type=int, default=BATCH, help="generation batch; retrieval ranks among this many")


def run(a) -> int:
    """The study for the options `a` (add_arguments): renders, features, generations, scores; the JSON, the figure."""
    torch.set_num_threads(1)
    cfg = C.load(a.profile)
    root = paths.stage_dir(a.profile, "data")
    ids = [i for i in (root / "test.txt").read_text().split()][:a.clips]
    B = a.batch
    if len(ids) < B:
        raise ValueError(f"--clips: expected at least --batch {B} test clips, got {len(ids)}")
    ids = ids[:len(ids) // B * B]
    caps = [(root / "texts" / f"{i}.txt").read_text().split("\n")[0].split("#")[0].strip() for i in ids]
    mean, std = np.load(root / "Mean.npy"), np.load(root / "Std.npy")
    T = cfg.data.max_frames
    lengths = [min(len(load_joints(root / "new_joints" / f"{i}.npy")), T) for i in ids]
    lengths = [n // cfg.data.unit_length * cfg.data.unit_length for n in lengths]
    joints = [load_joints(root / "new_joints" / f"{i}.npy")[:n] for i, n in zip(ids, lengths)]
    checks = mio.load_json(REPO / (a.checks or f"results/{a.profile}/attribute_checks.json"))["kept"]
    views = np.array([view_of(i, len(cfg.render.views)) for i in ids])

    vid_rows, feats, tag = video_features(cfg, a.encoder)
    rows = video_rows(vid_rows, ids)
    videos = {"seen": feats[rows, views]}
    encoder = store.load_encoder(paths.stage_dir(a.profile, "encoders") / a.encoder).eval()
    frames = {}
    for name, v in VARIANTS.items():
        state = render_state(cfg.render, **v)
        out = []
        for k, i in enumerate(ids):
            clip, _ = job.render_motion(load_joints(root / "new_joints" / f"{i}.npy"), None, state)
            if k == 0:
                frames[name] = clip[views[k], len(clip[0]) // 2]
            out.append(torch.from_numpy(clip_features(encoder, clip)[views[k]]))
        videos[name] = torch.stack(out)
        print(f"  rendered and encoded {len(ids)} clips: {name}", flush=True)
    renders = paths.stage_dir(a.profile, "renders")
    cached = np.load(renders / "videos" / f"{ids[0]}.npy")
    frames = {"seen": cached[views[0], cached.shape[1] // 2], **frames}
    held = held_out_videos(renders, ids)
    if held is not None:                     # the render stage's held-out set (render.held_out=True)
        frames["held_out"] = held[0][views[0], held[0].shape[1] // 2]
        videos["held_out"] = torch.stack([torch.from_numpy(clip_features(encoder, c)[views[k]])
                                          for k, c in enumerate(held)])
        print(f"  encoded {len(ids)} clips: held_out (the render stage's held-out appearances)", flush=True)

    pipe = MotionDuetPipeline.from_pretrained(REPO / a.ours)
    evaluator, _ = train_or_load_evaluator(cfg, progress=False)
    evaluator.eval()

    def norm(f):                                                        # pipeline Mean/Std -> the dataset's
        raw = f * torch.from_numpy(pipe.std) + torch.from_numpy(pipe.mean)
        return ((raw - torch.from_numpy(mean)) / torch.from_numpy(std)).float()

    true = torch.zeros(len(ids), T, 263)
    for k, i in enumerate(ids):
        true[k, :lengths[k]] = torch.from_numpy((np.load(root / "new_joint_vecs" / f"{i}.npy")[:lengths[k]] - mean) / std)
    L = torch.tensor(lengths)
    with torch.no_grad():
        true_emb = evaluator.embed_motion(true, L)
    single = [not A.composed(c) for c in caps]
    table = {}
    for name in ("text_only", "seen", *VARIANTS, *(["held_out"] if held is not None else [])):
        v = None if name == "text_only" else videos[name]
        g, js = [], []
        for s in range(0, len(ids), B):
            out = pipe(caps[s:s + B], lengths[s:s + B], video=None if v is None else v[s:s + B],
                       seed=a.seed + s, progress=False)
            f = torch.zeros(out["features_norm"].shape[0], T, 263)
            f[:, :out["features_norm"].shape[1]] = norm(out["features_norm"])
            g.append(f)
            js += [out["joints"][k, :lengths[s + k]].numpy() for k in range(out["joints"].shape[0])]
        with torch.no_grad():
            emb = evaluator.embed_motion(torch.cat(g), L)
        row = retrieval(emb, true_emb, B)
        scored = [A.score(m, A.parse_caption(c), checks) for m, c, s1 in zip(js, caps, single) if s1]
        t = A.tally(scored)
        row["attribute_accuracy"], row["attribute_checks"] = t["overall"]["accuracy"], t["overall"]["n"]
        row["attribute_accuracy_ci"] = t["overall"]["interval"]
        if v is not None:
            row["feature_cosine_to_seen"] = float(torch.nn.functional.cosine_similarity(
                v.mean(1), videos["seen"].mean(1), dim=-1).mean())
        table[name] = row
        print(f"  {name:12s} motion R@1 {row['r1']:.3f} R@3 {row['r3']:.3f} distance {row['distance']:.3f} "
              f"attributes {row['attribute_accuracy']:.3f}", flush=True)
    real_scored = A.tally([A.score(m, A.parse_caption(c), checks) for m, c, s1 in zip(joints, caps, single) if s1])
    ours = Path(a.ours)
    if ours.is_absolute() and ours.is_relative_to(paths.cache_root()):      # a run folder of the cache
        ours = Path("<cache>") / ours.relative_to(paths.cache_root())
    mio.save_json(REPO / a.out, {"about": __doc__.split("\n")[0], "profile": a.profile, "ours": str(ours),
                                 "video_features": tag, "clips": len(ids), "batch": B, "seed": a.seed,
                                 "variants": {k: v | {"camera_height": v["camera_height"] or cfg.render.camera_height}
                                              for k, v in VARIANTS.items()},
                                 "palette": PALETTE, "rows": table,
                                 "real_attribute_accuracy": real_scored["overall"]["accuracy"]})
    plot(frames, table, REPO / a.png)
    return 0


def held_out_videos(renders: Path, ids: list[str]) -> list[np.ndarray] | None:
    """The clips `ids` as the render stage drew them under the held-out appearances (<renders>/held_out/videos/,
    written by `render.held_out=True`), or None when that set was not rendered. A set that lacks one of the clips
    is an error that names it."""
    folder = renders / job.HELD_OUT_DIR
    if not (folder / "manifest.json").is_file():
        return None
    missing = [i for i in ids if not (folder / "videos" / f"{i}.npy").is_file()]
    if missing:
        raise FileNotFoundError(f"{folder / 'videos'}: no held-out render of test clip(s) {', '.join(missing[:3])}"
                                f"{' ...' if len(missing) > 3 else ''}; rerun `motionduet-lite render --set "
                                "render.held_out=True` (it resumes)")
    return [np.load(folder / "videos" / f"{i}.npy") for i in ids]


PROBES = {"one appearance": "results/lite/encoders-one-appearance", "varied appearances": "results/lite/encoders-varied"}


def encoder_probe_sentence(root: Path = REPO) -> str:
    """docs/findings.md's sentence on what the fine-tuned encoder's features carry, trained on renders of one
    appearance and of varied ones: the linear probe's R^2 and R@1 on the test clips as rendered and under the
    held-out appearances (each folder's probe.json and probe_held_out.json)."""
    parts = []
    for label, folder in PROBES.items():
        seen = mio.load_json(root / folder / "probe.json")["finetuned"]
        held = mio.load_json(root / folder / "probe_held_out.json")["finetuned"]
        parts.append(f"trained on {label} (`{folder}/`), R² {seen['r2']:.2f} and R@1 {seen['r_at_1']:.3f} on the "
                     f"test clips as rendered, R² {held['r2']:.2f} and R@1 {held['r_at_1']:.3f} under the held-out "
                     f"appearances")
    out = "The fine-tuned encoder's linear probe: " + "; ".join(parts) + f" (chance R@1 {seen['chance_r_at_1']:.3f})."
    groups = [mio.load_json(root / folder / "probe.json")["finetuned"].get("r2_groups") for folder in PROBES.values()]
    if all(groups):                                       # R^2 by part of the motion (encoders.probe.motion_groups)
        names = {"root": "the root", "centre_joints": "the centre joints", "pairs_symmetric":
                 "the left/right pairs' mirror-symmetric part", "pairs_side": "their side (which one moves)",
                 "foot_contacts": "the foot contacts"}
        out += (" By part of the motion, as rendered (" + " against ".join(PROBES) + "): "
                + ", ".join(f"{names[k]} {' against '.join(f'{g[k]:.2f}' for g in groups)}" for k in names) + ".")
    return out


def _probes(root: Path, folder: str, stages, share: bool = False) -> str:
    """"<stage> R² x as rendered and y held out[ (y/x of it)]" for each of `stages`, from `folder`'s probe.json and
    probe_held_out.json (the findings' encoder sentences)."""
    seen, held = (mio.load_json(root / folder / n) for n in ("probe.json", "probe_held_out.json"))
    return ", ".join(f"{st} R² {seen[st]['r2']:.2f} as rendered and {held[st]['r2']:.2f} held out"
                     + (f" ({held[st]['r2'] / seen[st]['r2']:.2f} of it)" if share else "") for st in stages)


def longer_finetune_sentence(root: Path = REPO, base: str = "results/lite/encoders-varied",
                             longer: str = "results/lite/encoders-varied-ft3600") -> str:
    """docs/findings.md's sentence on the varied-appearance encoders fine-tuned longer (`longer`, the same
    pretraining as `base`): the fine-tuned and distilled probes as rendered and held out, beside `base`'s."""
    c0, c1 = (mio.load_json(root / f / "config.json")["video"] for f in (base, longer))
    t1 = mio.load_json(root / longer / "training.json")["stages"]["finetuned"]["seconds"]

    def probes(folder):
        return _probes(root, folder, ("finetuned", "distilled"))
    return (f"Fine-tuned {c1['finetune_steps'] / c0['finetune_steps']:.0f} times as long ({c1['finetune_steps']:,} "
            f"steps, {t1 / 60:.0f} min; the student's {c1['student_finetune_steps']:,}; `{longer}/`) from the same "
            f"pretraining: {probes(longer)}, against {probes(base)} at {c0['finetune_steps']:,} steps.")


def augment_sentence(root: Path = REPO, base: str = "results/lite/encoders-varied",
                     augmented: str = "results/lite/encoders-varied-aug",
                     one: str = "results/lite/encoders-one-appearance") -> str:
    """docs/findings.md's sentence on the varied-appearance encoders fine-tuned and distilled on augmented clips
    (`augmented`, video.augment, the same pretraining as `base`): the fine-tuned and distilled probes as rendered
    and held out, the held-out share of the rendered score, beside `base`'s."""
    kind = mio.load_json(root / augmented / "config.json")["video"]["augment"]

    def probes(folder):
        return _probes(root, folder, ("finetuned", "distilled"), share=True)
    pre = {f: mio.load_json(root / f / "probe.json")["pretrained"]["r2"] for f in (base, one)}
    return (f"Fine-tuned and distilled on clips zoomed, shifted and recoloured (video.augment={kind}, "
            f"encoders/augment.py; `{augmented}/`) from the same pretraining: {probes(augmented)}, against "
            f"{probes(base)} without. The pretrained encoder's probe as rendered: R² {pre[base]:.2f} on the varied "
            f"renders, {pre[one]:.2f} on one appearance (`{one}/`).")


def patch_sentence(root: Path = REPO, base: str = "results/lite/encoders-varied-aug",
                   finer: str = "results/lite/encoders-varied-aug-p8") -> str:
    """docs/findings.md's sentence on the capacity measurement: the varied-appearance teacher with finer patches
    (`finer`, video.patch_size, the same augmentation, pretrained and fine-tuned as long, not distilled) against
    `base`: the pretrained and fine-tuned probes as rendered and held out, and the training seconds."""
    def cfg(folder):
        return mio.load_json(root / folder / "config.json")["video"]

    def probes(folder):
        return _probes(root, folder, ("pretrained", "finetuned"))
    secs = mio.load_json(root / finer / "training.json")["stages"]
    p, q = cfg(finer)["patch_size"], cfg(base)["patch_size"]
    side = cfg(finer)["image_size"]
    return (f"The same teacher with {p}-pixel patches ({(side // p) ** 2} a frame instead of {(side // q) ** 2}; "
            f"`{finer}/`, video.patch_size={p}, the same augmentation and lengths, not distilled; pretraining "
            f"{secs['pretrained']['seconds'] / 60:.0f} min and fine-tuning {secs['finetuned']['seconds'] / 60:.0f} min on "
            f"one thread): {probes(finer)}, against {probes(base)} with {q}-pixel patches.")


def delta_sentence(root: Path = REPO, base: str = "results/lite/encoders-varied-aug",
                   delta: str = "results/lite/encoders") -> str:
    """docs/findings.md's sentence on the encoders that read frame differences (`delta`, video.frames=delta, the
    lite profile's encoders) against those that read the frames as rendered (`base`), with the same augmentation
    and lengths: each stage's probe as rendered and held out, and the held-out share of the rendered score."""
    c = mio.load_json(root / delta / "config.json")["video"]

    def probes(folder):
        return _probes(root, folder, store.STAGES, share=True)
    return (f"Reading frame differences (video.frames={c['frames']}: each frame minus the clip's mean frame, "
            f"encoders/video.py; the lite profile's encoders, `{delta}/`), with the same augmentation "
            f"(video.augment={c['augment']}) and lengths, pretrained afresh: {probes(delta)}, against "
            f"{probes(base)} reading the frames as rendered.")


def varied_sentence(data: dict, conv: dict, key: str, conv_file: str = "results/lite/convergence.json",
                    study_file: str = "results/lite/unseen_appearance_varied.json") -> str:
    """docs/findings.md's account of a model trained on a varied-appearance encoder's features: its row `key` of
    the convergence-study JSON `conv` (`conv_file`; lite protocol) and its unseen-appearance rows (`data`, the
    study JSON of that model, `study_file`)."""
    r = conv["rows"][key]["rows"]
    grid = "; ".join(f"{k.replace('_', ' ')} FID {v['FID']['mean']:.2f}, R@3 {v['R_precision_top3']['mean']:.3f}"
                     for k, v in r.items())
    return (f"`{key}` (`{conv_file}`): {grid}. From its unseen-appearance study "
            f"(`{study_file}`): {readme_sentence(data)}.")


def readme_sentence(data: dict) -> str:
    """The README's sentence on unseen appearances, generated from the JSON (tests/test_readme_numbers.py checks it)."""
    rows = data["rows"]
    return "; ".join(f"{n.replace('_', ' ')}: motion R@3 {r['r3']:.2f}, attributes {r['attribute_accuracy']:.2f}"
                     for n, r in rows.items())


def plot(frames: dict, table: dict, path: Path) -> Path:
    names = list(frames)
    fig = Figure(figsize=(2.0 * len(names) + 4.2, 2.6), dpi=110)
    w = 0.6 / len(names)                                  # the frames share the left 60% of the width
    for k, n in enumerate(names):
        ax = fig.add_axes([0.01 + k * w, 0.1, w - 0.005, 0.75])
        ax.imshow(frames[n], interpolation="nearest")
        ax.set_title(n, fontsize=8)
        ax.set_axis_off()
    ax = fig.add_axes([0.64, 0.2, 0.34, 0.65])
    rows = list(table)
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [table[r]["r3"] for r in rows], 0.4, label="motion retrieval R@3 (of 32)")
    ax.bar(x + 0.2, [table[r]["attribute_accuracy"] for r in rows], 0.4, label="attribute accuracy")
    ax.set_xticks(x, [r.replace("_", "\n") for r in rows], fontsize=7)
    ax.set_ylim(0, 1)
    ax.axhline(3 / 32, color="0.4", ls=":", lw=1)
    ax.legend(fontsize=6.5, loc="upper right")
    ax.set_title("generated from caption + video, scored against the true motion", fontsize=8)
    return save_figure(fig, path)

