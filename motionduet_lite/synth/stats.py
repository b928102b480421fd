"""Statistics of a HumanML3D-layout folder (ours, or a real one: metadata-dependent rows are skipped then).

    stats = dataset_stats(root)       # clips, captions, vocabulary, lengths, actions, anomalies, plausibility
    print(format_stats(stats))

Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from .. import dataset as D
from ..io import load_json
from . import checks as K


def read_ids(root: Path, name: str) -> list[str]:
    """IDs of a split file (dataset.read_split: names the file when it is missing, empty or not UTF-8)."""
    return D.read_split(root, name)


def parse_text_line(line: str, where: str = "text line") -> tuple[str, list[tuple[str, str]], float, float]:
    """'caption#w/POS w/POS#start#end' -> (caption, [(word, POS)], start, end); raises on a malformed line."""
    cap = D.parse_caption_line(line, where)
    toks = []
    for t in cap.tokens:
        word, _, pos = t.rpartition("/")
        if not word or not pos:
            raise D.DataError(f"{where}: token {t!r} is not word/POS in {line!r}")
        toks.append((word, pos))
    return cap.text, toks, cap.start, cap.end


def dataset_stats(root, plausibility_sample: int = 200, seed: int = 0) -> dict:
    """Counts and plausibility numbers for the folder `root`."""
    if plausibility_sample < 1:
        raise ValueError(f"plausibility_sample (--sample) = {plausibility_sample}: expected >= 1 clips to measure")
    root = Path(root)
    ids = read_ids(root, "all")
    lengths, n_caps, n_seg_caps = [], 0, 0
    vocab, words = set(), Counter()
    for cid in ids:
        lengths.append(int(D.load_motion(root / "new_joint_vecs" / f"{cid}.npy", mmap=True).shape[0]))
        for c in D.read_captions(root / "texts" / f"{cid}.txt"):
            n_caps += 1
            n_seg_caps += (c.start, c.end) != (0.0, 0.0)
            vocab.update(t.rpartition("/")[0] for t in c.tokens)
            words.update(c.text.replace(",", " ").replace(".", " ").split())
    lengths = np.array(lengths)
    out = {"clips": len(ids), "mirrors": sum(x.startswith("M") for x in ids), "captions": n_caps,
           "segment_captions": n_seg_caps, "vocabulary_lemmas": len(vocab), "vocabulary_words": len(words),
           "mean_frames": float(lengths.mean()), "min_frames": int(lengths.min()), "max_frames": int(lengths.max()),
           "hours": float(lengths.sum() / 20 / 3600),
           "splits": {k: len(read_ids(root, k)) for k in ("train", "val", "test", "train_val")
                      if k in D.REQUIRED_SPLITS or (root / f"{k}.txt").is_file()}}
    meta_path = root / "metadata.json"
    clean = ids
    if meta_path.is_file():
        clips = load_json(meta_path)["clips"]
        base = [c for c in ids if clips[c]["mirror_of"] is None]
        out["actions"] = dict(sorted(Counter(a for c in base for a in set(clips[c]["actions"])).items()))
        out["actions_per_clip"] = dict(sorted(Counter(len(clips[c]["actions"]) for c in base).items()))
        out["anomalies"] = dict(sorted(Counter((clips[c]["anomaly"] or {}).get("type", "none") for c in base).items()))
        out["anomaly_kinds"] = dict(sorted(Counter(clips[c]["anomaly"]["params"]["kind"] for c in base
                                                   if clips[c]["anomaly"]).items()))
        clean = [c for c in ids if clips[c]["anomaly"] is None or clips[c]["anomaly"]["type"] == "skinning_error"]
    rng = np.random.default_rng(seed)
    sample = sorted(rng.choice(clean, size=min(plausibility_sample, len(clean)), replace=False).tolist())
    rows = []
    for cid in sample:
        j = D.load_joints(root / "new_joints" / f"{cid}.npy").astype(np.float64)
        sk, g, v = K.foot_skating(j), K.ground_contact(j), K.angle_violations(j)
        rows.append([sk["contact_speed_mean"], sk["contact_speed_p95"], sk["skate_ratio"], g["penetration"],
                     g["float_p05"], max(v.values())])
    if not rows:                      # no clean clip with joint positions to measure
        out["plausibility"] = {"clips_measured": 0}
        return out
    r = np.array(rows)
    out["plausibility"] = {"clips_measured": len(sample), "contact_speed_mean_mps": float(r[:, 0].mean()),
                           "contact_speed_p95_mps": float(np.percentile(r[:, 1], 95)),
                           "skate_ratio_mean": float(r[:, 2].mean()), "penetration_max_m": float(r[:, 3].max()),
                           "toe_float_max_m": float(r[:, 4].max()),
                           "clips_with_angle_violations": int((r[:, 5] > 0).sum())}
    return out


def format_stats(stats: dict) -> str:
    lines = []
    for k, v in stats.items():
        if isinstance(v, dict):
            lines.append(f"{k}:")
            lines += [f"  {kk}: {vv:.4g}" if isinstance(vv, float) else f"  {kk}: {vv}" for kk, vv in v.items()]
        else:
            lines.append(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}")
    return "\n".join(lines)
