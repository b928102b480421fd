"""Validation of the config sections (config.py holds the profiles as data; this module the rules).

    check_section("vae", obj)     one section: types are config.py's, here ranges, choices and the rules between
                                  its fields (heads dividing d_model, an odd skip transformer, a split with a
                                  non-empty val and test set, ...)
    check(cfg)                    every section, then the rules between sections

A problem is one ValueError line naming each bad field (`section.field=value: expected ...`), raised before any
work starts. The name lists (FUSION_NAMES, VIEW_NAMES, CLEAN_SOURCES) are the sources of truth for the registries
that use them (models/fusion.py builds FUSIONS in this order and checks it covers these names). No torch, no
numpy: config.py imports this at start-up.
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

FUSION_NAMES = ("none", "concat", "concat+cross_attn", "concat+fft", "concat+dmm", "concat+self_attn",
                "concat+self_attn+dmm", "hadamard", "hadamard+fft", "hadamard+fft+dmm", "add", "add+fft",
                "add+dmm", "add+dmm+fft", "add+dmm+fft+identity", "duet")   # models.fusion.FUSIONS' keys, in order
VIEW_NAMES = ("east", "south", "west", "north")                          # = render.cameras.VIEW_DIRECTIONS
PATTERN_NAMES = ("solid", "stripes", "checks")                           # = render.appearance.PATTERNS
FLOOR_NAMES = ("plain", "checks")                                        # = render.appearance.FLOORS
BACKGROUND_NAMES = ("plain", "gradient", "textured")                     # = render.appearance.BACKGROUNDS
CLEAN_SOURCES = ("projected", "skinned", "mediapipe")
CHOICES = {
    "render.backend": ("egl", "osmesa", "xvfb"),
    "render.appearance": ("fixed", "varied"),                           # = render.appearance.APPEARANCES
    "video.augment": ("none", "scale", "colour", "scale+colour"),       # = encoders.augment.AUGMENTS
    "video.frames": ("rgb", "delta"),                                    # = encoders.video.FRAMES
    "denoiser.video_input": ("tokens", "centred"),                       # models/denoiser.py encode_condition
    "clean.backface_rule": ("literal", "corrected", "camera"),
    "clean.head_rule": ("literal", "ears"),
    "clean.landmarks": CLEAN_SOURCES,
    "text.name": ("minilm", "clip", "hash"),
    "denoiser.fusion": FUSION_NAMES,
    "denoiser.dmm_reading": ("closer", "literal"),
    "denoiser.dash_loss": ("dash", "token", "infonce", "none"),
    "denoiser.dash_reading": ("paper", "centred", "view_centred", "whitened"),
    "denoiser.schedule": ("constant", "cosine"),
    "vae.kl_reduction": ("mean", "sum"),
    "vae.precision": ("fp32", "bf16"),
    "vae.decoder_arch": ("cross_attention", "all_encoder", "film"),
    "guidance.perturb_at": ("H", "tokens"),
    "diffusion.beta_schedule": ("scaled_linear", "linear"),
    "diffusion.prediction": ("epsilon", "sample"),
    "guidance.mode": ("auto", "cfg", "none"),
    "guidance.perturb": ("dropout", "noise"),
    "exp.baseline_guidance": ("cfg", "auto", "none"),
}
MAX_LR = 1.0          # a learning rate above this diverges for every model here (AdamW)


class _Checker:
    def __init__(self, section: str, obj):
        self.section, self.obj, self.problems = section, obj, []

    def val(self, name):
        return getattr(self.obj, name)

    def fail(self, name, expected):
        v = self.val(name)
        shown = ",".join(map(str, v)) if isinstance(v, tuple) else v
        self.problems.append(f"{self.section}.{name}={shown!s}: expected {expected}")

    def range(self, name, lo=None, hi=None, lo_open=False, hi_open=False):
        v = self.val(name)
        ok = True
        if lo is not None:
            ok &= v > lo if lo_open else v >= lo
        if hi is not None:
            ok &= v < hi if hi_open else v <= hi
        if not ok:
            lo_s = "" if lo is None else (f"> {lo}" if lo_open else f">= {lo}")
            hi_s = "" if hi is None else (f"< {hi}" if hi_open else f"<= {hi}")
            self.fail(name, " and ".join(x for x in (lo_s, hi_s) if x))

    def ints(self, *names, lo=1):
        for n in names:
            self.range(n, lo)

    def lr(self, name):
        self.range(name, 0, MAX_LR, lo_open=True)

    def prob(self, *names, hi_open=False):
        for n in names:
            self.range(n, 0, 1, hi_open=hi_open)

    def choice(self, name):
        allowed = CHOICES[f"{self.section}.{name}"]
        if self.val(name) not in allowed:
            self.fail(name, "one of " + " | ".join(allowed))

    def subset(self, name, allowed, nonempty=True):
        v = self.val(name)
        if (nonempty and not v) or any(x not in allowed for x in v) or len(set(v)) != len(v):
            self.fail(name, f"{'a non-empty' if nonempty else 'a'} list of distinct names from "
                            f"{','.join(allowed)}")

    def divides(self, small, big):
        if self.val(small) >= 1 and self.val(big) % self.val(small):
            self.problems.append(f"{self.section}.{small}={self.val(small)}: must divide "
                                 f"{self.section}.{big}={self.val(big)}")

    def odd(self, name):
        if self.val(name) % 2 == 0:
            self.fail(name, "an odd number (skip transformer: k in, 1 middle, k out)")


def split_sizes(n_base: int, split) -> tuple[int, int, int]:
    """(train, val, test) base motions of a build (synth.build.split_ids' rounding: val and test get at least one
    when n_base >= 3 and their share is positive)."""
    total = sum(split)
    share = [x / total for x in split]
    n_val, n_test = int(round(share[1] * n_base)), int(round(share[2] * n_base))
    if n_base >= 3:
        n_val, n_test = max(n_val, 1 if share[1] > 0 else 0), max(n_test, 1 if share[2] > 0 else 0)
    n_val = min(n_val, n_base)
    n_test = min(n_test, n_base - n_val)
    return n_base - n_val - n_test, n_val, n_test


def _check_data(c):
    c.ints("n_base", "fps", "min_frames", "captions_per_motion", "unit_length", "workers")
    c.range("seed", 0)
    c.range("max_frames", max(1, c.val("min_frames")))
    c.prob("compose_prob", "anomaly_rate")
    c.range("feet_thre", 0, lo_open=True)
    shares_ok = True
    for name in ("anomaly_mix", "split"):
        v = c.val(name)
        if any(not (x >= 0) for x in v) or not sum(v) > 0:
            c.fail(name, "non-negative shares with a positive sum")
            shares_ok = shares_ok and name != "split"
    if shares_ok:
        sizes = split_sizes(max(0, c.val("n_base")), c.val("split")) if not c.val("root") else None
        if not all(x > 0 for x in c.val("split")) or (sizes is not None and not all(sizes)):
            shown = "" if sizes is None else (f" (with data.n_base={c.val('n_base')}: "
                                              f"{sizes[0]} / {sizes[1]} / {sizes[2]})")
            c.fail("split", f"positive train / val / test shares that leave each set non-empty{shown}")


def _check_render(c):
    c.ints("n_frames", "workers")
    c.range("resolution", 8)
    c.subset("views", VIEW_NAMES)
    c.range("camera_distance", 0, lo_open=True)
    c.range("fov_deg", 0, 180, lo_open=True, hi_open=True)
    c.range("sole", 0)
    c.choice("backend")
    c.choice("appearance")
    c.range("appearance_seed", 0)
    bounds = {"hue_gap": (0, 1), "saturation": (0, 1), "value": (0, 1), "skin_tone": (0, 1), "ambient": (0, 0.9),
              "pattern_period": (0.01, 1), "light_elevation_deg": (0, 90), "light_intensity": (0, 5),
              "camera_distance_range": (0.5, 20), "camera_elevation_deg": (-60, 60), "camera_aim_range": (0, 2.5)}
    for name, (lo, hi) in bounds.items():
        v = c.val(name)
        if len(v) != 2 or not lo <= v[0] <= v[1] <= hi:
            c.fail(name, f"two numbers {lo} <= lo <= hi <= {hi}")
    g0, g1 = c.val("hue_gap")
    if g1 - g0 >= 1:
        c.fail("hue_gap", "a gap shorter than the whole colour circle")
    c.subset("patterns", PATTERN_NAMES)
    c.subset("floors", FLOOR_NAMES)
    c.subset("backgrounds", BACKGROUND_NAMES)


def _check_clean(c):
    c.ints("n_sample_frames", "mediapipe_clips")
    c.range("mediapipe_resolution", 32)
    c.range("theta_backface_deg", 0, 180)
    c.range("theta_head_deg", 0, 180)
    lo, hi = c.val("foot_knee_range_deg")
    if not 0 <= lo < hi <= 180:
        c.fail("foot_knee_range_deg", "two angles 0 <= lo < hi <= 180")
    c.prob("rho")
    for n in ("backface_rule", "head_rule", "landmarks"):
        c.choice(n)
    c.subset("sources", CLEAN_SOURCES)
    c.subset("mediapipe_views", VIEW_NAMES)


def _check_video(c):
    c.ints("image_size", "patch_size", "num_frames", "tubelet_size", "hidden_size", "num_layers", "num_heads",
           "decoder_hidden_size", "decoder_num_layers", "decoder_num_heads", "student_hidden_size",
           "student_num_layers", "student_num_heads", "batch_size")
    c.ints("pretrain_steps", "finetune_steps", "distill_steps", "student_finetune_steps", lo=0)
    c.ints("seed", lo=0)
    c.range("mlp_ratio", 0, lo_open=True)
    c.prob("mask_ratio", hi_open=True)
    c.lr("lr")
    c.lr("finetune_lr")
    c.divides("patch_size", "image_size")
    c.divides("tubelet_size", "num_frames")
    c.divides("num_heads", "hidden_size")
    c.divides("decoder_num_heads", "decoder_hidden_size")
    c.divides("student_num_heads", "student_hidden_size")
    c.choice("augment")
    c.choice("frames")


def _check_text(c):
    c.choice("name")
    c.ints("max_tokens")


class Restart(NamedTuple):
    """One vae.restarts entry: its steps, annealed tail and locomotion draw weight; for a lone-clip restart the
    generator action whose single-action clips it fits, and their batch ("" and 0 for a restart on the whole data);
    the weight of the foot-contact term in that cycle's loss (None when the entry leaves it out: vae.contact_weight)."""
    steps: int
    decay: int
    gait: float
    action: str = ""
    batch: int = 0
    contact: float | None = None


