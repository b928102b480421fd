"""The name of one result: a small typed key, written as a string in result files, tables and folder names.

    ResultKey.guidance("dropout", 0.05, 1.25).key      -> "guidance:dropout0.05:omega1.25"
    ResultKey.from_key("fusion:duet@seed1")            -> ResultKey(family="fusion", variant="duet", seed=1)
    ResultKey.from_key("fusion:duet@seed1").base       -> fusion:duet (the grid's own training seed)

String forms (one per result, `from_key(k).key == k`):
    <name>                          a named run's row: ours, ours_filtered_text_only, baseline, real, ...
    fusion:<name> | loss:<name> | encoder:<name>
    lambda_dash:<lam>               DASH weight (%g)
    guidance:<dropout|noise><p>:omega<omega>, guidance:cfg
    ...@seed<n>                     a training-seed replica (n >= 1) of any of these

`filename` is the key with ":" as "__" (result JSONs, curve CSVs).

A trained variant of a run (the studies' rows: the convergence study, the models it ships) is a RunKey, the same
grammar with the training beside it:

    <run>[<section.field=value>]...@<steps>
    RunKey.from_key("baseline@seed1[vae.finetune_steps=6000][vae.finetune_decay=1600]@12000")
        -> run "baseline@seed1" (a result key, or sweep:<dropout|noise>:<p>), overrides
           ("vae.finetune_steps=6000", "vae.finetune_decay=1600"), steps 12000;
           .label -> "baseline@seed1, 12,000 steps, two-cycle VAE (6,000-step restarts, the last 1,600 annealed)"

Overrides keep the order they were given in; exp.* overrides choose which runs exist and leave the run itself
unchanged, so RunKey.of leaves them out. Nothing here imports torch.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace

from ..config_checks import restart_spec

VARIANT_FAMILIES = ("fusion", "loss", "encoder")
PERTURBATIONS = ("dropout", "noise")
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_VARIANT = re.compile(r"^[a-z0-9_][a-z0-9_+]*$")
_NUM = r"([0-9]+(?:\.[0-9]+)?(?:e[+-]?[0-9]+)?)"
_GUIDE = re.compile(rf"^(dropout|noise){_NUM}:omega{_NUM}$")
_SEED = re.compile(r"^(.*)@seed([1-9][0-9]*)$")
_SWEEP = re.compile(rf"^sweep:(dropout|noise):{_NUM}$")
_OVERRIDE = re.compile(r"^[a-z][a-z0-9_]*\.[a-z][a-z0-9_]*=[^\[\]@]+$")
_RUN_KEY = re.compile(r"^(?P<run>[^\[]+?)(?P<overrides>(?:\[[^\[\]]+\])*)(?:@(?P<steps>[1-9][0-9]*))?$")
ORDINALS = {1: "one-cycle", 2: "two-cycle", 3: "three-cycle", 4: "four-cycle", 5: "five-cycle", 6: "six-cycle",
            7: "seven-cycle", 8: "eight-cycle"}


@dataclass(frozen=True)
class ResultKey:
    family: str                     # a run's own name (ours, baseline, real, ...), or fusion | loss | encoder |
    variant: str = ""               # lambda_dash | guidance; variant: the fusion / loss / encoder name, or
    value: float | None = None      # dropout | noise | cfg for guidance; value: lambda_DASH, or the guidance
    omega: float | None = None      # perturbation's rate / std p; omega: the guidance weight
    seed: int = 0                   # training-seed replica (0 = the grid's own run)

    def __post_init__(self):
        _build(self)                                   # a key that cannot be written is an error when made

    # ---- constructors ----------------------------------------------------------------------------------
    @classmethod
    def named(cls, name: str, seed: int = 0) -> "ResultKey":
        return cls(name, seed=seed)

    @classmethod
    def fusion(cls, name: str, seed: int = 0) -> "ResultKey":
        return cls("fusion", name, seed=seed)

    @classmethod
    def loss(cls, name: str) -> "ResultKey":
        return cls("loss", name)

    @classmethod
    def encoder(cls, name: str) -> "ResultKey":
        return cls("encoder", name)

    @classmethod
    def lambda_dash(cls, lam: float) -> "ResultKey":
        return cls("lambda_dash", value=float(lam))

    @classmethod
    def guidance(cls, kind: str, p: float, omega: float) -> "ResultKey":
        """Auto-guidance with a weak model made by `kind` (dropout | noise) at rate / std p, weight omega."""
        return cls("guidance", kind, float(p), float(omega))

    @classmethod
    def cfg(cls) -> "ResultKey":
        """Classifier-free guidance (the run's cfg_scale)."""
        return cls("guidance", "cfg")

    # ---- views -----------------------------------------------------------------------------------------
    @property
    def key(self) -> str:
        return _build(self)

    @property
    def filename(self) -> str:
        """The key as a file name stem (":" is not portable)."""
        return self.key.replace(":", "__")

    @property
    def base(self) -> "ResultKey":
        """The same result of the grid's own training seed."""
        return replace(self, seed=0)

    def with_seed(self, seed: int) -> "ResultKey":
        return replace(self, seed=seed)

    def __str__(self) -> str:
        return self.key

    @classmethod
    def from_key(cls, text: str) -> "ResultKey":
        """Parse a key string; ValueError (naming the string and the expected forms) when it is not one."""
        if not isinstance(text, str):
            raise ValueError(f"result key: expected a string, got {text!r}")
        rest, seed = text, 0
        if m := _SEED.match(text):
            rest, seed = m[1], int(m[2])
        family, sep, tail = rest.partition(":")
        try:
            if not sep:
                out = cls(family, seed=seed)
            elif family in VARIANT_FAMILIES:
                out = cls(family, tail, seed=seed)
            elif family == "lambda_dash":
                out = cls(family, value=float(tail), seed=seed)
            elif family == "guidance" and tail == "cfg":
                out = cls(family, "cfg", seed=seed)
            elif family == "guidance" and (g := _GUIDE.match(tail)):
                out = cls(family, g[1], float(g[2]), float(g[3]), seed)
            else:
                raise ValueError
        except (ValueError, TypeError):
            raise ValueError(f"result key {text!r}: expected <name>, fusion|loss|encoder:<name>, lambda_dash:<lam>, "
                             f"guidance:cfg or guidance:<dropout|noise><p>:omega<w>, optionally @seed<n>") from None
        if out.key != text:
            raise ValueError(f"result key {text!r}: not in canonical form; write {out.key!r}")
        return out

    @classmethod
    def parse(cls, text: str) -> "ResultKey | None":
        """from_key, or None for a string that is not a result key."""
        try:
            return cls.from_key(text)
        except ValueError:
            return None


def _build(k: ResultKey) -> str:
    def bad(what):
        raise ValueError(f"result key {k!r}: {what}")
    if not isinstance(k.seed, int) or k.seed < 0:
        bad("seed must be an int >= 0")
    if k.family in VARIANT_FAMILIES:
        if not _VARIANT.match(k.variant or "") or k.value is not None or k.omega is not None:
            bad(f"{k.family} needs a variant name (letters, digits, _ and +) and no value / omega")
        s = f"{k.family}:{k.variant}"
    elif k.family == "lambda_dash":
        if k.variant or k.value is None or not k.value >= 0 or k.omega is not None:
            bad("lambda_dash needs value = lambda >= 0")
        s = f"lambda_dash:{k.value:g}"
    elif k.family == "guidance":
        if k.variant == "cfg" and k.value is None and k.omega is None:
            s = "guidance:cfg"
        elif k.variant in PERTURBATIONS and k.value is not None and k.omega is not None \
                and k.value >= 0 and k.omega >= 0:
            s = f"guidance:{k.variant}{k.value:g}:omega{k.omega:g}"
        else:
            bad("guidance needs variant cfg, or dropout | noise with value p >= 0 and omega >= 0")
    else:
        if not _NAME.match(k.family or "") or k.variant or k.value is not None or k.omega is not None:
            bad("a named result is one lower-case name (letters, digits, _) with no variant / value / omega")
        s = k.family
    return s + (f"@seed{k.seed}" if k.seed else "")


@dataclass(frozen=True)
class RunKey:
    """One trained variant of a grid run: the run, the config overrides it trained under, its training length.

    run        the grid's run name: a result key's string (baseline, fusion:duet, ours@seed1) or a guidance sweep
               sweep:<dropout|noise>:<p> (the sweep reads the weights of the run it sweeps)
    overrides  section.field=value strings, in the order given (no exp.*: those pick runs, not change them)
    steps      denoiser.steps, the training length; None for the profile's own
    """
    run: str
    overrides: tuple[str, ...] = ()
    steps: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "overrides", tuple(self.overrides))
        if not isinstance(self.run, str) or not (ResultKey.parse(self.run) or _SWEEP.match(self.run)):
            raise ValueError(f"run key: {self.run!r} is not a run name (a result key or sweep:<dropout|noise>:<p>)")
        for o in self.overrides:
            if not isinstance(o, str) or not _OVERRIDE.match(o) or o.startswith("exp."):
                raise ValueError(f"run key {self.run!r}: override {o!r} is not section.field=value "
                                 "(no exp.*, no [ ] @ in the value)")
        if self.steps is not None and (not isinstance(self.steps, int) or self.steps < 1):
            raise ValueError(f"run key {self.run!r}: steps must be an int >= 1, got {self.steps!r}")

    @classmethod
    def of(cls, run: str, overrides=(), steps: int | None = None) -> "RunKey":
        """The key of `run` trained with config `overrides` (exp.* ones left out) for `steps` steps."""
        return cls(run, tuple(o for o in overrides if not o.startswith("exp.")), steps)

    # ---- views -----------------------------------------------------------------------------------------
    @property
    def tag(self) -> str:
        """The overrides as written in the key: [section.field=value]..."""
        return "".join(f"[{o}]" for o in self.overrides)

    @property
    def key(self) -> str:
        return self.run + self.tag + (f"@{self.steps}" if self.steps is not None else "")

    def __str__(self) -> str:
        return self.key

    @property
    def result(self) -> "ResultKey | None":
        """The run's name as a result key (None for a guidance sweep)."""
        return ResultKey.parse(self.run)

    @property
    def seed(self) -> int:
        """The training-seed replica (0: the grid's own seed)."""
        r = self.result
        return r.seed if r else 0

    @property
    def base_run(self) -> str:
        """The run's name without its seed replica."""
        r = self.result
        return r.base.key if r else self.run

    @property
    def settings(self) -> dict[str, str]:
        """The overrides as {section.field: value}."""
        return dict(o.split("=", 1) for o in self.overrides)

    @property
    def vae(self) -> str:
        """The VAE the run decodes with, in words: the profile's, or the n-cycle VAE of the warm restarts named by
        vae.finetune_steps / vae.finetune_cycles (the shipped weights/lite/vae-<n>-cycle folders), with any other
        vae.* setting."""
        s = {k.removeprefix("vae."): v for k, v in self.settings.items() if k.startswith("vae.")}
        length, decay = int(s.pop("finetune_steps", "0")), int(s.pop("finetune_decay", "0"))
        restarts = int(s.pop("finetune_cycles", "1")) if length > 0 else 0
        what = ([f"{length:,}-step restarts" + (f", the last {decay:,} annealed" if decay else "")] if restarts else [])
        for entry in filter(None, s.pop("restarts", "").split(",")):        # vae.restarts: one cycle each
            r = restart_spec(entry)
            feet = f", foot contact weighted {r.contact:g}" if r.contact is not None else ""
            if r.action:
                what.append(f"then {r.steps:,} steps on the lone {r.action.replace('_', ' ')} clips, {r.batch} a batch"
                            + feet)
            else:
                what.append(f"then {r.steps:,} steps" + (f", the last {r.decay:,} annealed" if r.decay else "")
                            + (f", locomotion drawn {r.gait:g}x" if r.gait != 1 else "") + feet)
            restarts += 1
        what += [f"vae.{k}={v}" for k, v in s.items()]
        name = f"{ORDINALS.get(1 + restarts, f'{1 + restarts}-cycle')} VAE" if restarts else "the profile's VAE"
        return name + (f" ({'; '.join(what)})" if what else "")

    @property
    def label(self) -> str:
        """The key in words, for tables and model cards: run, length, VAE, any other setting."""
        parts = [self.run]
        if self.steps is not None:
            parts.append(f"{self.steps:,} steps")
        if any(o.startswith("vae.") for o in self.overrides):
            parts.append(self.vae)
        parts += [o for o in self.overrides if not o.startswith("vae.")]
        return ", ".join(parts)

    @classmethod
    def from_key(cls, text: str) -> "RunKey":
        """Parse <run>[<section.field=value>]...@<steps>; ValueError naming the string when it is not one."""
        m = _RUN_KEY.match(text) if isinstance(text, str) else None
        if m is None:
            raise ValueError(f"run key {text!r}: expected <run>[<section.field=value>]...@<steps>")
        overrides = tuple(re.findall(r"\[([^\[\]]+)\]", m["overrides"]))
        try:
            out = cls(m["run"], overrides, int(m["steps"]) if m["steps"] else None)
        except ValueError as e:
            raise ValueError(f"run key {text!r}: {e}") from None
        if out.key != text:
            raise ValueError(f"run key {text!r}: not in canonical form; write {out.key!r}")
        return out

    @classmethod
    def parse(cls, text: str) -> "RunKey | None":
        try:
            return cls.from_key(text)
        except ValueError:
            return None


