"""`motionduet-lite generate`: motions from a saved pipeline folder, written in the format the --out name asks for.

    motionduet-lite generate --weights weights/lite/ours_filtered --text "a person walks forward" --length 120 \
        --out walk.bvh

| --out ends in | what is written |
|---|---|
| `.npy` | the 263 features (T, 263), de-normalised, HumanML3D `new_joint_vecs` layout (float32) |
| `.bvh` | the 22 joints as a BVH skeleton + rotations (bvh.py; Blender, MotionBuilder) |
| `.gif`, `.mp4` | an animation, plus `<out>.npz` holding the motion itself: the stick figure (viz.py), or with `--body skinned` the skinned body beside it (render/preview.py; headless OpenGL) |
| `.html` | one self-contained page that plays the motion in any browser (player.py: no network, no external file) |
| `.npz` | every clip in one file: features (B, T, 263), joints (B, T, 22, 3), lengths (B,), texts (B,) |

Every file gets a JSON sidecar `<out>.json`: texts, lengths, seed, guidance, DDIM steps, the saved config, the
weights folder and its SHA-256 (pipeline.weights_hash), and the other files of the batch.

Several texts (repeat --text): a `.npz` holds them all; any other format writes one file per text, numbered
from 0 before the extension (`walk.bvh` -> `walk-0.bvh`, `walk-1.bvh`, ...). One text writes exactly --out.

Everything that can be checked is checked before the DDIM run: the extension, that every output path can be
written, the weights folder, the lengths (whole numbers, 1 .. the trained maximum unless --allow-long), omega
>= 0, the DDIM steps, the seed (64 bits), the video file (finite features) and the memory decoding needs (the
VAE attends over every frame: --length 100000 would need hundreds of GB). Files are written atomically; if one write fails, the files this run
already wrote are removed, and the error names the path you gave. `motionduet-lite show FILE` reads them all.
"""
from __future__ import annotations

import argparse
import io as _io
import os
from pathlib import Path

import numpy as np
import torch

from . import bvh, player, viz
from . import io as mio
from .motion_files import FORMATS, check_writable, companions, output_paths

OUT_FORMATS = FORMATS + (".html",)      # what --out may name: the motion files `show` reads, and the player page
from .pipeline import MotionDuetPipeline, weights_hash


# ---- writers: one motion (or the whole batch for .npz) ------------------------------------------------------
def _npz_bytes(**arrays) -> bytes:
    buf = _io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def write_outputs(paths: list[Path], out, texts: list[str], meta: dict, max_frames: int = 120,
                  body: str = "stick") -> list[Path]:
    """Write what `paths` ask for from a pipeline output; each file, then its companions, then its sidecar.
    body: what a .gif / .mp4 draws, "stick" or "skinned" (the skinned body beside the stick figure).
    Returns every file written. On any failure the files written so far are removed and a ValueError names the
    user's path (never a temporary name)."""
    feats = out.features.detach().cpu().float().numpy()                  # (B, T, 263)
    joints = out.joints.detach().cpu().float().numpy()                   # (B, T, 22, 3)
    lengths = [int(n) for n in out.lengths.cpu()]
    all_files = [str(p) for p in paths]
    written: list[Path] = []
    target = paths[0]

    def put(path: Path, write) -> None:
        nonlocal target
        target = path
        write(path)
        written.append(path)

    try:
        for k, path in enumerate(paths):
            kind = path.suffix.lower()
            if kind == ".npz":
                put(path, lambda p: mio.atomic_write_bytes(p, _npz_bytes(
                    features=feats, joints=joints, lengths=np.asarray(lengths, np.int64),
                    texts=np.asarray(texts, dtype=np.str_))))
                side = dict(meta, texts=texts, lengths=lengths)
            else:
                n = lengths[k]
                f_k, j_k = feats[k, :n], joints[k, :n]
                side = dict(meta, texts=[texts[k]], lengths=[n], index=k)
                if kind == ".npy":
                    put(path, lambda p: mio.save_npy(p, f_k.astype(np.float32)))
                elif kind == ".bvh":
                    put(path, lambda p: bvh.write_bvh(p, j_k))
                elif kind == ".html":
                    put(path, lambda p: player.write_html(j_k, p, texts[k], fps=viz.FPS))
                else:                                                        # .gif / .mp4 + the motion itself
                    draw = viz.body_animation if body == "skinned" else viz.animate
                    put(path, lambda p: viz.save(draw(j_k, texts[k], max_frames=max_frames), p))
                    side["body"] = body
                    put(Path(f"{path}.npz"), lambda p: mio.atomic_write_bytes(p, _npz_bytes(
                        features=f_k[None], joints=j_k[None], lengths=np.asarray([n], np.int64),
                        texts=np.asarray([texts[k]], dtype=np.str_))))
                    side["motion"] = f"{path.name}.npz"
            side.update(format=FORMAT_NOTES[kind], files=all_files)
            put(Path(f"{path}.json"), lambda p: mio.save_json(p, side))
    except (OSError, ValueError) as e:
        for p in written:
            p.unlink(missing_ok=True)
        reason = e.strerror if isinstance(e, OSError) and e.strerror else " ".join(str(e).split())
        raise ValueError(f"--out {target}: could not write ({reason}); nothing was kept") from None
    return written


