"""The cleaning study: do the paper's rules catch the anomalies they are aimed at, better than chance?

    motionduet-lite study clean_rules --profile lite      # writes results/lite/clean/study.json (~10 min, 1 core)

A small targeted set of generated clips, built here from the generator (synth/clips.py) and never written to
the dataset: `bases` clean base clips (seed cfg.data.seed + 1000; `extra_clean` more clean-only ones for the
clean reference), and on each of the first `bases`

  * the generator's own anomaly kinds (synth/anomalies.apply, two seeded draws of each type, windowed as in the
    dataset), named by sub-kind (skin_invert_leg, jitter_arm, twisted_foot, head_tilt, ...);
  * the targeted kinds (synth/anomalies.targeted) at every grade of anomalies.GRADES, over the whole clip
    ("clip") and over a drawn window ("window"): head_turn, head_pitch, toe_raise, knee_flip, lr_swap_<group>
    (left/right landmark labels exchanged), back_view (the clean motion through another camera).

Landmarks come from the skeleton (projected) and the skinned mesh (skinned) in the south camera (back_view: its
camera), and, when the pose environment exists, from MediaPipe on renders of a few kinds in the south, east and
north views (`mediapipe_bases` base clips), where the left/right confusion of a back view can happen.

Scores, per landmark source, rule reading (RULE_READINGS) and kind (also per grade and scope, and pooled over
the kinds each rule can / cannot see):

  counts      n and rejected, for the kind and for the clean clips of the same source and view
  recall      the kind's rejection rate; `ceiling` beside it: the share of its clips whose anomaly covers enough
              of the N sampled frames (> N (1 - rho), i.e. 4 of 12) for a perfect per-frame detector to reject
              the video (1 for "clip" scope), and `ceiling_sim`, the same from 4000 windows drawn from the
              generator's window distribution on the study's clip lengths (seeded)
  lift        recall / clean rejection rate (1 = chance: a rejector blind to the anomaly rejects it as often as
              a clean clip); 95 % interval by the log-ratio Wald method, SE(log lift) = sqrt(1/a - 1/n1 + 1/c -
              1/n0) with a, c the rejected counts of n1 anomalous and n0 clean clips, 0.5 added to a and c
              (and 1 to n1, n0) when either is 0 (Haldane-Anscombe), in which case `corrected` is true
  precision   at the set's own base rate (n1 / (n1 + n0), stated as base_rate) and at the dataset's stated
              base rate (cfg.data.anomaly_rate): P = pi r1 / (pi r1 + (1 - pi) r0)

Caveat: every kind is built on the same `bases` clips, so clips of different kinds (and grades) share their base
motion and are not independent; the intervals treat them as independent and are narrower than they should be,
and a kind's clean reference (the `bases + extra_clean` clean clips) can differ by chance from its own base
clips' clean rejection rate (for the rotation-invariant readings, the back_view rows are exactly those base
clips' clean rejections).

VISIBILITY says, for every kind and rule, whether the rule reads a landmark the kind moves ("visible") or not
("not visible by construction"); a not-visible kind can only be rejected at the clean rate (lift ~ 1), so a
finding about it is about the test, and a visible kind that is missed is a finding about the rule.
Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from .. import config as config_mod
from .. import paths
from ..clean import geometry as G
from ..clean import landmarks as LM
from ..clean.score import Context, _save_npz, render_for_pose, sampled
from ..io import save_json
from ..repro import random_drop_ids
from ..synth import anomalies as AN
from ..synth import clips as CL
from ..synth import compose as C
from ..synth import poses as P
from ..synth.anomalies import LR_GROUPS
from ..synth.build import base_id, split_ids

# ------------------------------------------------------------------------------------------ what sees what
# rule families: backface = the face-vs-body readings (literal, corrected: nose, shoulders, hips); facing = the
# camera reading of back-face (shoulders, hips and the camera); head (nose or ears, and the mid-shoulder);
# foot_knee (hip, knee, ankle, foot of each side)
FAMILIES = ("backface", "facing", "head", "foot_knee")
V, NV = "visible", "not visible by construction"
_SKIN = {f"skin_{k}_{limb}": set() if limb == "arm" else {"foot_knee"}
         for k in ("swap", "invert", "collapse") for limb in ("arm", "leg")}
_SEES = {
    **_SKIN,                                     # arm skin moves no landmark; leg skin moves knee / ankle / foot
    "exaggerate_arm": set(), "jitter_arm": set(), "elbow_hyperextension": set(),     # elbows / wrists only
    "jitter_leg": {"foot_knee"}, "twisted_knee": {"foot_knee"}, "twisted_foot": {"foot_knee"},
    "toe_raise": {"foot_knee"}, "knee_flip": {"foot_knee"},
    "jitter_head": {"backface", "head"}, "head_tilt": {"backface", "head"},
    "head_turn": {"backface", "head"}, "head_pitch": {"backface", "head"},
    # a swap leaves every mid-point (the head rule's) alone; swapping all of both legs exchanges the two sides,
    # which the foot-knee rule checks alike
    "lr_swap_torso": {"backface", "facing", "foot_knee"}, "lr_swap_legs": {"foot_knee"},
    "lr_swap_all": {"backface", "facing"},
    # 3D landmarks are rotation-invariant: only the camera reading measures where the body faces
    "back_view": {"facing"},
}
VISIBILITY = {kind: {f: (V if f in sees else NV) for f in FAMILIES} for kind, sees in _SEES.items()}
# the skeleton's landmarks never see the skin
BLIND_SOURCES = {"projected": tuple(_SKIN)}

# rule readings scored: name -> (family or families, geometry validity key(s), config replacement)
RULE_READINGS = {
    "backface:literal": (("backface",), "B", dict(backface_rule="literal")),
    "backface:corrected": (("backface",), "B", dict(backface_rule="corrected")),
    "backface:camera": (("facing",), "B", dict(backface_rule="camera")),
    "head:literal": (("head",), "H", dict(head_rule="literal")),
    "head:ears": (("head",), "H", dict(head_rule="ears")),
    "foot_knee": (("foot_knee",), "F", {}),
    "combined:paper": (("backface", "head", "foot_knee"), "valid", dict(backface_rule="literal", head_rule="literal")),
    "combined:corrected": (("backface", "head", "foot_knee"), "valid", dict(backface_rule="corrected", head_rule="ears")),
    "combined:camera": (("facing", "head", "foot_knee"), "valid", dict(backface_rule="camera", head_rule="ears")),
}


def visibility(kind: str, rule: str, source: str = "skinned") -> str:
    """VISIBILITY for a rule reading (RULE_READINGS key) and landmark source: "visible" when any of the
    reading's families reads a landmark the kind moves, else "not visible by construction"."""
    if kind == "clean":
        return "clean"
    if kind in BLIND_SOURCES.get(source, ()):
        return NV
    fams = RULE_READINGS[rule][0]
    return V if any(VISIBILITY[kind][f] == V for f in fams) else NV


