"""The package's studies: measurements beyond the paper's tables, each behind numbers the README quotes.

    motionduet-lite study                      # the list below
    motionduet-lite study NAME --help          # one study's arguments
    motionduet-lite study NAME ...

Every study is a module of one shape: a docstring (what it measures, its command, what it writes),
`add_arguments(parser)`, `run(args) -> int`, and the functions that write its JSON and the sentences the README
quotes from that JSON (tests/test_readme_numbers.py checks them). Studies whose conclusion is recorded and that
nothing reruns were removed; docs/studies.md keeps what each study found, kept or removed, with its numbers.
Nothing else in the package imports this package (the command line does, through STUDIES).
"""
from __future__ import annotations

import importlib
from types import ModuleType

# name -> (module under motionduet_lite.studies, one-line help). Modules are imported only when their study runs.
STUDIES: dict[str, tuple[str, str]] = {
    "vae": ("vae", "train, score and export lite VAE variants (resumable); the walk-stride figure"),
    "convergence": ("convergence", "one grid run trained in stages of growing length, each stage evaluated"),
    "ship": ("ship", "ship a convergence-study model as weights/lite/<run> with its model card"),
    "quality": ("quality", "the quality ladder: real, VAE reconstruction and models, one table"),
    "probe": ("probe", "how far each auto-guidance weak model moves the prediction; DASH's terms held out"),
    "dash_share": ("dash_share", "the weighted DASH term's share of the training loss, from the committed curves"),
    "gallery": ("gallery", "12 fixed prompts: real, baseline, ours (text), ours (text + video), attribute checks"),
    "unseen_appearance": ("unseen_appearance", "motion from renders of an appearance the video encoder never saw"),
    "clean_rules": ("clean_rules", "score the cleaning rules on targeted anomalies: counts, lift over chance, ceilings"),
    "filter_control": ("filter_control", "the control for 'filtering helps': the filtered split against a random drop"),
    "cross_machine": ("cross_machine", "how far a lite rerun on another machine is from the committed results"),
}


def module(name: str) -> ModuleType:
    """The module of study `name`; ValueError naming the studies for an unknown one."""
    if name not in STUDIES:
        raise ValueError(f"study {name!r}: expected one of {', '.join(STUDIES)}")
    return importlib.import_module(f"{__name__}.{STUDIES[name][0]}")