FORMAT_NOTES = {
    ".npy": "263 HumanML3D features (T, 263), de-normalised, float32 (new_joint_vecs layout)",
    ".bvh": "BVH of the 22 HumanML3D joints, metres, Y up, 20 fps (motionduet_lite.bvh)",
    ".gif": "animation (stick figure, or the skinned body beside it: 'body'); the motion is in the .npz named by 'motion'",
    ".mp4": "animation (stick figure, or the skinned body beside it: 'body'); the motion is in the .npz named by 'motion'",
    ".html": "a self-contained page that plays the motion in a browser (joints embedded as JSON, millimetres)",
    ".npz": "features (B, T, 263) de-normalised, joints (B, T, 22, 3), lengths (B,), texts (B,); zero past each length",
}


# ---- checks before sampling ---------------------------------------------------------------------------------
SEED_RANGE = (-2 ** 63, 2 ** 64 - 1)        # what torch.Generator.manual_seed takes (a negative one wraps)


def check_seed(seed, flag: str = "--seed") -> None:
    """A seed torch can use (a whole number within 64 bits), else a one-line ValueError naming `flag`."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not SEED_RANGE[0] <= seed <= SEED_RANGE[1]:
        raise ValueError(f"{flag} {seed}: expected a whole number that fits in 64 bits (0 .. {SEED_RANGE[1]})")


def load_video(path) -> np.ndarray:
    """The --video features: a numeric .npy array of finite values, each error naming the file."""
    v = mio.load_npy(path)
    if v.dtype.kind not in "fiu":
        raise ValueError(f"--video {path}: dtype {v.dtype}; expected float video features")
    if not np.isfinite(v).all():
        bad = np.argwhere(~np.isfinite(v))
        raise ValueError(f"--video {path}: NaN or infinite value at index {bad[0].tolist()} ({len(bad)} such); "
                         "expected finite video features")
    return v


def decode_memory_bytes(pipe, batch: int, length: int) -> int:
    """About the peak memory of decoding `batch` motions of `length` frames: the VAE decoder attends over
    every frame, so one layer holds the (B, heads, T, T) scores and their softmax; plus the skip activations,
    the feed-forward and the features. (The denoiser works on the few latent tokens: no T.)"""
    c = pipe.vae.cfg
    T = int(length) + int(c.latent_tokens)
    item = torch.empty((), dtype=pipe.dtype).element_size()
    attention = 2 * batch * c.n_heads * T * T
    activations = batch * T * (2 * c.n_layers * c.d_model + c.ff_dim + 263 + 22 * 3)
    return int((attention + activations) * item)


def available_memory(device: torch.device) -> int | None:
    """Bytes free on `device` for a new allocation: MemAvailable for the CPU, the free memory of a CUDA device;
    None where it cannot be told."""
    if device.type == "cuda":
        try:
            return int(torch.cuda.mem_get_info(device)[0])
        except (RuntimeError, AssertionError):
            return None
    if device.type != "cpu":
        return None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _gb(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"


def check_memory(pipe, lengths: list[int], device: torch.device, available: int | None = None) -> None:
    """Refuse, before sampling, a batch whose decoding would need more memory than the device has."""
    need = decode_memory_bytes(pipe, len(lengths), max(lengths))
    have = available_memory(device) if available is None else available
    if have is not None and need > have:
        raise ValueError(f"--length {max(lengths)}: decoding {len(lengths)} motion(s) of {max(lengths)} frames needs "
                         f"about {_gb(need)} of memory, {_gb(have)} available on {device}; use a shorter --length "
                         "(or fewer --text)")


# ---- CLI -------------------------------------------------------------------------------------------------
def add_arguments(parser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parts = __doc__.split("\n\n")
    parser.description = "Generate motions from a saved pipeline folder, in the format --out names."
    parser.epilog = "\n\n".join(parts[2:5])                # the formats table, the sidecar, several texts
    parser.add_argument("--weights", required=True, help="a folder written by MotionDuetPipeline.save_pretrained")
    parser.add_argument("--text", action="append", required=True, help="a caption (repeat for a batch)")
    parser.add_argument("--length", type=int, nargs="+", default=[120], help="frames, one or one per text")
    parser.add_argument("--video", default="", help=".npy video features (B, Tv, Dv) or (B, V, Tv, Dv) (first view)")
    parser.add_argument("--mode", choices=["none", "cfg", "auto"], default=None, help="default: the saved config")
    parser.add_argument("--omega", type=float, default=None, help="guidance weight >= 0 (default: the saved config)")
    parser.add_argument("--steps", type=int, default=None, help="DDIM steps (default: the saved config)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument("--allow-long", action="store_true",
                        help="allow lengths above the trained maximum (196 frames for HumanML3D-trained weights)")
    parser.add_argument("--out", required=True, help="output file: " + ", ".join(OUT_FORMATS) + " (see below)")
    parser.add_argument("--body", choices=viz.BODIES, default="stick",
                        help=".gif/.mp4: the stick figure (default: fast, no OpenGL) or the skinned body beside it "
                             "(the render stage's body and headless renderer)")


def run(args) -> int:
    out = Path(args.out)
    if out.suffix.lower() not in OUT_FORMATS:
        raise ValueError(f"--out {out}: unknown extension {out.suffix or '(none)'!r}; expected one of "
                         f"{', '.join(OUT_FORMATS)}")
    viz.check_body(args.body, out)
    texts = list(args.text)
    paths = output_paths(out, len(texts))
    for p in paths:
        for q in [p] + companions(p):
            check_writable(q)
    check_seed(args.seed, "--seed")
    v = load_video(args.video) if args.video else None
    pipe = MotionDuetPipeline.from_pretrained(args.weights)
    if len(args.length) not in (1, len(texts)):
        raise ValueError(f"--length: expected one value or one per --text ({len(texts)}), got {len(args.length)}")
    lengths = args.length * len(texts) if len(args.length) == 1 else list(args.length)
    bad = [n for n in lengths if n < 1]
    if bad:
        raise ValueError(f"--length: expected frames >= 1, got {bad[0]}")
    long = [n for n in lengths if n > pipe.max_frames]
    if long and not args.allow_long:
        raise ValueError(f"--length {long[0]}: above the trained maximum of {pipe.max_frames} frames "
                         f"({pipe.max_frames / 20:.1f} s); pass --allow-long to sample anyway")
    if args.omega is not None and not args.omega >= 0:
        raise ValueError(f"--omega: expected a weight >= 0 (0 = no guidance), got {args.omega}")
    _, mode, omega = pipe.resolve_guidance(None, args.mode, args.omega)
    steps = args.steps if args.steps is not None else pipe.diffusion_cfg.sample_steps
    if not 1 <= steps <= pipe.diffusion_cfg.train_steps:
        raise ValueError(f"--steps: expected 1..{pipe.diffusion_cfg.train_steps} DDIM steps, got {steps}")
    video = None
    if v is not None:
        v = v[:, 0] if v.ndim == 4 else v
        c = pipe.denoiser.cfg
        if v.shape != (len(texts), c.video_tokens, c.video_dim):
            raise ValueError(f"--video {args.video}: expected features of shape ({len(texts)}, {c.video_tokens}, "
                             f"{c.video_dim}) or ({len(texts)}, V, {c.video_tokens}, {c.video_dim}), got {v.shape}")
        video = torch.from_numpy(v.astype(np.float32))
    try:
        device = torch.device(args.device)
        pipe.to(device)
    except (RuntimeError, AssertionError) as e:
        raise ValueError(f"--device {args.device}: not usable here ({' '.join(str(e).split())})") from None
    check_memory(pipe, lengths, device)
    result = pipe(texts, lengths, video=video, mode=mode, omega=omega, seed=args.seed, n_steps=steps)
    meta = {"seed": args.seed, "mode": mode, "omega": omega, "steps": steps, "device": str(device),
            "video": str(args.video) or None, "weights": str(args.weights),
            "weights_sha256": weights_hash(args.weights), "config": pipe.config_dict()}
    written = write_outputs(paths, result, texts, meta, body=args.body)
    print(f"wrote {', '.join(str(p) for p in written)}: {len(texts)} motion(s), {max(lengths)} frames max")
    return 0
