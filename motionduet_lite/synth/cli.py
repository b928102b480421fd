"""`motionduet-lite data ...`: build or inspect the embedded HumanML3D-format dataset.

    motionduet-lite data build --profile lite --out DIR [--set data.n_base=500] [--workers 2]
    motionduet-lite data build --profile smoke                  # into the cache (paths.stage_dir)
    motionduet-lite data check DIR                              # every problem, one a line; exit 1 if any
    motionduet-lite data stats DIR [--json]                     # refuses (exit 1) a folder that fails the check
    motionduet-lite data convert-glove DIR/glove                # T2M's GloVe pickles -> .npy + text vocab, once
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .. import config
from ..dataset import check_folder
from ..eval.words import convert_glove
from . import ensure_dataset
from .build import build_dataset
from .stats import dataset_stats, format_stats

RESUMES = True        # an interrupted `data build` continues from its finished clips (cli.py's Ctrl-C message)
BUILD_SECTIONS = ("data",)   # the config sections `data build` reads; an override of any other is refused


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="data_command", required=True)
    b = sub.add_parser("build", help="generate the dataset (HumanML3D layout)")
    b.add_argument("--profile", default="lite", help="smoke | lite | paper (default lite)")
    b.add_argument("--out", default=None, help="an empty or missing folder (default: the profile's cache)")
    config.add_set_argument(b, "data.FIELD=VALUE", "data.n_base=500")
    b.add_argument("--workers", type=int, default=None, help="generator processes (default data.workers)")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    c = sub.add_parser("check", help="validate a HumanML3D-layout folder: list every problem, exit 1 if any")
    c.add_argument("root", help="dataset folder")
    g = sub.add_parser("convert-glove", help="convert T2M's GloVe files (our_vab_*.pkl) to .npy + a text vocab "
                                             "once; the evaluator reads only the converted form")
    g.add_argument("folder", help="the glove/ folder of the T2M release")
    g.add_argument("--prefix", default="our_vab", help="file prefix (default our_vab)")
    s = sub.add_parser("stats", help="statistics of a HumanML3D-layout folder (after the check)")
    s.add_argument("root", help="dataset folder")
    s.add_argument("--sample", type=int, default=200, help="clips measured for skating / penetration")
    s.add_argument("--json", action="store_true", help="print JSON instead of text")


def run(args) -> int:
    if args.data_command == "build":
        config.check_option("--workers", args.workers, 1)
        unused = sorted(set(config.parse_overrides(args.set)) - set(BUILD_SECTIONS))
        if unused:
            raise ValueError(f"--set: `data build` uses only the {', '.join(BUILD_SECTIONS)} section; drop the "
                             f"override(s) of {', '.join(unused)} (they would be ignored)")
        cfg = config.load(args.profile, args.set)
        if args.out is None:
            root = ensure_dataset(cfg, progress=not args.quiet)
            print(f"dataset ready at {root}")
            return 0
        build_dataset(cfg.data, args.out, workers=args.workers, progress=not args.quiet)
        return 0
    if args.data_command == "convert-glove":
        for path in convert_glove(args.folder, args.prefix):
            print(path)
        return 0
    if args.data_command == "stats":
        config.check_option("--sample", args.sample, 1)
    problems = check_folder(args.root)
    if problems:
        for line in problems:
            print(line, file=sys.stderr)
        print(f"motionduet-lite data {args.data_command}: {len(problems)} problem(s) in {args.root}", file=sys.stderr)
        return 1
    if args.data_command == "check":
        n = len(list((Path(args.root) / "new_joint_vecs").glob("*.npy")))
        print(f"{args.root}: ok ({n} clips checked)")
        return 0
    stats = dataset_stats(args.root, args.sample)
    print(json.dumps(stats, indent=1) if args.json else format_stats(stats))
    return 0