# ------------------------------------------------------------------------------------------------- scores
def needed_invalid(n: int, rho: float) -> int:
    """Fewest invalid frames of n that reject a video (valid share < rho)."""
    return next(m for m in range(n + 1) if (n - m) / n < rho)


def lift_interval(a: int, n1: int, c: int, n0: int, z: float = 1.959964) -> dict:
    """Lift = (a / n1) / (c / n0) with a log-ratio Wald interval.

    When a or c is 0 the interval comes from the Haldane-Anscombe corrected counts (0.5 added to a and c, 1 to
    n1 and n0; `corrected` true) and the lift itself stays the raw ratio: infinite when no clean clip but some
    anomalous one is rejected, undefined (NaN) when neither is."""
    if n1 == 0 or n0 == 0:
        return dict(lift=float("nan"), lo=float("nan"), hi=float("nan"), corrected=False)
    corrected = a == 0 or c == 0
    a_, c_, n1_, n0_ = (a + 0.5, c + 0.5, n1 + 1, n0 + 1) if corrected else (a, c, n1, n0)
    est = (a_ / n1_) / (c_ / n0_)
    se = math.sqrt(max(1 / a_ - 1 / n1_ + 1 / c_ - 1 / n0_, 0.0))
    lift = (a / n1) / (c / n0) if c else (float("inf") if a else float("nan"))
    return dict(lift=lift, lo=est * math.exp(-z * se), hi=est * math.exp(z * se), corrected=corrected)


def fmt_lift(x: dict) -> str:
    """'1.23 [0.90, 1.70]'; an infinite lift prints as 'inf [lo, hi]', an undefined one as 'n/a'."""
    if x["lift"] != x["lift"]:
        return "n/a (none rejected)"
    head = "inf" if math.isinf(x["lift"]) else f"{x['lift']:.2f}"
    return f"{head} [{x['lo']:.2f}, {x['hi']:.2f}]"


def score_group(rej: np.ndarray, clean_rej: np.ndarray, base_rate: float, ceiling=None, ceiling_full=None) -> dict:
    """Counts, recall, clean rejection, lift with interval, precision at the set's and at `base_rate`; with
    `ceiling` (per clip: rejectable by a perfect per-frame detector), its mean and `ceiling_chance` = ceiling +
    (1 - ceiling) * clean rate, the most a detector can reach when the unreachable clips are still rejected at
    the clean rate (recall can pass `ceiling` by that much); with `ceiling_full` (rejectable on the frames at
    the anomaly's full magnitude only), its mean."""
    a, n1, c, n0 = int(rej.sum()), int(rej.size), int(clean_rej.sum()), int(clean_rej.size)
    r1 = a / n1 if n1 else float("nan")
    r0 = c / n0 if n0 else float("nan")
    set_rate = n1 / (n1 + n0) if n1 + n0 else float("nan")
    prec = lambda pi: (pi * r1 / (pi * r1 + (1 - pi) * r0)) if (pi * r1 + (1 - pi) * r0) > 0 else float("nan")
    out = dict(n=n1, rejected=a, recall=r1, clean_n=n0, clean_rejected=c, clean_rate=r0, **lift_interval(a, n1, c, n0),
               set_base_rate=set_rate, precision_set=prec(set_rate), base_rate=base_rate, precision=prec(base_rate))
    if ceiling is not None:
        out["ceiling"] = float(np.mean(ceiling)) if len(ceiling) else float("nan")
        out["ceiling_chance"] = out["ceiling"] + (1 - out["ceiling"]) * r0
    if ceiling_full is not None:
        out["ceiling_full"] = float(np.mean(ceiling_full)) if len(ceiling_full) else float("nan")
    return out


