"""The quality ladder: real test motions, the VAE's reconstruction of them, and each model, on one table.

    motionduet-lite study quality --profile lite    -> results/lite/quality.json, figures/table_quality.md

    {"rows": {"real": {...}, "vae_reconstruction": {...}, "<run>": {...}}, "config": {...}, ...}

Each row holds, where they apply: r1, r2, r3, fid, mm_dist, diversity, multimodality (the T2M protocol of
eval/protocol.py with the profile's evaluator, on the experiments' test loader, each with `<key>_ci`, the 95%
interval over replications), and per test item (every item of that test set once, its full length cut to the
unit length, its first caption):

    mpjpe_mm            VAE row: mean joint error of the reconstruction, pelvis-aligned per frame (mm)
    root_travel_ratio   median of |net root displacement| / the source's, over items whose source travels
                        > 0.5 m (ci: bootstrap)
    skate_ratio         mean foot-skating ratio (synth/checks.py), ci over items
    stride_m            median stride (repro/attributes.py stride) of items whose caption states a gait
    pace_ratio          median speed of walks stated fast over walks stated slow (gait_metrics)
    attribute_accuracy  share of the stated attributes the motion shows, on single-action captions, with the
                        checks that pass >= 95% of ground truth (repro/attributes.py); ci: binomial

The real row is the VAE's ceiling: no model decoded by that VAE should beat its reconstruction row. Rows:
real, vae_reconstruction (posterior mean; the VAE of the shipped weights, or of `--vae`), the shipped model
weights/<profile>/ours_filtered text-only (and with video on the shipped test clips, weights/<profile>/
test_clips.safetensors, which carry video features for a few test clips only), and every pipeline folder of
<cache>/<profile>/runs/denoisers (text-only). Walkthrough: notebooks/10_tables.ipynb.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open

from .. import config as C
from .. import io as mio
from .. import paths
from .. import repro as X
from ..config import PROFILE_NAMES
from ..eval import stats as ST
from ..eval.protocol import evaluate
from ..features import features_to_joints
from ..pipeline import MotionDuetPipeline
from ..repro import attributes as AT
from ..repro import view_of
from ..synth.checks import foot_skating

PROTOCOL_KEYS = {"R_precision_top1": "r1", "R_precision_top2": "r2", "R_precision_top3": "r3", "FID": "fid",
                 "MM_Dist": "mm_dist", "Diversity": "diversity", "MultiModality": "multimodality"}
ROW_KEYS = ("r1", "r2", "r3", "fid", "mm_dist", "diversity", "multimodality", "mpjpe_mm", "root_travel_ratio",
            "skate_ratio", "stride_m", "pace_ratio", "attribute_accuracy")
TRAVEL_MIN_M = 0.5


def _seed(name: str) -> int:
    return int(hashlib.sha256(name.encode()).hexdigest()[:8], 16)


# ---------------------------------------------------------------------------------------------- per-item metrics
def mpjpe_mm(pred: np.ndarray, ref: np.ndarray) -> float:
    """Mean per-joint position error (mm) after aligning the pelvis in every frame. (T, 22, 3) each."""
    p = pred - pred[:, :1]
    r = ref - ref[:, :1]
    return float(np.linalg.norm(p - r, axis=-1).mean() * 1000.0)


def travel_ratios(motions: list[np.ndarray], sources: list[np.ndarray], minimum: float = TRAVEL_MIN_M) -> np.ndarray:
    """|net displacement| of each motion over its source's, for the sources that travel more than `minimum` m."""
    out = []
    for m, s in zip(motions, sources):
        d = AT.net_displacement(s)
        if d > minimum:
            out.append(AT.net_displacement(m) / d)
    return np.asarray(out)


def bootstrap_median_ci(x: np.ndarray, n_boot: int = 1000, seed: int = 0) -> float:
    """Half-width of the 95% percentile-bootstrap interval of the median."""
    if len(x) < 2:
        return float("nan")
    rng = np.random.default_rng(seed)
    med = np.median(x[rng.integers(0, len(x), (n_boot, len(x)))], axis=1)
    lo, hi = np.percentile(med, [2.5, 97.5])
    return float((hi - lo) / 2)


