"""The `motionduet-lite` command: one subcommand per pipeline stage.

Each subcommand lives in the module that does the work; this file only lists them. A module registers itself by exposing `add_arguments(parser)` and `run(args)`.

    motionduet-lite data build --profile lite --out DIR
    motionduet-lite render --profile lite [--shard k/N]
    motionduet-lite <command> --help
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .io import WriteError

# (command, module, one-line help). Modules are imported only when their command runs.
COMMANDS: list[tuple[str, str, str]] = [
    ("reproduce", "motionduet_lite.repro.reproduce", "run every stage in order, skipping what is cached"),
    ("encoders", "motionduet_lite.repro.encoder_stage", "train the lite video encoders, build the video feature cache"),
    ("data", "motionduet_lite.synth.cli", "build or inspect the embedded HumanML3D-format dataset"),
    ("render", "motionduet_lite.render.job", "render every clip x 4 views (skinned body, headless pyvista)"),
    ("clean", "motionduet_lite.clean.score", "run the cleaning rules, score them against anomaly tags, write the filtered split"),
    ("show", "motionduet_lite.viz", "export a dataset clip or a generated file as a GIF/MP4 stick figure, a keyframe strip (PNG) or BVH"),
    ("tables", "motionduet_lite.repro.regenerate", "rebuild every paper table and claim verdict from stored result JSONs"),
    ("collect", "motionduet_lite.repro.collect", "copy a run's small outputs (results, curves, shipped weights) from the cache into results/ and weights/"),
    ("train", "motionduet_lite.repro", "train the VAE and one denoiser run of the grid (works under torchrun)"),
    ("generate", "motionduet_lite.generate", "generate motions from a saved pipeline folder as .npy, .bvh, .gif, .mp4 or .npz"),
    ("study", "motionduet_lite.studies.cli", "run one of the studies behind the README's numbers: motionduet-lite study NAME --help"),
    ("figures", "motionduet_lite.teach.key_figures", "draw each notebook's key figure from the committed results; --check compares"),
    ("convert-weights", "motionduet_lite.weights", "rewrite weights folders of an older format in the current one (docs/weights_format.md)"),
]


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser; only `command`'s module is imported (so one stage's heavy imports never slow
    or break another's)."""
    parser = argparse.ArgumentParser(prog="motionduet-lite", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module, help_text in COMMANDS:
        p = sub.add_parser(name, help=help_text)
        p.set_defaults(_module=module)
        if name == command:
            importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command).parse_args(argv)
    module = importlib.import_module(args._module)
    try:
        return int(module.run(args) or 0)
    except (ValueError, FileNotFoundError) as e:   # bad input: say what is wrong, no traceback
        end_progress_bars()
        print(f"motionduet-lite {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:                           # the machine refused (disk full, read-only folder): one line
        end_progress_bars()
        print(f"motionduet-lite {args.command}: error: {os_error_line(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        end_progress_bars()
        # a module whose work resumes mid-step (per clip) says so with RESUMES = True
        then = ("rerun the same command to resume where it stopped" if getattr(module, "RESUMES", False) else
                "finished outputs are kept; rerunning the same command redoes the unfinished step")
        print(f"motionduet-lite {args.command}: interrupted; {then}", file=sys.stderr)
        return 130


def end_progress_bars() -> None:
    """Close the progress bars an error left open: a bar closed this way ends its line (or clears it), so the
    error printed next starts on a fresh line instead of after the bar. Only tqdm draws bars here; when it was
    never imported there is none."""
    tqdm = sys.modules.get("tqdm")
    for bar in list(getattr(getattr(tqdm, "tqdm", None), "_instances", ()) or ()):
        try:
            bar.close()
        except Exception:                          # noqa: BLE001 (a bar that cannot close must not hide the error)
            pass


def os_error_line(e: OSError) -> str:
    """One line for an OSError: io.WriteError already names the user's path; others get file + reason."""
    if isinstance(e, WriteError) or not e.filename:
        return str(e)
    return f"{e.filename}: {e.strerror or e}"


if __name__ == "__main__":
    sys.exit(main())