def ceiling_hits(windows: list, lengths: list, n_sample: int, rho: float, level: float = 0.0, fps: int = 20) -> np.ndarray:
    """Per clip: could a perfect per-frame detector reject it? True when more than n_sample (1 - rho) of the
    sampled frames fall where the anomaly's envelope exceeds `level` (0: any trace of it; 0.99: full magnitude).
    windows: (a, b) first and last frame, the envelope rising and falling as anomalies.window's does."""
    m = needed_invalid(n_sample, rho)
    out = []
    for (a, b), T in zip(windows, lengths):
        idx = G.sample_indices(T, n_sample)
        env = C.envelope(T, min(0.3 * fps, (b + 1 - a) / 3), None, a, b + 1)
        out.append(int((env[idx] > level).sum()) >= m)
    return np.array(out, bool)


def simulated_ceiling(lengths, n_sample: int, rho: float, n: int = 4000, seed: int = 0, fps: int = 20,
                      level: float = 0.0) -> float:
    """Share of `n` windows drawn from the generator's window distribution (anomalies.window) on clip lengths
    drawn from `lengths` that a perfect per-frame detector could reject (ceiling_hits at `level`)."""
    rng = np.random.default_rng([seed, 4000])
    Ts = rng.choice(np.asarray(lengths), size=n)
    wins = []
    for T in Ts:
        a, b, _ = AN.window(rng, int(T), fps)
        wins.append((a, b - 1))
    return float(ceiling_hits(wins, list(Ts), n_sample, rho, level, fps).mean())


# ---------------------------------------------------------------------------------------------- the set
@dataclasses.dataclass
class Entry:
    cid: str
    kind: str
    grade: str            # "" for the generator's kinds and clean clips
    scope: str            # "clip" | "window" | "clean"
    joints: np.ndarray
    tag: dict | None      # skinning tag for the skin, or the targeted params
    window: tuple[int, int]
    view: str = "south"


def _sub_kind(kind: str, params: dict) -> str:
    if kind == "skinning_error":
        return f"skin_{params['kind']}_{params['limb']}"
    return params["kind"]


def build_set(bases: int, seed: int, draws: int = 2, fps: int = 20, targeted_kinds=None,
              extra_clean: int = 0, clip_kw: dict | None = None) -> list[Entry]:
    """The study's clips (see the module docstring), plus `extra_clean` clean-only base clips (indices after the
    anomalous ones) for a tighter clean rejection rate; clip_kw goes to synth.clips.make_clip (min_frames, ...).
    Entry ids number the study's clips, not the generator's indices. Same seed, same set."""
    entries: list[Entry] = []
    kinds = tuple(targeted_kinds or AN.TARGETED)
    clip_kw = dict(clip_kw or {})

    def make(i, edit=None):
        try:
            return CL.make_clip(i, seed, fps=fps, edit=edit, **clip_kw)
        except RuntimeError:          # the generator gives up on a few (seed, index) plans: take the next index
            return None
    index = iter(range(10 ** 6))
    for i in range(bases):
        box = {}

        def keep(track):
            box["t"] = track
            return track, None
        clip = None
        while clip is None:
            clip = make(next(index), keep)
        track = box["t"]
        n = track.n
        entries.append(Entry(f"{i:04d}", "clean", "", "clean", clip.joints, None, (0, -1)))
        for ti, typ in enumerate(AN.TYPES):
            for r in range(draws):
                t2, params = AN.apply(track, typ, np.random.default_rng([seed, i, 100 + 10 * ti + r]), fps)
                sub = _sub_kind(typ, params)
                joints = clip.joints if typ == "skinning_error" else P.build_joints(t2)
                win = tuple(params["window"]) if "window" in params else (0, n - 1)
                tag = {"type": typ, "params": params} if typ == "skinning_error" else None
                entries.append(Entry(f"{i:04d}-{typ}-{r}", sub, "", "window" if "window" in params else "clip",
                                     joints, tag, win))
        side = P.SIDES[i % 2]
        for ki, kind in enumerate(kinds):
            for gi, grade in enumerate(AN.GRADES[kind]):
                for scope in (AN.SCOPES if kind != "back_view" else ("clip",)):
                    rng = np.random.default_rng([seed, i, 1000 + 100 * ki + 10 * gi + AN.SCOPES.index(scope)])
                    t2, params = AN.targeted(track, kind, grade, scope, side, rng, fps)
                    name = f"lr_swap_{grade}" if kind == "lr_swap" else kind
                    joints = clip.joints if kind in ("lr_swap", "back_view") else P.build_joints(t2)
                    entries.append(Entry(f"{i:04d}-{kind}-{grade}-{scope}", name, str(grade), scope, joints,
                                         params, tuple(params["window"]),
                                         view=grade if kind == "back_view" else "south"))
    for i in range(bases, bases + extra_clean):
        clip = None
        while clip is None:
            clip = make(next(index))
        entries.append(Entry(f"{i:04d}", "clean", "", "clean", clip.joints, None, (0, -1)))
    return entries