def mean_ci(x) -> tuple[float, float]:
    """Mean over items and its Student-t 95% half-width (eval/stats.py `student_t_half`); nan below 2 items."""
    x = np.asarray(x, dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan")
    half = ST.student_t_half(x) if len(x) > 1 else float("nan")
    return float(x.mean()), float(half)


def gait_metrics(motions: list[np.ndarray], captions: list[str], single: list[bool]) -> dict:
    """Steps and pace, on single-action items: stride_m, the median stride (attributes.stride, m) of the items
    whose caption states a gait (the `steps` attribute), with its bootstrap interval; pace_ratio, the median
    cruising speed (attributes.root_speed) of walks stated fast ("quickly", "briskly", ...) over that of walks
    stated slow (None unless both occur)."""
    strides, speed = [], {"walk:fast": [], "walk:slow": []}
    for m, c, s in zip(motions, captions, single):
        if not s:
            continue
        stated = AT.parse_caption(c)
        if stated.get("steps"):
            strides.append(AT.stride(m))
        if stated.get("speed") in speed:
            speed[stated["speed"]].append(AT.root_speed(m))
    x = np.asarray(strides)
    fast, slow = speed["walk:fast"], speed["walk:slow"]
    return {"stride_m": float(np.median(x)) if len(x) else None,
            "stride_m_ci": bootstrap_median_ci(x) if len(x) else None, "stride_items": int(len(x)),
            "pace_ratio": float(np.median(fast) / np.median(slow)) if fast and slow and np.median(slow) > 0 else None,
            "pace_items": [len(fast), len(slow)]}


def item_metrics(motions: list[np.ndarray], sources: list[np.ndarray], captions: list[str], single: list[bool],
                 checks: list[str], reconstruction: bool = False) -> dict:
    """The per-item rows of the ladder for motions (T, 22, 3) generated for (or reconstructed from) sources."""

    row: dict = {}
    if reconstruction:
        row["mpjpe_mm"], row["mpjpe_mm_ci"] = mean_ci([mpjpe_mm(m, s) for m, s in zip(motions, sources)])
    ratios = travel_ratios(motions, sources)
    row["root_travel_ratio"] = float(np.median(ratios)) if len(ratios) else None
    row["root_travel_ratio_ci"] = bootstrap_median_ci(ratios) if len(ratios) else None
    row["root_travel_items"] = int(len(ratios))
    row["skate_ratio"], row["skate_ratio_ci"] = mean_ci([foot_skating(m)["skate_ratio"] for m in motions])
    row.update(gait_metrics(motions, captions, single))
    scored = [AT.score(m, AT.parse_caption(c), checks) for m, c, s in zip(motions, captions, single) if s]
    t = AT.tally(scored)
    row["attribute_accuracy"] = t["overall"]["accuracy"] if t["overall"]["n"] else None
    row["attribute_accuracy_ci"] = t["overall"]["interval"] if t["overall"]["n"] else None
    row["attribute_checks"] = t["overall"]["n"]
    row["attribute_by_check"] = {k: round(c["accuracy"], 4) for k, c in t["checks"].items()}
    row["items"] = len(motions)
    return row


# ---------------------------------------------------------------------------------------------- generators
def _renorm(feats: torch.Tensor, src_mean, src_std, dst_mean, dst_std) -> torch.Tensor:
    """Features normalised with one Mean/Std -> normalised with another (identity when they agree)."""
    if np.array_equal(src_mean, dst_mean) and np.array_equal(src_std, dst_std):
        return feats
    raw = feats * torch.from_numpy(np.asarray(src_std)) + torch.from_numpy(np.asarray(src_mean))
    return (raw - torch.from_numpy(np.asarray(dst_mean))) / torch.from_numpy(np.asarray(dst_std))


class VAEReconstruction:
    """batch -> the VAE's reconstruction (posterior mean) of the batch's real motions (a protocol generator)."""

    def __init__(self, pipe, mean, std):
        self.pipe, self.mean, self.std = pipe, np.asarray(mean, np.float32), np.asarray(std, np.float32)

    @torch.no_grad()
    def features(self, motions: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Normalised (dataset Mean/Std) motions (B, T, 263) -> reconstructions, same normalisation, zero-padded."""
        x = _renorm(torch.as_tensor(motions).float(), self.mean, self.std, self.pipe.mean, self.pipe.std)
        lengths = torch.as_tensor(lengths).long()
        z = self.pipe.vae.encode(x, lengths, sample=False)[0]
        rec = self.pipe.vae.decode(z, lengths, max_len=x.shape[1])
        valid = (torch.arange(x.shape[1])[None] < lengths[:, None])[..., None]
        return _renorm(rec, self.pipe.mean, self.pipe.std, self.mean, self.std) * valid

    def __call__(self, batch):
        return self.features(batch["motions"], batch["m_lens"]), batch["m_lens"]


class TextGenerator:
    """batch -> motions a pipeline generates for the batch's captions (text only, or with video features)."""

    def __init__(self, pipe, mean, std, seed: int, n_steps: int | None, video: dict | None = None):
        self.pipe, self.mean, self.std = pipe, np.asarray(mean, np.float32), np.asarray(std, np.float32)
        self.gen = torch.Generator().manual_seed(seed)
        self.n_steps, self.video = n_steps, video
        self._text: dict[str, torch.Tensor] = {}

    def text_features(self, captions: list[str]) -> torch.Tensor:
        new = sorted({c for c in captions if c not in self._text})
        if new:
            for c, f in zip(new, self.pipe.encode_text(new)):
                self._text[c] = f
        return torch.stack([self._text[c] for c in captions])

    @torch.no_grad()
    def generate(self, captions: list[str], lengths, video=None) -> torch.Tensor:
        lengths = torch.as_tensor(lengths).long()
        out = self.pipe(self.text_features(list(captions)), lengths, video=video, generator=self.gen,
                        n_steps=self.n_steps, progress=False, return_joints=False)
        raw = out["features"]                                                    # denormalised, zero-padded
        valid = (torch.arange(raw.shape[1])[None] < lengths[:, None])[..., None]
        return ((raw - torch.from_numpy(self.mean)) / torch.from_numpy(self.std)) * valid

    def __call__(self, batch):
        return self.generate(batch["caption"], batch["m_lens"]), torch.as_tensor(batch["m_lens"])


# ---------------------------------------------------------------------------------------------- the ladder
@dataclasses.dataclass
class Items:
    """The test items of the per-item pass: ids, features (normalised, unit-length multiple), joints, captions."""
    ids: list[str]
    feats: list[np.ndarray]
    joints: list[np.ndarray]
    captions: list[str]
    single: list[bool]


def test_items(ds, meta_clips: dict, unit: int) -> Items:
    ids, feats, joints, caps, single = [], [], [], [], []
    for cid, motion, cs in ds.items:
        n = len(motion) // unit * unit
        m = motion[:n]
        ids.append(cid)
        feats.append(((m - ds.mean) / ds.std).astype(np.float32))
        joints.append(features_to_joints(m))
        caps.append(cs[0].text)
        base = cid.split("#")[0]
        single.append("#" in cid or len(meta_clips.get(base, {}).get("segments", [None, None])) == 1)
    return Items(ids, feats, joints, caps, single)


def _batched(n: int, lengths: list[int], size: int = 64):
    order = np.argsort(lengths, kind="stable")
    for s in range(0, n, size):
        yield order[s:s + size]


def _pad(arrs: list[np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
    T = max(len(a) for a in arrs)
    x = torch.zeros(len(arrs), T, arrs[0].shape[-1])
    for k, a in enumerate(arrs):
        x[k, :len(a)] = torch.from_numpy(a)
    return x, torch.tensor([len(a) for a in arrs])


def _joints_of(feats_norm: torch.Tensor, lengths, mean, std) -> list[np.ndarray]:
    raw = feats_norm.numpy() * std + mean
    return [features_to_joints(raw[k, :int(n)].astype(np.float32)) for k, n in enumerate(lengths)]


def per_item_motions(items: Items, fn, mean, std, progress_desc: str = "") -> list[np.ndarray]:
    """Joints of fn(idx, feats (B, T, 263), lengths (B,)) -> normalised features, for every item, in item order."""
    out: list[np.ndarray | None] = [None] * len(items.ids)
    for idx in _batched(len(items.ids), [len(f) for f in items.feats]):
        x, lens = _pad([items.feats[i] for i in idx])
        for i, j in zip(idx, _joints_of(fn(idx, x, lens), lens, mean, std)):
            out[i] = j
    return out


def _protocol_row(res_row: dict) -> dict:
    row = {}
    for k, short in PROTOCOL_KEYS.items():
        if k in res_row:
            row[short], row[f"{short}_ci"] = float(res_row[k]["mean"]), float(res_row[k]["interval"])
    return row


def run_folders(profile: str, runs: list[str] | None = None) -> dict[str, Path]:
    """{row name: pipeline folder} of every trained denoiser in <cache>/<profile>/runs/denoisers (or of those
    whose run name or whole <name>-<hash> folder name is in `runs`).

    The row is "<run>_text_only"; where several of the selected folders hold one run (other lengths or
    predictions), each row names them: "<run>[<prediction>, <steps> steps]_text_only" (prediction: x0 or eps), and
    where even that is the same (e.g. the same run on another VAE), "<name>-<hash>_text_only". Select one folder of
    a run by its whole folder name to keep the plain row name."""
    root = paths.cache_root() / profile / "runs" / "denoisers"
    by_run: dict[str, list[Path]] = {}
    for cfg_file in sorted(root.glob("*/pipeline/config.json")):
        folder = cfg_file.parent.parent.name
        name = folder.rsplit("-", 1)[0].replace("__", ":")
        if runs and not {folder, name, folder.rsplit("-", 1)[0]} & set(runs):
            continue
        by_run.setdefault(name, []).append(cfg_file.parent)
    found = {}
    for name, folders in by_run.items():
        if len(folders) == 1:
            found[f"{name}_text_only"] = folders[0]
            continue
        for folder in folders:
            c = mio.load_json(folder / "config.json")
            pred = "eps" if c["diffusion"]["prediction"] == "epsilon" else "x0"
            label = f"{name}[{pred}, {c['denoiser']['steps']} steps]_text_only"
            found[label if label not in found else f"{folder.parent.name}_text_only"] = folder
    return found


def build(profile: str = "lite", overrides=(), shipped: str | Path | None = None, vae: str | Path | None = None,
          include_runs: bool = True, split: str = "all", out: str | Path | None = None, progress: bool = True,
          protocol: bool = True, runs: list[str] | None = None, with_shipped: bool = True) -> dict:
    """Compute the ladder and write it (quality.json) plus its markdown table. Returns the JSON dict.

    shipped: a MotionDuetPipeline folder (default weights/<profile>/ours_filtered, else weights/lite/...);
    with_shipped=False leaves the shipped model's rows out (a ladder of other settings, e.g. another VAE);
    vae: the pipeline folder whose VAE makes the reconstruction row (default: the shipped one, which must then
    have this config's VAE when it is of this profile: a clear error otherwise).
    protocol=False skips the T2M protocol (no evaluator needed): only the per-item metrics.
    runs: the run folders (names as <cache>/<profile>/runs/denoisers/<name>-<hash>, or the whole folder name) to
    include; None: every trained one.
    """

    t_start = time.perf_counter()
    cfg = C.load(profile, list(overrides))
    say = print if progress else (lambda *a, **k: None)
    wdir = paths.weights_dir()
    shipped = Path(shipped) if shipped else next((p for p in (wdir / profile / "ours_filtered",
                                                              wdir / "lite" / "ours_filtered")
                                                  if (p / "config.json").is_file()), None)
    vae_folder = Path(vae) if vae else shipped
    shipped = shipped if with_shipped else None
    if vae_folder is None:
        raise FileNotFoundError(f"no shipped pipeline in {wdir}/<profile>/ours_filtered; pass --vae a pipeline folder")
    saved_cfg = mio.load_json(vae_folder / "config.json") if (vae_folder / "config.json").is_file() else {}
    if vae is None and saved_cfg.get("profile") == profile:
        # the reconstruction row bounds the models decoded by this config's VAE: a shipped pipeline of this profile
        # trained on another VAE (e.g. the 12,000-step model on the three-cycle VAE) would put the wrong ceiling
        # beside them (another profile's weights, the smoke fallback, are a demonstration and are not checked)
        saved = C.section_from_dict("vae", saved_cfg["vae"], where=str(vae_folder / "config.json"), profile=profile)
        if mio.config_hash(saved) != mio.config_hash(cfg.vae):
            show = lambda v: (",".join(map(str, v)) or '""') if isinstance(v, (tuple, list)) else v  # as --set takes it
            diff = ", ".join(f"vae.{k}={show(v)}" for k, v in dataclasses.asdict(saved).items()
                             if getattr(cfg.vae, k) != v)
            raise ValueError(f"{vae_folder / 'config.json'}: its VAE is not this config's ({diff} there); pass "
                             f"--vae a pipeline decoded by this config's VAE, or --set {diff.replace(', ', ' ')} "
                             f"to score the models of that VAE")
    root = X.data_root(cfg)
    evaluator, ev_folder = X.train_or_load_evaluator(cfg, progress=progress) if protocol else (None, None)
    loader = X.test_loader(cfg, split, X.word_vectorizer(cfg))
    ds = loader.loader.dataset if hasattr(loader, "loader") else loader.dataset
    meta = mio.load_json(Path(root) / "metadata.json")["clips"]
    items = test_items(ds, meta, cfg.data.unit_length)
    mean, std = ds.mean, ds.std
    # which attribute checks count: those passing >= 95% of this split's ground-truth single-action captions
    say("[quality] validating attribute checks on ground truth")
    validation = AT.validate(AT.single_action_items(root, "test", min_frames=cfg.data.min_frames,
                                                    max_frames=cfg.data.max_frames))
    checks = validation["kept"]
    rows, timing = {}, {}

    # ---- real and VAE reconstruction ----
    vae_pipe = MotionDuetPipeline.from_pretrained(vae_folder)
    recon = VAEReconstruction(vae_pipe, mean, std)
    t0 = time.perf_counter()
    rows["real"], rows["vae_reconstruction"] = {}, {}
    if protocol:
        say("[quality] protocol: real, vae_reconstruction")
        res = evaluate({"vae_reconstruction": recon}, loader, evaluator, cfg.eval, include_real=True,
                       multimodality=False)
        rows["real"] = _protocol_row(res["rows"]["Real"])
        rows["vae_reconstruction"] = _protocol_row(res["rows"]["vae_reconstruction"])
    rows["real"].update(item_metrics(items.joints, items.joints, items.captions, items.single, checks))
    rec_joints = per_item_motions(items, lambda idx, x, lens: recon.features(x, lens), mean, std)
    rows["vae_reconstruction"].update(item_metrics(rec_joints, items.joints, items.captions, items.single, checks,
                                                   reconstruction=True))
    rows["vae_reconstruction"]["weights"] = _rel(vae_folder)
    timing["real+vae_reconstruction"] = round(time.perf_counter() - t0, 1)

    # ---- models ----
    models = {}
    if shipped is not None:
        models["ours_filtered_text_only"] = shipped
    if include_runs:
        found = run_folders(profile, runs)
        if runs and not found:
            raise FileNotFoundError(f"--runs {' '.join(runs)}: no such trained run in "
                                    f"{paths.cache_root() / profile / 'runs' / 'denoisers'}")
        models.update(found)
    for name, folder in models.items():
        t0 = time.perf_counter()
        say(f"[quality] model: {name} ({_rel(folder)})")
        pipe = MotionDuetPipeline.from_pretrained(folder)
        gen = TextGenerator(pipe, mean, std, _seed(name), cfg.exp.sample_steps)
        row = _protocol_row(evaluate({name: gen}, loader, evaluator, cfg.eval, include_real=False)["rows"][name]) \
            if protocol else {}
        item_gen = TextGenerator(pipe, mean, std, _seed(name + "/items"), cfg.exp.sample_steps)
        joints = per_item_motions(items, lambda idx, x, lens: item_gen.generate([items.captions[i] for i in idx], lens),
                                  mean, std)
        row.update(item_metrics(joints, items.joints, items.captions, items.single, checks))
        row["weights"] = _rel(folder)
        rows[name] = row
        timing[name] = round(time.perf_counter() - t0, 1)
    clips = (wdir / profile / "test_clips.safetensors") if shipped is not None else None
    if clips is not None and clips.is_file():
        say("[quality] shipped test clips: text only and text + video")
        rows.update(_test_clip_rows(shipped, clips, meta, mean, std, checks, cfg.exp.sample_steps))

    result = {"rows": rows,
              "attribute_checks": {k: validation[k] for k in ("min_accuracy", "captions", "items", "checks", "kept",
                                                               "excluded", "kept_overall", "by_mirror")},
              "config": {"profile": profile, "overrides": list(overrides), "split": split, "protocol": protocol,
                         "eval": dataclasses.asdict(cfg.eval), "test_items": cfg.exp.test_items,
                         "sample_steps": cfg.exp.sample_steps, "data": X.root_hash(Path(root)),
                         "evaluator": ev_folder.name if ev_folder else None,
                         "shipped": _rel(shipped) if shipped else None,
                         "vae": _rel(vae_folder), "travel_min_m": TRAVEL_MIN_M,
                         "per_item": "each test item once: full length cut to the unit length, its first caption"},
              "seconds": {**timing, "total": round(time.perf_counter() - t_start, 1)}}
    out = Path(out) if out else ((paths.REPO_ROOT / "results" / "lite" / "quality.json") if profile == "lite"
                                 else paths.cache_root() / profile / "quality.json")
    mio.save_json(out, result)
    table = paths.figures_dir(profile) / f"table_{out.stem}.md"      # quality.json -> table_quality.md
    mio.atomic_write_text(table, markdown_table(result, out.name))
    say(f"[quality] wrote {out} and {table}")
    return result


def _test_clip_rows(shipped: Path, clips: Path, meta: dict, mean, std, checks, n_steps) -> dict:
    """The shipped model on the shipped test clips (the only test clips whose video features ship): text only
    and text + video, same captions, lengths and seeds."""



    with safe_open(str(clips), "pt") as f:
        info = f.metadata()
        joints_all, lengths, video = f.get_tensor("joints"), f.get_tensor("lengths"), f.get_tensor("video")
    ids, captions = json.loads(info["ids"]), json.loads(info["captions"])
    src = [joints_all[k, :int(n)].numpy().astype(np.float64) for k, n in enumerate(lengths)]
    single = [len(meta.get(i, {}).get("segments", [None, None])) == 1 for i in ids]
    views = torch.tensor([view_of(i, video.shape[1]) for i in ids])
    v = video[torch.arange(len(ids)), views]
    pipe = MotionDuetPipeline.from_pretrained(shipped)
    rows = {}
    c = pipe.denoiser.cfg
    takes_video = c.fusion != "none" and tuple(v.shape[1:]) == (c.video_tokens, c.video_dim)
    arms = (("ours_filtered_text_only@test_clips", None),) + ((("ours_filtered@test_clips", v),) if takes_video else ())
    for name, vid in arms:                  # a text-only model (fusion "none") gets the text-only row alone
        gen = TextGenerator(pipe, mean, std, _seed("test_clips"), n_steps)
        feats = gen.generate(captions, lengths, video=vid)
        motions = _joints_of(feats, lengths, mean, std)
        row = item_metrics(motions, src, captions, single, checks)
        row.update({"weights": _rel(shipped), "clips": ids, "video": vid is not None,
                    "note": "the shipped test clips only (video features ship for these); no protocol metrics"})
        rows[name] = row
    return rows


def _rel(p) -> str:
    p = Path(p).resolve()
    try:
        return str(p.relative_to(paths.REPO_ROOT))
    except ValueError:
        return str(p)


# ---------------------------------------------------------------------------------------------- table
def _fmt(row: dict, key: str, digits: int = 3) -> str:
    v = row.get(key)
    if v is None:
        return "–"
    ci = row.get(f"{key}_ci")
    s = f"{v:.{digits}f}"
    return s + (f" ± {ci:.{digits}f}" if ci is not None and np.isfinite(ci) else "")


def markdown_table(result: dict, source: str = "quality.json") -> str:
    """The ladder as a markdown table (one row per row of `source`, its JSON) plus the attribute checks' validation."""
    heads = [("R@1", "r1", 3), ("R@2", "r2", 3), ("R@3", "r3", 3), ("FID", "fid", 3), ("MM-Dist", "mm_dist", 3),
             ("Diversity", "diversity", 3), ("MModality", "multimodality", 3), ("MPJPE (mm)", "mpjpe_mm", 1),
             ("root travel", "root_travel_ratio", 3), ("skate", "skate_ratio", 3), ("stride (m)", "stride_m", 3),
             ("pace fast/slow", "pace_ratio", 2), ("attributes", "attribute_accuracy", 3)]
    lines = ["# Quality ladder", "",
             f"Made by `motionduet-lite quality` from `{source}`. Real test motions, the VAE's reconstruction "
             "of them (posterior mean: the ceiling of every model decoded by that VAE), and each model; "
             "± is the 95% interval. root travel: median net displacement over the source's (items travelling "
             f"> {TRAVEL_MIN_M} m); stride: median sd of one ankle's lead over the other, items whose caption states "
             "a gait; pace: median speed of walks stated fast over walks stated slow; attributes: share of stated "
             "attributes shown, single-action captions.", "",
             "| row | " + " | ".join(h for h, _, _ in heads) + " |",
             "|---|" + "---|" * len(heads)]
    for name, row in result["rows"].items():
        lines.append(f"| {name} | " + " | ".join(_fmt(row, k, d) for _, k, d in heads) + " |")
    v = result.get("attribute_checks")
    if v:
        lines += ["", f"Attribute checks on ground truth ({v['captions']} single-action test captions; kept at "
                      f">= {v['min_accuracy']:.0%}):", "",
                  "| check | captions | accuracy | original | mirrored | kept |", "|---|---|---|---|---|---|"]
        for k, c in v["checks"].items():
            fm = lambda x: "–" if x is None else f"{x:.3f}"   # noqa: E731
            lines.append(f"| {k} | {c['n']} | {c['accuracy']:.3f} | {fm(c.get('accuracy_original'))} | "
                         f"{fm(c.get('accuracy_mirrored'))} | {'yes' if k in v['kept'] else 'no'} |")
    return "\n".join(lines) + "\n"


def summary_sentence(result: dict, model: str, before: str | None = None) -> str:
    """One sentence of the ladder for the README: the VAE row against real, then `model` (a row name), then
    `before` (another row, e.g. the first shipped model). tests/test_readme_numbers.py checks the README has it."""
    rows = result["rows"]

    def part(name):
        return _row_part(rows[name])

    real, vae = rows["real"], rows["vae_reconstruction"]
    out = (f"the VAE's reconstruction of the test motions scores R@3 {vae['r3']:.3f} (real motions "
           f"{real['r3']:.3f}), FID {vae['fid']:.2f}, MPJPE {vae['mpjpe_mm']:.1f} mm, root travel "
           f"{vae['root_travel_ratio']:.2f} and attribute accuracy {vae['attribute_accuracy']:.3f} (real "
           f"{real['attribute_accuracy']:.3f}); `{model}`: {part(model)}")
    if before:
        out += f"; `{before}`: {part(before)}"
    return out


def _row_part(r: dict) -> str:
    return (f"R@3 {r['r3']:.3f}, FID {r['fid']:.2f}, root travel {r['root_travel_ratio']:.2f}, "
            f"attribute accuracy {r['attribute_accuracy']:.3f}")


def rows_sentence(result: dict, names) -> str:
    """Several model rows of one ladder for the README, "`row`: R@3 .., FID .., ..." joined by "; "."""
    return "; ".join(f"`{n}`: {_row_part(result['rows'][n])}" for n in names)


def gait_sentence(result: dict, names) -> str:
    """The gait measures of a ladder's rows against the real motions' (the docs quote it): median stride of the
    gait captions' items, foot skate, the fast-over-slow pace ratio, attribute accuracy and the protocol's
    FID and R@3 where the row has them."""
    rows = result["rows"]
    real = rows["real"]

    def part(r):
        out = (f"stride {r['stride_m']:.2f} m, skate {r['skate_ratio']:.3f}, pace ratio {r['pace_ratio']:.2f}, "
               f"attribute accuracy {r['attribute_accuracy']:.3f}")
        if r.get("mpjpe_mm") is not None:
            out += f", MPJPE {r['mpjpe_mm']:.1f} mm"
        if r.get("fid") is not None:
            out += f", FID {r['fid']:.2f} (± {r['fid_ci']:.2f}), R@3 {r['r3']:.3f}"
        return out
    return (f"real motions: stride {real['stride_m']:.2f} m, skate {real['skate_ratio']:.3f}, pace ratio "
            f"{real['pace_ratio']:.2f}, attribute accuracy {real['attribute_accuracy']:.3f}; "
            + "; ".join(f"`{n}`: {part(rows[n])}" for n in names))


def by_check_sentence(result: dict, row: str, checks) -> str:
    """One row's accuracy on the named attribute checks, "check 0.33, ..." (the docs quote it)."""
    a = result["rows"][row]["attribute_by_check"]
    return ", ".join(f"{k} {a[k]:.2f}" for k in checks)


def checks_sentence(before: dict, after: dict, row: str = "vae_reconstruction", checks=None) -> str:
    """Per-check attribute accuracy of one row in two ladders, "check a -> b" (the README quotes it)."""
    b, a = before["rows"][row]["attribute_by_check"], after["rows"][row]["attribute_by_check"]
    names = checks or [k for k in a if k in b]
    return ", ".join(f"{k} {b[k]:.2f} → {a[k]:.2f}" for k in names)


def change_sentence(before: dict, after: dict, rows) -> str:
    """Each row's headline metrics in two ladders (e.g. the same runs on two VAEs), "metric a → b (± ci)"; the
    interval is the second ladder's (the README quotes it)."""
    keys = (("R@3", "r3", 3), ("FID", "fid", 2), ("MPJPE", "mpjpe_mm", 1), ("attributes", "attribute_accuracy", 3))
    out = []
    for row in rows:
        b, a = before["rows"][row], after["rows"][row]
        parts = [f"{label} {b[k]:.{n}f} → {a[k]:.{n}f} (± {a[f'{k}_ci']:.{n}f})" for label, k, n in keys
                 if b.get(k) is not None and a.get(k) is not None]
        out.append(f"`{row}` " + ", ".join(parts))
    return "; ".join(out)


# ---------------------------------------------------------------------------------------------- CLI
def add_arguments(p) -> None:
    p.add_argument("--profile", default="lite", choices=PROFILE_NAMES)
    p.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="config overrides")
    p.add_argument("--shipped", default="", help="pipeline folder of the shipped model (default weights/<profile>/"
                                                 "ours_filtered, else weights/lite/ours_filtered)")
    p.add_argument("--vae", default="", help="pipeline folder whose VAE makes the reconstruction row "
                                             "(default: the shipped one, when its VAE is this config's)")
    p.add_argument("--no-runs", action="store_true", help="skip the trained run folders of the cache")
    p.add_argument("--no-shipped", action="store_true", help="leave the shipped model's rows out")
    p.add_argument("--split", default="all", choices=["all", "filtered"], help="the test set (filtered: cleaning-kept)")
    p.add_argument("--out", default="", help="output JSON (default results/lite/quality.json for lite, else cache)")
    p.add_argument("--no-protocol", action="store_true", help="per-item metrics only (no evaluator needed)")
    p.add_argument("--runs", nargs="*", default=None, metavar="RUN",
                   help="only these trained runs (a run name, or its whole <name>-<hash> folder name)")
    p.add_argument("--threads", type=int, default=1, help="torch threads")


def run(args) -> int:
    torch.set_num_threads(max(1, args.threads))
    build(args.profile, args.set, args.shipped or None, args.vae or None, not args.no_runs, args.split,
          args.out or None, protocol=not args.no_protocol, runs=args.runs, with_shipped=not args.no_shipped)
    return 0
