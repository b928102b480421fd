"""Copy the small outputs of a lite run from the cache into results/lite/ so they can be committed and the
next session (or a reader without 4 hours) starts from them. Large artifacts (videos, features) stay in the cache.

    python scripts/collect_lite_results.py [--profile lite]
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from motionduet_lite import paths  # noqa: E402

# (stage, relative path inside the stage folder): metrics, configs, split lists, and small safetensors weights
SMALL = [
    ("clean", "metrics.json"), ("clean", "clean_config.json"), ("clean", "kept.txt"), ("clean", "train_filtered.txt"),
    ("renders", "render_config.json"),
    ("encoders", "config.json"), ("encoders", "probe.json"), ("encoders", "features.json"),
    ("encoders", "pretrained/model.safetensors"), ("encoders", "pretrained/config.json"),
    ("encoders", "finetuned/model.safetensors"), ("encoders", "finetuned/config.json"),
    ("encoders", "distilled/model.safetensors"), ("encoders", "distilled/config.json"),
    ("reproduce", "stages.json"),
]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", default="lite")
    args = ap.parse_args()
    out = REPO / "results" / args.profile
    copied = 0
    for stage, rel in SMALL:
        src = paths.cache_root() / args.profile / stage / rel
        if not src.is_file():
            print(f"  missing (not run yet): {stage}/{rel}")
            continue
        dst = out / stage / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
        copied += 1
        print(f"  {stage}/{rel} ({src.stat().st_size / 1e3:.1f} kB)")
    print(f"copied {copied} files to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