def apply_lr_swap(L: np.ndarray, group: str, frames: np.ndarray) -> np.ndarray:
    """Exchange left and right landmarks of `group` (anomalies.LR_GROUPS) on the frames where `frames` is true."""
    L = L.copy()
    for part in LR_GROUPS[group]:
        i, j = G.IDX[f"left_{part}"], G.IDX[f"right_{part}"]
        L[frames, i], L[frames, j] = L[frames, j].copy(), L[frames, i].copy()
    return L


def entry_landmarks(e: Entry, source: str, ctx) -> np.ndarray:
    """(N, K, 3) camera-space landmarks of an entry's sampled frames (projected / skinned)."""
    sub = sampled(e.joints, ctx.cfg)
    cams = ctx.cameras(sub)
    skin_tag = e.tag if (e.tag or {}).get("type") == "skinning_error" else None
    world = LM.world_landmarks(sub, ctx.body.rest) if source == "projected" else \
        LM.skinned(sub, ctx.body, ctx.weights, skin_tag, ctx.anchors)
    L = LM.in_camera(world, cams, e.view)
    if e.kind.startswith("lr_swap_"):
        idx = G.sample_indices(len(e.joints), ctx.cfg.clean.n_sample_frames)
        L = apply_lr_swap(L, e.grade, (idx >= e.window[0]) & (idx <= e.window[1]))
    return L


def rejections(angles: list[dict], cc, detected=None) -> dict[str, np.ndarray]:
    """Per rule reading: rejected (C,) bool for C clips' frame angles."""
    out = {}
    for rule, (_, key, repl) in RULE_READINGS.items():
        c = dataclasses.replace(cc, **repl)
        out[rule] = np.array([G.frame_validity(a, c, None if detected is None else detected[i])[key].mean() < cc.rho
                              for i, a in enumerate(angles)])
    return out


def score_source(entries: list[Entry], rej: dict, source: str, cc, base_rate: float, ceil: np.ndarray,
                 ref_view: str = "south", ceil_full: np.ndarray | None = None) -> dict:
    """Per rule reading: pooled by visibility, per kind, per kind x grade x scope, each against the clean
    clips seen in `ref_view`."""
    kinds = np.array([e.kind for e in entries])
    grades = np.array([e.grade for e in entries])
    scopes = np.array([e.scope for e in entries])
    views = np.array([e.view for e in entries])
    ref = (kinds == "clean") & (views == ref_view)
    ceil_full = ceil if ceil_full is None else ceil_full
    out = {}
    for rule, r in rej.items():
        row = {"pooled": {}, "kinds": {}, "grades": [],
               "clean": {"view": ref_view, "n": int(ref.sum()), "rejected": int(r[ref].sum()),
                         "rate": float(r[ref].mean()) if ref.any() else float("nan")}}
        vis = np.array([visibility(k, rule, source) for k in kinds])
        for label in (V, NV):
            m = vis == label
            if m.any():
                row["pooled"][label] = score_group(r[m], r[ref], base_rate, ceil[m], ceil_full[m])
        for k in sorted(set(kinds) - {"clean"}):
            m = kinds == k
            row["kinds"][k] = {"visibility": visibility(k, rule, source), **score_group(r[m], r[ref], base_rate, ceil[m], ceil_full[m])}
            for g in sorted(set(grades[m]), key=lambda x: (len(x), x)):
                for sc in sorted(set(scopes[m & (grades == g)])):
                    mm = m & (grades == g) & (scopes == sc)
                    row["grades"].append({"kind": k, "grade": g, "scope": sc, "visibility": visibility(k, rule, source),
                                          **score_group(r[mm], r[ref], base_rate, ceil[mm], ceil_full[mm])})
        out[rule] = row
    return out


# ----------------------------------------------------------------------------------------------- MediaPipe
MP_KINDS = (("clean", ""), ("head_turn", "90"), ("head_pitch", "45"), ("toe_raise", "60"), ("knee_flip", "40"),
            ("skin_invert_leg", ""))
MP_VIEWS = ("south", "east", "north")