def restart_spec(text: str) -> Restart:
    """One vae.restarts entry, read (Restart); ValueError naming the entry when it is not one.

    "STEPS/DECAY", "STEPS/DECAY/GAIT_WEIGHT" or "STEPS/DECAY/GAIT_WEIGHT/CONTACT_WEIGHT": a warm restart on the whole
    training data (gait weight 1 when left out). "ACTION:STEPS/BATCH" or
    "ACTION:STEPS/BATCH/CONTACT_WEIGHT", e.g. "walk:400/16": a warm restart on the training split's whole
    single-action clips of that generator action only, BATCH of them a step, at a constant rate (a curriculum
    step: the walks first, then everything again; docs/studies.md, "vae, walks first"); ACTION may join several
    with "+" (walk+punch+stretch:400/16: the lone clips of any of them). CONTACT_WEIGHT weights the
    foot-contact term (models/vae.py contact_loss) in that cycle's loss; left out, vae.contact_weight does."""
    text = str(text)
    if ":" in text:
        action, _, rest = text.partition(":")
        parts = rest.split("/")
        try:
            if len(parts) not in (2, 3) or not all(a.replace("_", "").isalpha() for a in action.split("+")):
                raise ValueError
            steps, batch = int(parts[0]), int(parts[1])
            contact = float(parts[2]) if len(parts) == 3 else None
        except ValueError:
            raise ValueError(f"vae.restarts entry {text!r}: expected ACTION:STEPS/BATCH[/CONTACT_WEIGHT], "
                             f"e.g. walk:400/16") from None
        if steps < 1 or batch < 1 or not 0 <= (contact or 0.0) < 1000:
            raise ValueError(f"vae.restarts entry {text!r}: expected ACTION:STEPS/BATCH[/CONTACT_WEIGHT] with "
                             f"STEPS >= 1, BATCH >= 1 and 0 <= CONTACT_WEIGHT < 1000")
        return Restart(steps, 0, 1.0, action, batch, contact)
    parts = text.split("/")
    try:
        if len(parts) not in (2, 3, 4):
            raise ValueError
        steps, decay = int(parts[0]), int(parts[1])
        gait = float(parts[2]) if len(parts) >= 3 else 1.0
        contact = float(parts[3]) if len(parts) == 4 else None
    except ValueError:
        raise ValueError(f"vae.restarts entry {text!r}: expected STEPS/DECAY[/GAIT_WEIGHT[/CONTACT_WEIGHT]], "
                         f"e.g. 3000/1000/4, or ACTION:STEPS/BATCH[/CONTACT_WEIGHT], e.g. walk:400/16") from None
    if steps < 1 or not 0 <= decay <= steps or not (gait > 0 and gait < 1000) or not 0 <= (contact or 0.0) < 1000:
        raise ValueError(f"vae.restarts entry {text!r}: expected STEPS >= 1, 0 <= DECAY <= STEPS, "
                         f"0 < GAIT_WEIGHT < 1000 and 0 <= CONTACT_WEIGHT < 1000")
    return Restart(steps, decay, gait, contact=contact)


