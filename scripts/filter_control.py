"""Train the control for "filtering helps" (the baseline on the filtered split against the baseline on a random
drop of as many clips, several training seeds) and write results/lite/filter_control/control.json.

    python scripts/filter_control.py                       # lite, seeds 0, 1, 2 (resumes)
    python scripts/filter_control.py --seeds 1,2,3,4       # five seeds per arm (the committed run: 15 denoisers
                                                           # in 2,061 s on 2 cores, the shipped VAE reused)
    python scripts/filter_control.py --report-only         # the report from the committed result files
See motionduet_lite/studies/filter_control.py.
"""
import argparse

from motionduet_lite import io as mio
from motionduet_lite import paths
from motionduet_lite.studies import filter_control as control


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", default="lite")
    p.add_argument("--seeds", default="1,2", help="extra training seeds (seed 0 is always trained)")
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args(argv)
    out = control.FOLDER if a.profile == "lite" else paths.stage_dir(a.profile, "filter_control")
    if not a.report_only:
        seeds = tuple(int(s) for s in a.seeds.split(",") if s.strip())
        control.train(a.profile, seeds)
        print(f"copied {len(control.collect(a.profile, out))} result files to {out / 'results'}")
    path = control.write_report(out / "results", a.profile, out)
    r = mio.load_json(path)                        # the report just written (not computed a second time)
    for name in ("against_random_drop", "against_unfiltered"):
        print(f"{name}: {r[name]['verdict']} ({r[name].get('why', '')})")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