def mediapipe_part(entries: list[Entry], bases: int, ctx, cache: Path) -> dict:
    """MediaPipe on renders of MP_KINDS (whole-clip grades; skin_invert_leg made here, the left leg's skin
    inverted) for the first `bases` base clips, each in MP_VIEWS (each view of a clip is a video).

    Also counts how often MediaPipe exchanges left and right: frames where its shoulder line points the other
    way along the camera's x from the skeleton's (MediaPipe world axes taken as x right, y down, z away from
    the camera, from_mediapipe), and of those, the frames where its nose is also on the other side of the
    shoulders in depth: it takes the body to face the other way (a front seen as a back, or the reverse)."""
    want = {(k, g) for k, g in MP_KINDS}
    sel = [e for e in entries if int(e.cid[:4]) < bases and (e.kind, e.grade) in want and e.scope in ("clean", "clip")]
    sel += [dataclasses.replace(e, cid=f"{e.cid}-skin_invert_leg", kind="skin_invert_leg", scope="clip",
                                tag={"type": "skinning_error", "params": {"kind": "invert", "limb": "leg", "side": "left"}})
            for e in entries if int(e.cid[:4]) < bases and e.kind == "clean"]
    sel = [e for e in sel if e.kind != "skin_invert_leg" or e.cid.endswith("-skin_invert_leg")]
    cache.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    infer_s, frames_n = 0.0, 0
    out_e, angles, det = [], [], []
    flips = {v: [0, 0, 0] for v in MP_VIEWS}
    for e in sel:
        f = cache / f"{e.cid}.npz"
        if f.is_file():
            with np.load(f) as d:
                world, detected, secs = d["world"], d["detected"], float(d["seconds"])
        else:
            skin_tag = e.tag if (e.tag or {}).get("type") == "skinning_error" else None
            fr = render_for_pose(e.joints, skin_tag, ctx, MP_VIEWS)
            res = LM.run_mediapipe(fr.reshape(-1, *fr.shape[2:]))
            world = res["world"].reshape(len(MP_VIEWS), -1, 33, 3)
            detected = res["detected"].reshape(len(MP_VIEWS), -1)
            secs = float(res["seconds"])
            _save_npz(f, world=world, detected=detected, seconds=np.float64(secs))
        infer_s += secs
        frames_n += world.shape[0] * world.shape[1]
        sub = sampled(e.joints, ctx.cfg)
        cams = ctx.cameras(sub)
        truth_w = LM.world_landmarks(sub, ctx.body.rest)
        for v, view in enumerate(MP_VIEWS):
            L = LM.from_mediapipe(world[v])
            angles.append(G.frame_angles(L))
            det.append(detected[v])
            out_e.append(dataclasses.replace(e, view=view))
            truth = LM.in_camera(truth_w, cams, view)
            s_mp = np.sign(L[:, G.IDX["right_shoulder"], 0] - L[:, G.IDX["left_shoulder"], 0])
            s_true = np.sign(truth[:, G.IDX["right_shoulder"], 0] - truth[:, G.IDX["left_shoulder"], 0])
            mid = lambda X: (X[:, G.IDX["left_shoulder"]] + X[:, G.IDX["right_shoulder"]]) / 2
            f_mp = np.sign(L[:, G.IDX["nose"], 2] - mid(L)[:, 2])            # + : nose nearer the camera
            f_true = np.sign(truth[:, G.IDX["nose"], 2] - mid(truth)[:, 2])
            flips[view][0] += int(detected[v].sum())
            flips[view][1] += int(((s_mp != s_true) & detected[v]).sum())
            flips[view][2] += int(((s_mp != s_true) & (f_mp != f_true) & detected[v]).sum())
    return dict(entries=out_e, angles=angles, detected=np.stack(det) if det else None,
                lr_flips={v: {"detected_frames": n, "left_right_exchanged": k, "seen_from_the_other_side": b}
                          for v, (n, k, b) in flips.items()},
                seconds_per_frame=infer_s / max(frames_n, 1), total_s=time.perf_counter() - t0, clips=len(sel))