def _check_vae(c):
    c.ints("n_layers", "d_model", "n_heads", "ff_dim", "latent_tokens", "latent_dim", "batch_size")
    c.ints("steps", lo=0)
    c.range("decay_steps", 0, c.val("steps"))
    c.ints("finetune_steps", lo=0)
    c.range("finetune_decay", 0, c.val("finetune_steps"))
    c.ints("finetune_cycles")
    c.range("finetune_balance", 0, 2)
    if c.val("finetune_balance") and not c.val("finetune_steps"):
        c.fail("finetune_balance", "0 when vae.finetune_steps is 0 (it weights the draws of a warm restart)")
    c.odd("n_layers")
    c.divides("n_heads", "d_model")
    c.prob("dropout", hi_open=True)
    c.range("kl_weight", 0)
    c.range("joint_weight", 0)
    c.range("contact_weight", 0)
    c.range("posterior_noise", 0, 1)
    c.range("gait_weight", 0, 1000, lo_open=True)
    for entry in c.val("restarts"):
        try:
            restart_spec(entry)
        except ValueError as e:
            c.fail("restarts", str(e).split(": expected ", 1)[1] + f" (entry {entry!r})")
    c.choice("kl_reduction")
    c.choice("precision")
    c.choice("decoder_arch")
    c.lr("lr")