# ---- rows stored by a study of trained runs ({"run", "overrides", "steps", "rows": {result key: metrics}}) ----
def row_key(v: dict) -> RunKey:
    """The RunKey of a stored row (its run, overrides and steps)."""
    return RunKey.of(v["run"], v["overrides"], v["steps"])


def seed_rows(data: dict, run: str, tag: str, steps: int, row: str | None = None) -> dict[int, dict]:
    """{training seed: metrics} of `run` and its replicas <run>@seed<k> at `tag` and `steps`; `row`: a result row
    name without the seed (default: the stage's main_row)."""
    out = {}
    for v in data["rows"].values():
        k = row_key(v)
        if k.base_run != run or k.tag != tag or k.steps != steps:
            continue
        name = main_row(v) if row is None else ResultKey.from_key(row).with_seed(k.seed).key
        out[k.seed] = v["rows"][name]
    return dict(sorted(out.items()))


def main_row(v: dict) -> str:
    """A stage's auto-guided result: <run>_auto for a text-only run (its plain row samples with CFG), else the run's
    own row (a video run samples with auto-guidance, with video). A seed replica <run>@seed<k> has the same rows,
    each with @seed<k>."""
    r = RunKey.of(v["run"]).result
    if r is None or r.base.key != r.family:       # a sweep, or a fusion / loss / guidance ... key: no _auto row
        return v["run"]
    auto = ResultKey.named(f"{r.family}_auto", r.seed).key
    return auto if auto in v["rows"] else v["run"]