# --------------------------------------------------------------------------------------------------- run
def run_study(profile: str = "lite", overrides=None, bases: int | None = None, mediapipe_bases: int | None = None,
              out: Path | None = None, extra_clean: int | None = None) -> dict:
    """Build the set, score every source and rule reading, write study.json (see the module docstring)."""
    cfg = config_mod.load(profile, overrides)
    cc = cfg.clean
    bases = bases if bases is not None else (40 if profile == "lite" else 4)
    extra_clean = extra_clean if extra_clean is not None else (160 if profile == "lite" else 4)
    mediapipe_bases = mediapipe_bases if mediapipe_bases is not None else (4 if profile == "lite" else 0)
    seed = cfg.data.seed + 1000
    t0 = time.perf_counter()
    d = cfg.data
    entries = build_set(bases, seed, fps=d.fps, extra_clean=extra_clean,
                        clip_kw=dict(min_frames=d.min_frames, max_frames=d.max_frames, compose_prob=d.compose_prob))
    ctx = Context(cfg)
    base_rate = float(cfg.data.anomaly_rate)
    lengths = [len(e.joints) for e in entries if e.kind == "clean"]
    N = cc.n_sample_frames
    win = [e.scope == "window" for e in entries]
    ceil, ceil_full = (np.array([bool(ceiling_hits([e.window], [len(e.joints)], N, cc.rho, level, d.fps)[0]) if w else True
                                 for e, w in zip(entries, win)]) for level in (0.0, 0.99))
    result = {
        "profile": profile, "seed": seed, "bases": bases, "extra_clean": extra_clean, "clips": len(entries), "n_sample_frames": N, "rho": cc.rho,
        "needed_invalid_frames": needed_invalid(N, cc.rho), "base_rate": base_rate,
        "kinds": {k: int(sum(e.kind == k for e in entries)) for k in sorted({e.kind for e in entries})},
        "visibility": VISIBILITY, "blind_sources": {k: list(v) for k, v in BLIND_SOURCES.items()},
        "ceiling_sim": simulated_ceiling(lengths, N, cc.rho, seed=seed, fps=d.fps),
        "ceiling_sim_full": simulated_ceiling(lengths, N, cc.rho, seed=seed, fps=d.fps, level=0.99),
        "ceiling_sim_note": "4000 windows from anomalies.window on the study's clean clip lengths; ceiling_sim counts "
                            "frames with any trace of the anomaly, ceiling_sim_full frames at its full magnitude",
        "sources": {}, "timing_s": {}}
    for source in ("projected", "skinned"):
        t1 = time.perf_counter()
        angles = [G.frame_angles(entry_landmarks(e, source, ctx)) for e in entries]
        rej = rejections(angles, cc)
        result["sources"][source] = score_source(entries, rej, source, cc, base_rate, ceil, ceil_full=ceil_full)
        result["timing_s"][source] = time.perf_counter() - t1
        if source == "skinned":   # measured angles per targeted grade (median over the clips' sampled frames)
            result["angles"] = measured_angles(entries, angles)
    if mediapipe_bases and LM.mediapipe_available():
        mp = mediapipe_part(entries, mediapipe_bases, ctx, paths.stage_dir(profile, "clean") / "study_mediapipe")
        rej = rejections(mp["angles"], cc, mp["detected"])
        views = np.array([e.view for e in mp["entries"]])
        for view in MP_VIEWS:   # each view against its own clean clips
            m = views == view
            result["sources"][f"mediapipe:{view}"] = score_source(
                [e for e, k in zip(mp["entries"], m) if k], {r: v[m] for r, v in rej.items()}, "mediapipe", cc,
                base_rate, np.ones(int(m.sum()), bool), ref_view=view)
        # clean clips seen from the side or the back against the same clips from the front: back_view
        back = [dataclasses.replace(e, kind="back_view", grade=e.view) if e.view != "south" else e
                for e in mp["entries"] if e.kind == "clean"]
        m = np.array([e.kind == "clean" for e in mp["entries"]])
        result["sources"]["mediapipe:views"] = score_source(back, {r: v[m] for r, v in rej.items()}, "mediapipe", cc,
                                                            base_rate, np.ones(int(m.sum()), bool))
        result["mediapipe"] = {k: mp[k] for k in ("lr_flips", "seconds_per_frame", "total_s", "clips")}
        result["mediapipe"].update(bases=mediapipe_bases, views=list(MP_VIEWS), resolution=cc.mediapipe_resolution,
                                   kinds=[f"{k} {g}".strip() for k, g in MP_KINDS])
        result["timing_s"]["mediapipe"] = mp["total_s"]
    elif mediapipe_bases:
        result["mediapipe"] = {"skipped": f"no pose environment; {LM.POSE_INSTALL}"}
    try:
        result["filter"] = filter_composition(profile)
    except FileNotFoundError as e:
        result["filter"] = {"skipped": str(e)}
    result["timing_s"]["total"] = time.perf_counter() - t0
    out = Path(out) if out else default_out(profile)
    save_json(out, result)
    return result


def measured_angles(entries: list[Entry], angles: list[dict]) -> list[dict]:
    """Median of each rule's angle over the sampled frames inside the anomaly, per targeted kind and grade
    ("clip" scope), beside the clean clips' median: what a graded anomaly does to what the rule measures."""
    keys = ("backface_corrected", "backface_camera", "head_literal", "head_ears")
    rows = []
    groups = {}
    for e, a in zip(entries, angles):
        if e.scope in ("clip", "clean") and (e.grade or e.kind == "clean"):
            groups.setdefault((e.kind, e.grade), []).append(a)
    for (k, g), al in sorted(groups.items()):
        row = {"kind": k, "grade": g, "clips": len(al)}
        for key in keys:
            row[key] = float(np.nanmedian(np.concatenate([a[key] for a in al])))
        row["foot_knee_min"] = float(np.nanmedian(np.concatenate([a["foot_knee"].min(-1) for a in al])))
        rows.append(row)
    return rows


