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

`filename` is the key with ":" as "__" (result JSONs, curve CSVs). Nothing here imports torch.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace

VARIANT_FAMILIES = ("fusion", "loss", "encoder")
PERTURBATIONS = ("dropout", "noise")
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_VARIANT = re.compile(r"^[a-z0-9_][a-z0-9_+]*$")
_NUM = r"([0-9]+(?:\.[0-9]+)?(?:e[+-]?[0-9]+)?)"
_GUIDE = re.compile(rf"^(dropout|noise){_NUM}:omega{_NUM}$")
_SEED = re.compile(r"^(.*)@seed([1-9][0-9]*)$")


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
