"""Reading saved weights and their JSON, with a one-line error that names the file and the field.

Used by `MotionDuetPipeline.from_pretrained` (a pipeline folder) and `train.load_checkpoint` (a training
checkpoint: model.safetensors, optimizer.safetensors, state.json, config.json). A folder may be truncated by a
full disk, edited by hand or mixed up with another run's; every such case stops here, before any model runs:

    read_safetensors(path)                  -> {name: tensor}; a truncated or non-safetensors file is an error
    load_module(module, path)               every tensor present, none extra, shapes as the module's, finite
    config_sections(path, d, {"vae": ...})  saved config sections, checked by config.section_from_dict
    field(path, d, "step", int)             one typed JSON field (missing or wrong type is an error)
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from torch import Tensor, nn

from . import config as config_mod
from .io import load_json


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


def optional_keys(module: nn.Module) -> set[str]:
    """State names a file may lack: buffers a module declares in `OPTIONAL_BUFFERS` because weights written
    before they existed load with neutral values (the module's own load hook fills them)."""
    keys = set()
    for prefix, sub in module.named_modules():
        for name in getattr(sub, "OPTIONAL_BUFFERS", ()):
            keys.add(f"{prefix}.{name}" if prefix else name)
    return keys


def _shape_fits(shape: tuple, ref: tuple) -> bool:
    """Same shape; a 0 in the model's shape is a size that training sets (e.g. one row per camera)."""
    return len(shape) == len(ref) and all(r == 0 or a == r for a, r in zip(shape, ref))


def check_state(path: str | Path, state: dict[str, Tensor], expected: dict[str, Tensor], what: str = "",
                optional: set[str] = frozenset()) -> None:
    """`state` must hold exactly the tensors of `expected` (those in `optional` may be absent), with the same
    shapes, finite where floating."""
    missing = [k for k in expected if k not in state and k not in optional]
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
    check_state(path, state, module.state_dict(), what, optional_keys(module))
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
