"""Reading saved weights and their JSON, with a one-line error that names the file and the field.

Used by `MotionDuetPipeline.from_pretrained` (a pipeline folder) and `train.load_checkpoint` (a training
checkpoint: model.safetensors, optimizer.safetensors, state.json, config.json). A folder may be truncated by a
full disk, edited by hand or mixed up with another run's; every such case stops here, before any model runs:

    read_safetensors(path)                  -> {name: tensor}; a truncated or non-safetensors file is an error
    load_module(module, path)               every tensor present, none extra, shapes as the module's, finite
    config_sections(path, d, {"vae": ...})  saved config sections, every field present, checked by
                                            config.section_from_dict
    field(path, d, "step", int)             one typed JSON field (missing or wrong type is an error)
    check_format(path, d)                   the folder's weights format is FORMAT_VERSION (else: how to convert)
    convert_weights(folder)                 rewrite older folders under `folder` in the current format

The weights format (docs/weights_format.md): FORMAT_VERSION is written as "format_version" in the JSON that
describes a folder (a pipeline's config.json, a shipped VAE's config.json, evaluator.json, an encoder stage's
config.json, the encoders' shipped.json) and checked when the folder is read. A folder of an older format stops
with one line naming it and the command that converts it; nothing reads an old folder silently.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from safetensors.torch import save as st_save
from torch import Tensor, nn

from . import config as config_mod
from .io import _to_jsonable, atomic_write_bytes, config_hash, load_json, omit_default_fields, save_json

# 1: sections saved with the fields of their time (a missing field read as its former value), buffers optional;
# 2: every field of a section saved and hashed, every buffer in the tensors, the version written beside them
FORMAT_VERSION = 2


class WeightsError(ValueError):
    """A saved weights folder that cannot be used as it is (bad file, missing field, shape mismatch)."""


def read_safetensors(path: str | Path) -> dict[str, Tensor]:
    """All tensors of a .safetensors file (on the CPU), or a WeightsError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing (expected a .safetensors file of weights)")
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError, RuntimeError) as e:
        raise WeightsError(f"{path}: not a readable safetensors file ({_short(e)}); it may be truncated: "
                           "copy it again or retrain") from None


def _shape_fits(shape: tuple, ref: tuple) -> bool:
    """Same shape; a 0 in the model's shape is a size that training sets (e.g. one row per camera)."""
    return len(shape) == len(ref) and all(r == 0 or a == r for a, r in zip(shape, ref))


def check_state(path: str | Path, state: dict[str, Tensor], expected: dict[str, Tensor], what: str = "") -> None:
    """`state` must hold exactly the tensors of `expected`, with the same shapes, finite where floating."""
    missing = [k for k in expected if k not in state]
    extra = [k for k in state if k not in expected]
    hint = f" ({what})" if what else ""
    if missing:
        raise WeightsError(f"{path}: missing tensor(s) {_names(missing)}; the model built from the saved config"
                           f"{hint} needs them")
    if extra:
        raise WeightsError(f"{path}: unexpected tensor(s) {_names(extra)}; the file does not belong to the model "
                           f"built from the saved config{hint}")
    for k, ref in expected.items():
        if k not in state:
            continue
        v = state[k]
        if not _shape_fits(tuple(v.shape), tuple(ref.shape)):
            raise WeightsError(f"{path}: tensor '{k}' has shape {tuple(v.shape)}, the model built from the saved "
                               f"config{hint} expects {tuple(ref.shape)}")
        if v.is_floating_point() and not torch.isfinite(v).all():
            raise WeightsError(f"{path}: tensor '{k}' contains NaN or inf values")


def load_module(module: nn.Module, path: str | Path, what: str = "") -> nn.Module:
    """Load a module's weights from a safetensors file after `check_state` (strict: same names and shapes)."""
    state = read_safetensors(path)
    check_state(path, state, module.state_dict(), what)
    module.load_state_dict(state, strict=True)
    return module