def default_out(profile: str) -> Path:
    """results/lite/clean/study.json for the lite profile (committed), the profile's cache otherwise."""
    if profile == "lite":
        return paths.REPO_ROOT / "results" / "lite" / "clean" / "study.json"
    return paths.stage_dir(profile, "clean") / "study.json"


def kind_table(study: dict, source: str = "skinned", rules=("backface:corrected", "backface:camera", "head:ears",
                                                             "foot_knee", "combined:corrected")) -> str:
    """Markdown: kind x rule, "rejected/n recall, lift [lo, hi]" with visibility marked (v / -)."""
    src = study["sources"][source]
    kinds = sorted({k for r in rules for k in src[r]["kinds"]})
    head = "| kind | n | " + " | ".join(rules) + " |"
    rows = [head, "|" + "---|" * (len(rules) + 2)]
    for k in kinds:
        cells = []
        for r in rules:
            x = src[r]["kinds"].get(k)
            if x is None:
                cells.append("-")
                continue
            mark = "v" if x["visibility"] == V else "nv"
            cells.append(f"{mark} {x['rejected']}/{x['n']}, lift {fmt_lift(x)}")
        n = src[rules[0]]["kinds"][k]["n"] if k in src[rules[0]]["kinds"] else "-"
        rows.append(f"| {k} | {n} | " + " | ".join(cells) + " |")
    rows.append(f"| clean ({src[rules[0]]['clean']['view']}, reference) | {src[rules[0]]['clean']['n']} | " +
                " | ".join(f"{src[r]['clean']['rejected']}/{src[r]['clean']['n']}" for r in rules) + " |")
    return "\n".join(rows)


