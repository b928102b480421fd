"""One clip from (config, index): plan 1-3 actions, generate the joints, captions and the anomaly tag.

Everything random in clip i comes from np.random.default_rng([seed, i, stream]) (stream 0 motion, 1 captions,
2 anomaly), so a clip does not depend on which worker made it or in which order. Walkthrough:
notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import features as F
from . import actions as A
from . import anomalies as AN
from . import captions as CAP
from . import compose as C
from . import poses as P

LOCOMOTION = tuple(n for n, a in A.ACTIONS.items() if a.family == "locomotion")


@dataclass
class Clip:
    joints: np.ndarray                  # (T, 22, 3) world positions, T = stored frames + 1
    segments: list[dict]                # [{"action", "start", "end", "params"}], seconds of the stored motion
    captions: list[list]                # whole-clip captions (token lists)
    segment_captions: list[tuple]       # (tokens, start, end) for compositions
    anomaly: dict | None


def plan(rng: np.random.Generator, compose_prob: float) -> list[tuple[str, dict]]:
    """Pick 1 action, or 2-3 in sequence (often starting with locomotion), with their sampled params."""
    names = A.ACTION_NAMES
    k = 1 if rng.random() >= compose_prob else int(rng.choice([2, 3], p=[0.65, 0.35]))
    chosen: list[str] = []
    for i in range(k):
        ok = [n for n in names if n not in chosen[-1:]
              and (A.ACTIONS[n].position == "any" or (A.ACTIONS[n].position == "first" and i == 0)
                   or (A.ACTIONS[n].position == "last" and i == k - 1))]
        if i == 0 and k > 1 and rng.random() < 0.5:
            ok = [n for n in ok if n in LOCOMOTION]
        if i > 0 and chosen[-1] in ("turn", "spin") and "turn" in ok:
            ok.remove("turn")
        chosen.append(ok[int(rng.integers(len(ok)))])
    return [(n, A.ACTIONS[n].sample(rng)) for n in chosen]


def fit_durations(seconds: list[float], pads: list[int], fps: int, min_frames: int, max_frames: int) -> list[int]:
    """Frames per action so that actions + pads + 1 fits [min_frames + 1, max_frames + 1] total frames."""
    frames = [max(int(round(s * fps)), 20) for s in seconds]
    budget = max_frames + 1 - sum(pads)
    if sum(frames) > budget:                                # shrink proportionally, never below 60 %
        scale = budget / sum(frames)
        frames = [max(int(f * scale), int(0.6 * f), 20) for f in frames]
        while sum(frames) > budget:
            i = int(np.argmax(frames))
            frames[i] -= 1
    short = min_frames + 1 - (sum(frames) + sum(pads))
    if short > 0:
        frames[-1] += short
    return frames


def make_clip(index: int, seed: int, fps: int = 20, min_frames: int = 40, max_frames: int = 196,
              compose_prob: float = 0.35, n_captions: int = 3, anomaly: str | None = None, edit=None) -> Clip:
    """Generate base clip `index`. The stored motion has T-1 = joints.shape[0] - 1 frames in [min, max].

    edit: optional callable track -> (track, tag) applied after the anomaly (the cleaning study's targeted
    anomalies, synth/anomalies.targeted); its tag replaces the clip's."""
    rng = np.random.default_rng([seed, index, 0])
    segs = plan(rng, compose_prob)
    while True:
        pads = [int(rng.integers(3, 10))] + [int(rng.integers(0, 5)) for _ in segs[1:]] + [int(rng.integers(3, 10))]
        if segs[0][0] == "stand_up":                        # seated at the start / end: no standing pad there
            pads[0] = 0
        if segs[-1][0] == "sit_down":
            pads[-1] = 0
        frames = fit_durations([A.ACTIONS[n].seconds(p) for n, p in segs], pads, fps, min_frames, max_frames)
        if sum(frames) + sum(pads) <= max_frames + 1:
            break
        segs = segs[:-1]                                    # too long even when compressed: drop the last action
    ctx = C.Context(rng, fps=fps, width=float(rng.uniform(0.1, 0.125)))
    tracks, seg_meta = [], []
    start = 0
    for i, ((name, params), n) in enumerate(zip(segs, frames)):
        if pads[i]:
            tracks.append(_pad(ctx, pads[i]))
            start += pads[i]
        tracks.append(A.ACTIONS[name].make(ctx, params, n))
        seg_meta.append({"action": name, "start": round(start / fps, 2), "end": round((start + n - 1) / fps, 2),
                         "params": params})
        start += n
    if pads[-1]:
        tracks.append(_pad(ctx, pads[-1]))
    track = C.sequence(tracks)
    tag = None
    if anomaly is not None:
        track, params = AN.apply(track, anomaly, np.random.default_rng([seed, index, 2]), fps)
        if "window" in params:                              # stored motion drops the last frame
            params["window"][1] = min(params["window"][1], track.n - 2)
        tag = {"type": anomaly, "params": params}
    if edit is not None:
        track, tag = edit(track)
    joints = P.build_joints(track)
    crng = np.random.default_rng([seed, index, 1])
    pairs = [(n, p) for n, p in segs]
    caps = CAP.clip_captions(pairs, crng, n_captions)
    seg_caps = []
    if len(segs) > 1:
        for (n, p), m in zip(pairs, seg_meta):
            seg_caps.append((CAP.sentence([(n, p)], crng, [int(crng.integers(1, 3))]), m["start"], m["end"]))
    return Clip(joints=joints, segments=seg_meta, captions=caps, segment_captions=seg_caps, anomaly=tag)


def _pad(ctx: C.Context, n: int):
    """Idle standing frames before, between and after actions."""
    return C.idle(ctx, ctx.stand(n), 0.02)


def action_example(name: str, seed: int = 0, index: int = 0, fps: int = 20) -> tuple[np.ndarray, dict]:
    """One action on its own at its natural duration, as the dataset stores it (canonicalised through the
    263 features): (joints (T, 22, 3) float32, params). For galleries and quick looks."""
    if name not in A.ACTIONS:
        raise ValueError(f"unknown action {name!r}; expected one of {', '.join(A.ACTION_NAMES)}")
    rng = np.random.default_rng([seed, index, 0])
    a = A.ACTIONS[name]
    p = a.sample(rng)
    ctx = C.Context(rng, fps=fps)
    n = int(np.clip(round(a.seconds(p) * fps), 40, 196)) + 1
    joints = P.build_joints(a.make(ctx, p, n))
    return F.features_to_joints(F.joints_to_features(joints, uniform=False)), p