def read_json(path: str | Path) -> dict:
    """A JSON object from `path`: FileNotFoundError if absent, WeightsError if unreadable or not an object."""
    path = Path(path)
    try:
        d = load_json(path)
    except ValueError as e:
        raise WeightsError(str(e)) from None
    except UnicodeDecodeError:
        raise WeightsError(f"{path}: not UTF-8 text (expected JSON)") from None
    if not isinstance(d, dict):
        raise WeightsError(f"{path}: expected a JSON object at the top, got {type(d).__name__}")
    return d


_TYPE_NAMES = {int: "an integer", float: "a number", str: "a string", dict: "an object", list: "a list", bool: "true/false"}


def field(path: str | Path, d: dict, key: str, kind: type | tuple, where: str = "") -> Any:
    """d[key], checked to be of `kind` (bool is not accepted as a number); a WeightsError names file and field."""
    name = f"{where}.{key}" if where else key
    if not isinstance(d, dict) or key not in d:
        raise WeightsError(f"{path}: missing field '{name}'")
    v = d[key]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    ok = isinstance(v, kinds) and not (isinstance(v, bool) and bool not in kinds)
    if float in kinds and isinstance(v, int) and not isinstance(v, bool):
        ok = True
    if not ok:
        want = " or ".join(_TYPE_NAMES.get(k, k.__name__) for k in kinds)
        raise WeightsError(f"{path}: field '{name}' must be {want}, got {v!r}")
    return v


def config_sections(path: str | Path, d: dict, sections: dict[str, type], profile: str = "lite") -> dict:
    """Rebuild saved config sections {name: dataclass} from a JSON dict through config.section_from_dict, the
    config module's own checks (types, ranges, choices, rules between fields), so a saved section is read
    exactly as `config.load` reads one. Every section must be present and a JSON object. Returns {name: section}."""
    out = {}
    for name, cls in sections.items():
        values = field(path, d, name, dict)
        # a field added later, declared omit_default (io.config_hash), is read as its default: the behaviour the
        # folder was made with, and the config hash it was saved under
        values = {**omit_default_fields(cls), **values}
        missing = [f.name for f in dataclasses.fields(cls) if f.name not in values]
        if missing:
            raise WeightsError(f"{path}: section '{name}' lacks field(s) {_names(missing)} (an older weights format); "
                               f"convert the folder with `{convert_command(Path(path).parent)}`")
        try:
            section = config_mod.section_from_dict(name, values, where=str(path), profile=profile)
        except (ValueError, TypeError) as e:
            raise WeightsError(_short(e)) from None
        if not isinstance(section, cls):
            raise WeightsError(f"{path}: section '{name}' is not a {cls.__name__}")
        out[name] = section
    return out


def config_section(path: str | Path, d: dict, cls: type, profile: str = "lite"):
    """One saved section (a train.py checkpoint's config.json) checked as the dataclass `cls` of config.py."""
    name = section_name(cls)
    if name is None:
        return d
    return config_sections(path, {name: d}, {name: cls}, profile)[name]


def convert_command(folder: str | Path) -> str:
    return f"motionduet-lite convert-weights {folder}"


def check_format(path: str | Path, d: dict, folder: str | Path | None = None) -> None:
    """The JSON `d` read from `path` (describing `folder`, default its parent) is of FORMAT_VERSION; else one
    WeightsError line naming the folder, its version and how to convert it."""
    folder = Path(path).parent if folder is None else Path(folder)
    version = d.get("format_version", 1) if isinstance(d, dict) else 1
    if version == FORMAT_VERSION:
        return
    if isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION:
        raise WeightsError(f"{folder}: weights format {version}, newer than this package reads ({FORMAT_VERSION}); "
                           "update motionduet_lite")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise WeightsError(f"{path}: field 'format_version' is {version!r}, expected {FORMAT_VERSION}")
    raise WeightsError(f"{folder}: weights format {version}, this package reads format {FORMAT_VERSION}; convert "
                       f"it with `{convert_command(folder)}`")


