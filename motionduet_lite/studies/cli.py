"""`motionduet-lite study NAME ...`: run one study of motionduet_lite/studies (the list: `motionduet-lite study`).

Only the named study's module is imported; its own arguments follow its name (`motionduet-lite study NAME --help`).
"""
from __future__ import annotations

import argparse

from . import STUDIES, module


def listing() -> str:
    width = max(map(len, STUDIES))
    return "studies:\n" + "\n".join(f"  {name:{width}s}  {help_text}" for name, (_, help_text) in STUDIES.items())


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = listing()
    p.add_argument("name", nargs="?", default=None, metavar="NAME", help="the study (see the list below)")
    p.add_argument("rest", nargs=argparse.REMAINDER, metavar="...", help="the study's own arguments")


def parser(name: str) -> argparse.ArgumentParser:
    """The argument parser of study `name` (its module's add_arguments, its docstring as the help)."""
    mod = module(name)
    p = argparse.ArgumentParser(prog=f"motionduet-lite study {name}", description=mod.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    mod.add_arguments(p)
    return p


def run(args) -> int:
    if args.name is None:
        print(listing())
        return 0
    study_args = parser(args.name).parse_args(args.rest)
    return int(module(args.name).run(study_args) or 0)