def _check_denoiser(c):
    c.ints("n_layers", "d_model", "n_heads", "ff_dim", "text_dim", "video_dim", "video_tokens", "cond_tokens",
           "batch_size")
    c.ints("steps", lo=0)
    c.odd("n_layers")
    c.divides("n_heads", "d_model")
    c.prob("dropout", hi_open=True)
    c.prob("cond_drop", "video_drop")
    for n in ("fusion", "dmm_reading", "dash_loss", "dash_reading", "schedule", "video_input"):
        c.choice(n)
    c.range("warmup", 0, max(0, c.val("steps")))
    c.range("ema", 0, 1, hi_open=True)
    c.range("dash_layer", 1, max(1, c.val("n_layers")))
    c.range("dash_weight", 0)
    c.range("m_cos", 0)
    c.range("m_pair", 0)
    c.lr("lr")


def _check_diffusion(c):
    c.ints("train_steps")
    c.range("sample_steps", 1, max(1, c.val("train_steps")))
    c.range("beta_start", 0, 1, lo_open=True, hi_open=True)
    c.range("beta_end", max(0, c.val("beta_start")), 1, lo_open=True, hi_open=True)
    c.range("eta", 0)
    c.choice("beta_schedule")
    c.choice("prediction")


def _check_guidance(c):
    c.choice("mode")
    c.choice("perturb")
    c.choice("perturb_at")
    c.range("omega", 0)
    c.range("cfg_scale", 0)
    c.range("p", 0, 1)