def grade_table(study: dict, source: str = "skinned", rule: str = "combined:corrected", kinds=None) -> str:
    """Markdown: per targeted kind, grade and scope: rejected/n, recall beside its ceiling, lift."""
    rows = ["| kind | grade | scope | rejected / n | recall | ceiling | ceiling + chance | ceiling, full magnitude | lift [95 %] | visibility |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for g in study["sources"][source][rule]["grades"]:
        if kinds and g["kind"] not in kinds:
            continue
        if not g["grade"]:
            continue
        rows.append(f"| {g['kind']} | {g['grade']} | {g['scope']} | {g['rejected']}/{g['n']} | {g['recall']:.2f} | "
                    f"{g['ceiling']:.2f} | {g['ceiling_chance']:.2f} | {g.get('ceiling_full', g['ceiling']):.2f} | {fmt_lift(g)} | {g['visibility']} |")
    return "\n".join(rows)


# ---------------------------------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", default="lite", choices=config_mod.PROFILE_NAMES)
    p.add_argument("--bases", type=int, default=None, help="base clips given anomalies (default 40 lite, 4 otherwise)")
    p.add_argument("--extra-clean", type=int, default=None, help="clean-only base clips (default 160 lite, 4 otherwise)")
    p.add_argument("--mediapipe-bases", type=int, default=None,
                   help="base clips rendered for MediaPipe (default 4 lite, 0 otherwise; needs .venv-pose)")
    p.add_argument("--out", default=None, help="output JSON (default results/lite/clean/study.json for lite)")
    config_mod.add_set_argument(p, "SECTION.FIELD=VALUE", "clean.rho=0.8")


def run(args) -> int:
    s = run_study(args.profile, args.set, args.bases, args.mediapipe_bases, args.out, args.extra_clean)
    print(kind_table(s))
    print(f"wrote {args.out or default_out(args.profile)} in {s['timing_s']['total']:.0f} s")
    return 0


# ------------------------------------------------------------------------------------------- more tables
def visibility_table() -> str:
    """Markdown: VISIBILITY, kind x rule family (v = visible, - = not visible by construction)."""
    rows = ["| kind | " + " | ".join(FAMILIES) + " |", "|---|" + "---|" * len(FAMILIES)]
    for k, fam in VISIBILITY.items():
        rows.append(f"| {k} | " + " | ".join("v" if fam[f] == V else "-" for f in FAMILIES) + " |")
    return "\n".join(rows)


def readings_table(study: dict, source: str = "skinned") -> str:
    """Markdown: every rule reading side by side: clean rejection, pooled visible / not-visible recall and lift."""
    rows = ["| reading | clean rejected | visible: rejected / n | lift [95 %] | not visible: rejected / n | lift [95 %] |",
            "|---|---|---|---|---|---|"]
    for rule, row in study["sources"][source].items():
        c = row["clean"]
        cells = []
        for label in (V, NV):
            x = row["pooled"].get(label)
            cells += ["-", "-"] if x is None else [f"{x['rejected']}/{x['n']} ({x['recall']:.2f})", fmt_lift(x)]
        rows.append(f"| {rule} | {c['rejected']}/{c['n']} ({c['rate']:.2f}) | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def lift_from_metrics(metrics: dict, reading: str = "corrected", rules=("backface", "head", "foot_knee", "combined")):
    """Lift rows from a `clean` run's metrics.json (its P / R counts): per source, rule and anomaly type, the
    type's rejection rate over the clean clips' rate, with the log-ratio interval. The clean counts are
    recovered from each row's n - tp - fn and fp."""
    out = []
    for source, by_reading in metrics["sources"].items():
        for rule in rules:
            row = by_reading[reading][rule]
            for t in ("all", "skinning_error", "data_quality", "mild_deviation"):
                if t not in row:
                    continue
                x = row[t]
                n1 = x["tp"] + x["fn"]
                n0 = x["n"] - n1
                out.append(dict(source=source, rule=rule, type=t, rejected=x["tp"], n=n1, clean_rejected=x["fp"],
                                clean_n=n0, base_rate=n1 / x["n"] if x["n"] else float("nan"),
                                precision=x["precision"], recall=x["recall"],
                                **lift_interval(x["tp"], n1, x["fp"], n0)))
    return out


def lift_rows_table(rows) -> str:
    head = ["| source | rule | type | rejected / n | clean rejected / n | base rate | P | R | lift [95 %] |",
            "|---|---|---|---|---|---|---|---|---|"]
    return "\n".join(head + [f"| {r['source']} | {r['rule']} | {r['type']} | {r['rejected']}/{r['n']} | "
                             f"{r['clean_rejected']}/{r['clean_n']} | {r['base_rate']:.2f} | {r['precision']:.2f} | "
                             f"{r['recall']:.2f} | {fmt_lift(r)} |" for r in rows])


def mediapipe_table(study: dict, rule: str = "combined:corrected") -> str:
    """Markdown: MediaPipe per view: clean rejection, each kind's rejected / n and lift, left/right exchanges."""
    views = [k.split(":")[1] for k in study["sources"] if k.startswith("mediapipe:") and k != "mediapipe:views"]
    if not views:
        return "(no MediaPipe part: " + study.get("mediapipe", {}).get("skipped", "not run") + ")"
    kinds = sorted(study["sources"][f"mediapipe:{views[0]}"][rule]["kinds"])
    rows = ["| view | left/right exchanged frames | clean rejected | " + " | ".join(kinds) + " |",
            "|---|---|---|" + "---|" * len(kinds)]
    for v in views:
        src = study["sources"][f"mediapipe:{v}"][rule]
        fl = study["mediapipe"]["lr_flips"][v]
        cells = [f"{src['kinds'][k]['rejected']}/{src['kinds'][k]['n']}, lift {fmt_lift(src['kinds'][k])}" for k in kinds]
        rows.append(f"| {v} | {fl['left_right_exchanged']}/{fl['detected_frames']} | {src['clean']['rejected']}/"
                    f"{src['clean']['n']} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def filter_composition(profile: str = "lite", filtered_path: Path | None = None) -> dict:
    """What the filtered split removes from train.txt, by anomaly type, and what a seeded random drop of the
    same size removes (repro.random_drop_ids, drop seed 0). Types and splits are recomputed from the
    generator's seeded assignment (synth/anomalies.assign_types, synth/build.split_ids; a mirror shares its
    clip's type), so the motions need not be built. filtered_path: default results/lite/clean/train_filtered.txt
    for lite, the profile's cleaning stage otherwise."""
    cfg = config_mod.load(profile)
    d = cfg.data
    if filtered_path is None:
        filtered_path = (paths.REPO_ROOT / "results" / "lite" / "clean" if profile == "lite"
                         else paths.stage_dir(profile, "clean")) / "train_filtered.txt"
    if not Path(filtered_path).is_file():
        raise FileNotFoundError(f"{filtered_path}: needs the cleaning stage (motionduet-lite clean --profile {profile})")
    kinds = AN.assign_types(d.n_base, d.anomaly_rate, d.anomaly_mix, d.seed)
    types = {}
    for i, k in enumerate(kinds):
        types[base_id(i)] = k or "clean"
        types["M" + base_id(i)] = k or "clean"
    tr = split_ids(d.n_base, d.split, d.seed)["train"]
    train = sorted([base_id(i) for i in tr] + (["M" + base_id(i) for i in tr] if d.mirror else []))
    filtered = Path(filtered_path).read_text().split()
    unknown = sorted(set(filtered) - set(train))
    if unknown:
        raise ValueError(f"{filtered_path}: {len(unknown)} ids are not in the generated train split (e.g. {unknown[0]}); "
                         f"expected a split of profile {profile!r}'s dataset")
    removed = sorted(set(train) - set(filtered))
    drop = sorted(set(train) - random_drop_ids(train, filtered, 0, d.seed))
    count = lambda ids: {t: sum(types[c] == t for c in ids) for t in ("clean",) + AN.TYPES}
    anom = [c for c in train if types[c] != "clean"]
    return {"train": len(train), "filtered": len(filtered), "removed": len(removed), "removed_by_type": count(removed),
            "random_drop_by_type": count(drop), "train_by_type": count(train),
            "anomalous_kept": sum(c in set(filtered) for c in anom), "anomalous": len(anom),
            "precision_of_removal": (len(removed) - count(removed)["clean"]) / max(len(removed), 1)}