def section_name(cls: type) -> str | None:
    """The Config field that holds dataclass `cls` ("vae" for VAEConfig), or None if it is not a section."""
    for f in dataclasses.fields(config_mod.Config):
        if f.name != "profile" and f.default_factory is cls:    # type: ignore[comparison-overlap]
            return f.name
    return None


def _names(keys: list[str], n: int = 3) -> str:
    shown = ", ".join(f"'{k}'" for k in keys[:n])
    return shown + (f" and {len(keys) - n} more" if len(keys) > n else "")


def _short(e: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(e).split()) or type(e).__name__


# ---- converting older folders -------------------------------------------------------------------------------
# Format 1 read a saved section's missing field as the value below (the behaviour the weights were trained with),
# any other missing field as its profile's value. The converter writes those values out; nothing else reads them.
FORMAT1_FIELDS = {"vae": {"decay_steps": 0, "decoder_arch": "cross_attention", "posterior_noise": 1.0,
                          "finetune_steps": 0, "finetune_decay": 0, "finetune_cycles": 1, "finetune_balance": 0.0}}
PIPELINE_SECTIONS = ("vae", "denoiser", "diffusion", "guidance", "text")


def _complete(name: str, values: dict, profile: str, where: Path) -> dict:
    """A format-1 section with every field, read as format 1 read it."""
    section = config_mod.section_from_dict(name, {**FORMAT1_FIELDS.get(name, {}), **values}, str(where), profile)
    return dataclasses.asdict(section)


def _versioned(d: dict) -> dict:
    return {"format_version": FORMAT_VERSION, **{k: v for k, v in d.items() if k != "format_version"}}


def _section_of(values: dict) -> str | None:
    """The config section a bare saved dict belongs to (a training checkpoint's config.json), or None."""
    best, score = None, 0.0
    for f in dataclasses.fields(config_mod.Config):
        if f.name == "profile" or not values:
            continue
        names = {g.name for g in dataclasses.fields(f.default_factory)}
        if set(values) <= names and len(values) / len(names) > score:
            best, score = f.name, len(values) / len(names)
    return best


def _buffers(name: str, section: dict, state: dict[str, Tensor]) -> dict[str, Tensor]:
    """The buffers a format-1 VAE or denoiser file may lack, at the neutral values format 1 loaded them with."""
    if name == "vae":
        n = state["out.weight"].shape[0]
        return {"feature_mean": torch.zeros(n), "feature_std": torch.ones(n), "latent_scale": torch.ones(()),
                "has_feature_stats": torch.zeros((), dtype=torch.bool)}
    if name == "denoiser":
        dv = section["video_dim"]
        return {"dash_center": torch.zeros(dv), "dash_whiten": torch.eye(dv), "dash_view_center": torch.zeros(0, dv)}
    return {}


def _fill_tensors(path: Path, name: str, section: dict) -> bool:
    """Add the buffers `path` lacks (written only when one is missing: the file's bytes are otherwise kept)."""
    state = read_safetensors(path)
    extra = {k: v for k, v in _buffers(name, section, state).items() if k not in state}
    if extra:
        atomic_write_bytes(path, st_save({**state, **extra}))
    return bool(extra)