def _check_eval(c):
    c.ints("word_dim", "pos_dim", "dim_pose", "text_hidden", "motion_hidden", "movement_hidden",
           "movement_latent", "embed_dim", "unit_length", "max_text_len", "batch_size", "replications",
           "diversity_pairs", "mm_texts", "mm_repeats", "mm_pairs")
    c.ints("movement_steps", "steps", lo=0)
    c.range("r_precision_batch", 2)
    c.range("seed", 0)
    c.range("margin", 0)
    c.range("lambda_sparsity", 0)
    c.range("lambda_smooth", 0)
    c.range("grad_clip", 0, lo_open=True)
    c.lr("movement_lr")
    c.lr("lr")
    if c.val("mm_pairs") >= c.val("mm_repeats"):
        c.problems.append(f"eval.mm_pairs={c.val('mm_pairs')}: must be < eval.mm_repeats={c.val('mm_repeats')}")


def _check_exp(c):
    c.ints("workers", "sample_steps")
    c.range("test_items", 0)
    if any(not (x >= 0) for x in c.val("lambdas")):
        c.fail("lambdas", "non-negative numbers")
    if any(not (x >= 0) for x in c.val("omegas")) or len(set(c.val("omegas"))) != len(c.val("omegas")):
        c.fail("omegas", "distinct non-negative numbers")
    if any(not s >= 1 for s in c.val("seeds")) or len(set(c.val("seeds"))) != len(c.val("seeds")):
        c.fail("seeds", "distinct training seeds >= 1 (0 is the grid's own seed)")
    if not c.val("seed_runs") or any(not isinstance(x, str) or not x for x in c.val("seed_runs")):
        c.fail("seed_runs", "run names of the grid, 'claims' or 'all' (checked against the grid when it is built)")
    for item in c.val("sweep"):
        kind, sep, p = item.partition(":")
        try:
            ok = sep and kind in CHOICES["guidance.perturb"] and 0 <= float(p) <= 1
        except ValueError:
            ok = False
        if not ok:
            c.fail("sweep", "items kind:p with kind dropout | noise and 0 <= p <= 1, e.g. dropout:0.05")
            break
    c.choice("baseline_guidance")


_CHECKS = {"data": _check_data, "render": _check_render, "clean": _check_clean, "video": _check_video,
           "text": _check_text, "vae": _check_vae, "denoiser": _check_denoiser, "diffusion": _check_diffusion,
           "guidance": _check_guidance, "eval": _check_eval, "exp": _check_exp}


def check_section(name: str, obj) -> None:
    """Raise ValueError (one line, every problem, each naming its field) when a section's values are out of range,
    not one of the allowed choices, or break a rule between its fields (heads dividing d_model, ...)."""
    c = _Checker(name, obj)
    _CHECKS[name](c)
    if c.problems:
        raise ValueError("; ".join(c.problems))


def check(cfg):
    """Every section of a config.Config (check_section) and the rules between sections; returns cfg."""
    problems = []
    for name in (f.name for f in dataclasses.fields(cfg) if f.name != "profile"):
        try:
            check_section(name, getattr(cfg, name))
        except ValueError as e:
            problems.append(str(e))
    if cfg.eval.unit_length >= 1 and cfg.data.unit_length % cfg.eval.unit_length:
        problems.append(f"eval.unit_length={cfg.eval.unit_length}: must divide data.unit_length="
                        f"{cfg.data.unit_length} (the loader cuts lengths to multiples of it; the evaluator's "
                        f"convolutions shrink time by eval.unit_length)")
    if problems:
        raise ValueError("; ".join(problems))
    return cfg