def _convert_one(folder: Path) -> str | None:
    """Convert `folder` itself when it is a weights folder of an older format; returns what was done, or None."""
    j = lambda name: folder / name                                     # noqa: E731
    if j("config.json").is_file() and j("vae.safetensors").is_file() and j("denoiser.safetensors").is_file():
        d = read_json(j("config.json"))                                # a MotionDuetPipeline folder
        if d.get("format_version") == FORMAT_VERSION:
            return None
        profile = d.get("profile") or "lite"
        for name in PIPELINE_SECTIONS:
            d[name] = _complete(name, field(j("config.json"), d, name, dict), profile, j("config.json"))
        filled = [n for n in ("vae", "denoiser") if _fill_tensors(j(f"{n}.safetensors"), n, d[n])]
        save_json(j("config.json"), _versioned(d))
        return "pipeline" + (f" (buffers added to {', '.join(filled)})" if filled else "")
    if j("evaluator.json").is_file() and j("evaluator.safetensors").is_file():
        d = read_json(j("evaluator.json"))
        if d.get("format_version") == FORMAT_VERSION:
            return None
        d["config"] = _complete("eval", field(j("evaluator.json"), d, "config", dict), "lite", j("evaluator.json"))
        save_json(j("evaluator.json"), _versioned(d))
        return "evaluator"
    if j("config.json").is_file() and j("model.safetensors").is_file():
        d = read_json(j("config.json"))
        if "arch" in d and "sha256" in d:                              # an encoder stage (encoders/store.py)
            if d.get("format_version") == FORMAT_VERSION:
                return None
            save_json(j("config.json"), _versioned(d))
            return "encoder stage"
        name = _section_of(d) if j("state.json").is_file() else None   # a training checkpoint (train.py)
        if name is None:
            return None
        full = _complete(name, d, "lite", j("config.json"))
        # a field added later (omit_default) that the file lacks reads as its default: nothing to write out
        omitted = omit_default_fields(type(getattr(config_mod.Config(), name)))
        full = {k: v for k, v in full.items() if k in d or k not in omitted or v != omitted[k]}
        filled = _fill_tensors(j("model.safetensors"), name, full)
        if _to_jsonable(full) == d and not filled:                             # tuples are lists in the file
            return None
        save_json(j("config.json"), full)
        return f"{name} checkpoint" + (" (buffers added)" if filled else "")
    if j("config.json").is_file() and j("ckpt").is_dir():
        d = read_json(j("config.json"))                                # a shipped VAE (repro.training.ship_vae)
        if "vae" not in d or "config_hash" not in d or d.get("format_version") == FORMAT_VERSION:
            return None
        d["vae"] = _complete("vae", field(j("config.json"), d, "vae", dict), "lite", j("config.json"))
        d["config_hash"] = config_hash(d["vae"])
        save_json(j("config.json"), _versioned(d))
        return "shipped VAE (config_hash recomputed)"
    if j("shipped.json").is_file():
        d = read_json(j("shipped.json"))                               # shipped encoders (repro/shipped.py)
        if "inputs" not in d or d.get("format_version") == FORMAT_VERSION:
            return None
        video = [read_json(c).get("meta", {}).get("video_config") for c in sorted(folder.glob("*/config.json"))]
        video = [v for v in video if isinstance(v, dict)]
        if video and isinstance(d["inputs"], dict) and "video" in d["inputs"]:
            d["inputs"]["video"] = config_hash(_complete("video", video[0], "lite", j("shipped.json")))
        save_json(j("shipped.json"), _versioned(d))
        return "shipped encoders"
    return None


def convert_weights(folder: str | Path) -> list[tuple[Path, str]]:
    """Rewrite every weights folder in or under `folder` that is of an older format in FORMAT_VERSION: every
    config field written out (with the value the old format read it as), keys hashed over every field, the
    buffers an old file lacked added at the values it was loaded with, "format_version" set. Tensors already in a
    file keep their bytes (a .safetensors file is rewritten only when a buffer is added). Returns [(folder, what)]."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder (expected a weights folder to convert)")
    done = []
    for sub, dirs, _ in os.walk(folder):
        dirs.sort()
        sub = Path(sub)
        what = _convert_one(sub)
        if what:
            done.append((sub, what))
    return done


def add_arguments(parser) -> None:
    """`motionduet-lite convert-weights FOLDER...` (cli.py)."""
    parser.add_argument("folders", nargs="+", metavar="FOLDER",
                        help=f"weights folders to rewrite in format {FORMAT_VERSION}, searched recursively "
                             "(docs/weights_format.md)")


def run(args) -> int:
    for f in args.folders:
        done = convert_weights(f)
        for sub, what in done:
            print(f"converted {sub}: {what}")
        if not done:
            print(f"{f}: nothing to convert (already format {FORMAT_VERSION})")
    return 0
