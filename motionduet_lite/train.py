"""One resumable training loop for every model in the project.

    history = train(model, step_loss, steps=3000, lr=1e-4, ckpt_dir="runs/vae", config=cfg.vae)

`step_loss(step)` returns a scalar loss or a dict of losses with a "loss" entry (the one optimised; the others
are logged). Checkpoints are a folder: `model.safetensors`, `optimizer.safetensors` + the optimiser's scalar
state in `state.json` (step, loss history, learning-rate schedule), and `config.json`; all written
atomically (with `ema.safetensors`, the moving average of the weights, when `ema` > 0), so an interrupted run resumes from its last checkpoint and, because each step reseeds torch's RNG
from (seed, step), continues exactly as an uninterrupted run would. Losses also go to `losses.csv`.

Multi-process training: launch with `torchrun --nproc_per_node=N` (gloo on CPU, nccl on GPUs). `train`
broadcasts rank 0's weights, averages gradients across processes after each backward pass (what
DistributedDataParallel does, written out so `step_loss` may call the plain model), and only rank 0 writes
checkpoints; `step_loss` should draw the rank's share of the batch (`rank_and_world()`). Paper: AdamW, learning rate 1e-4.
Walkthrough: notebooks/08_training.ipynb
"""
from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from safetensors.torch import save as st_save
from torch import nn
from tqdm.auto import tqdm

from . import io as mio
from . import weights as W


def rank_and_world() -> tuple[int, int]:
    """(rank, world size) of this process; (0, 1) when torch.distributed is not initialised."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        return torch.distributed.get_rank(), torch.distributed.get_world_size()
    return 0, 1


def init_distributed() -> bool:
    """Initialise torch.distributed from torchrun's environment variables; False when not launched by torchrun."""
    if "RANK" not in os.environ or "WORLD_SIZE" not in os.environ:
        return False
    if not torch.distributed.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        torch.distributed.init_process_group(backend)
    return True


def finish_distributed() -> None:
    """Tear the process group down once every rank is done with it.

    The barrier comes first: a rank that destroys the group while a peer is still writing (rank 0 saving the
    run) can make gloo abort the peer ("terminate called without an active exception")."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        torch.distributed.barrier()
        torch.distributed.destroy_process_group()


def lr_at(step: int, steps: int, lr: float, schedule: str = "constant", warmup: int = 0, decay: int = 0) -> float:
    """Learning rate at `step`: linear warm-up, then constant (the paper's fixed 1e-4) or cosine decay.

    decay > 0 (constant schedule): the last `decay` steps fall linearly to 0 (step steps - 1 gets lr / decay),
    so a run of `steps` steps is the constant-rate run of steps - decay steps, then annealed."""
    if warmup and step < warmup:
        return lr * (step + 1) / warmup
    if schedule == "constant":
        if decay and step >= steps - decay:
            return lr * (steps - step) / decay
        return lr
    if schedule == "cosine":
        return 0.5 * lr * (1 + math.cos(math.pi * (step - warmup) / max(1, steps - warmup)))
    raise ValueError(f"unknown learning-rate schedule {schedule!r}; expected constant or cosine")


def loss_slope(history: dict, key: str = "loss", tail: float = 0.2) -> dict:
    """How fast a loss still falls at the end of training: a least-squares line through the logged `key` over
    the last `tail` of the steps, as a percentage of its mean per 1,000 steps (negative: still falling).

    Returns {"slope_pct_per_1000": ..., "mean": ..., "from_step": ..., "to_step": ..., "n": ...}; the
    convergence rule of the lite runs is slope_pct_per_1000 > -2 (under 2% per 1,000 steps)."""
    steps = np.asarray(history["step"], dtype=float)
    vals = np.asarray([np.nan if v is None else v for v in history[key]], dtype=float)
    ok = np.isfinite(vals)
    steps, vals = steps[ok], vals[ok]
    if len(steps) < 3:
        raise ValueError(f"loss_slope: {len(steps)} logged values of {key!r}, need at least 3")
    lo = steps[-1] - tail * (steps[-1] - steps[0])
    sel = steps >= lo
    x, y = steps[sel], vals[sel]
    b = np.polyfit(x, y, 1)[0]
    mean = float(y.mean())
    return {"slope_pct_per_1000": float(100.0 * 1000.0 * b / mean), "mean": mean, "from_step": int(x[0]),
            "to_step": int(x[-1]), "n": int(sel.sum())}


def _bare(model: nn.Module) -> nn.Module:
    return model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model


def save_weights(model: nn.Module, path: str | Path) -> Path:
    """Model weights as safetensors (atomic). Shared tensors are cloned so safetensors accepts them."""
    state = {k: v.detach().contiguous().clone() for k, v in _bare(model).state_dict().items()}
    return mio.atomic_write_bytes(path, st_save(state))


def load_weights(model: nn.Module, path: str | Path, strict: bool = True) -> nn.Module:
    """Load safetensors weights; a truncated file, a missing or extra tensor, a wrong shape or a NaN is a
    one-line error naming the file and the tensor (strict=False skips the name and shape checks)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no weights at {path} (expected a .safetensors file written by save_weights)")
    state = W.read_safetensors(path)
    if strict:
        W.check_state(path, state, _bare(model).state_dict())
    _bare(model).load_state_dict(state, strict=strict)
    return model


def _optimizer_to_files(opt: torch.optim.Optimizer) -> tuple[bytes, dict]:
    sd = opt.state_dict()
    tensors, scalars = {}, {}
    for pid, st in sd["state"].items():
        for k, v in st.items():
            if isinstance(v, torch.Tensor):
                tensors[f"{pid}.{k}"] = v.detach().contiguous().clone()
            else:
                scalars[f"{pid}.{k}"] = v
    return st_save(tensors), {"param_groups": sd["param_groups"], "scalars": scalars}


def _optimizer_from_files(opt: torch.optim.Optimizer, tensors: dict, meta: dict) -> None:
    state: dict[int, dict] = {}
    for key, v in list(tensors.items()) + list(meta["scalars"].items()):
        pid, k = key.split(".", 1)
        state.setdefault(int(pid), {})[k] = v
    opt.load_state_dict({"state": state, "param_groups": meta["param_groups"]})


def save_checkpoint(ckpt_dir: str | Path, model: nn.Module, opt: torch.optim.Optimizer, step: int,
                    history: dict, config: Any = None, ema_state: dict | None = None) -> Path:
    ckpt_dir = Path(ckpt_dir)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    opt_bytes, opt_meta = _optimizer_to_files(opt)
    save_weights(model, ckpt_dir / "model.safetensors")
    if ema_state is not None:
        mio.atomic_write_bytes(ckpt_dir / "ema.safetensors",
                               st_save({k: v.detach().contiguous().clone() for k, v in ema_state.items()}))
    mio.atomic_write_bytes(ckpt_dir / "optimizer.safetensors", opt_bytes)
    if config is not None:
        mio.save_json(ckpt_dir / "config.json", config)
    # state.json last: a checkpoint counts only once its step is recorded
    mio.save_json(ckpt_dir / "state.json", {"step": step, "history": history, "optimizer": opt_meta}, indent=None)
    return ckpt_dir


def load_checkpoint(ckpt_dir: str | Path, model: nn.Module, opt: torch.optim.Optimizer | None = None,
                    config: Any = None) -> tuple[int, dict]:
    """Restore model (and optimiser) from a checkpoint folder; returns (step, history).

    Every file is checked first (check_checkpoint): a bad one stops with one line naming the file and field."""
    ckpt_dir = Path(ckpt_dir)
    state = check_checkpoint(ckpt_dir, model, opt, config)
    load_weights(model, ckpt_dir / "model.safetensors")
    if opt is not None:
        _optimizer_from_files(opt, W.read_safetensors(ckpt_dir / "optimizer.safetensors"), state["optimizer"])
    return int(state["step"]), state["history"]


def check_checkpoint(ckpt_dir: str | Path, model: nn.Module, opt: torch.optim.Optimizer | None = None,
                     config: Any = None) -> dict:
    """Validate a checkpoint folder against the model (and optimiser, and this run's config); returns state.json.

    state.json: step (int >= 0), history (lists of one length, one per logged step), optimizer (param_groups,
    scalars). optimizer.safetensors: "<param index>.<name>" tensors, moments shaped like their parameter.
    config.json, when this run passes a config: the saved one must read back as the same config section
    (config.py's type checks) and equal it, or the folder belongs to another run."""
    ckpt_dir = Path(ckpt_dir)
    spath = ckpt_dir / "state.json"
    state = W.read_json(spath)
    step = W.field(spath, state, "step", int)
    if step < 0:
        raise W.WeightsError(f"{spath}: field 'step' must be >= 0, got {step}")
    history = W.field(spath, state, "history", dict)
    W.field(spath, history, "seconds", float, "history")
    logged = W.field(spath, history, "step", list, "history")
    for k, v in history.items():
        if k == "seconds":
            continue
        W.field(spath, history, k, list, "history")
        if len(v) != len(logged) or not all(x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))
                                            for x in v):
            raise W.WeightsError(f"{spath}: field 'history.{k}' must be {len(logged)} numbers (one per logged step)")
    mpath = ckpt_dir / "model.safetensors"
    W.check_state(mpath, W.read_safetensors(mpath), _bare(model).state_dict())
    if opt is not None:
        meta = W.field(spath, state, "optimizer", dict)
        groups = W.field(spath, meta, "param_groups", list, "optimizer")
        W.field(spath, meta, "scalars", dict, "optimizer")
        params = [p for g in opt.param_groups for p in g["params"]]
        saved = [i for g in groups for i in (W.field(spath, g, "params", list, "optimizer.param_groups[]")
                                             if isinstance(g, dict) else [None])]
        if len(groups) != len(opt.param_groups) or len(saved) != len(params):
            raise W.WeightsError(f"{spath}: field 'optimizer.param_groups' lists {len(saved)} parameters in "
                                 f"{len(groups)} group(s); this model's optimiser has {len(params)} in "
                                 f"{len(opt.param_groups)}")
        opath = ckpt_dir / "optimizer.safetensors"
        for key, v in W.read_safetensors(opath).items():
            pid, _, name = key.partition(".")
            if not pid.isdigit() or int(pid) >= len(params):
                raise W.WeightsError(f"{opath}: tensor '{key}' names no parameter of this model (expected "
                                     f"'<index>.<name>' with index < {len(params)})")
            ref = params[int(pid)]
            if name in ("exp_avg", "exp_avg_sq") and tuple(v.shape) != tuple(ref.shape):
                raise W.WeightsError(f"{opath}: tensor '{key}' has shape {tuple(v.shape)}, its parameter "
                                     f"{tuple(ref.shape)}")
    if config is not None and (ckpt_dir / "config.json").is_file():
        cpath = ckpt_dir / "config.json"
        saved_cfg = W.read_json(cpath)
        if dataclasses.is_dataclass(config) and W.section_name(type(config)):
            saved_cfg = mio._to_jsonable(W.config_section(cpath, saved_cfg, type(config)))
        current = mio._to_jsonable(config)
        if isinstance(current, dict):
            for k in sorted(set(current) | set(saved_cfg)):
                if current.get(k) != saved_cfg.get(k):
                    raise W.WeightsError(f"{cpath}: field '{k}' is {saved_cfg.get(k)!r} but this run has "
                                         f"{current.get(k)!r}; the checkpoint belongs to another run (delete "
                                         f"{ckpt_dir} to start over)")
    return state


def ema_start(model: nn.Module, ckpt_dir: Path | None = None) -> dict:
    """The moving average's starting weights: a copy of the model's floating-point tensors, or the checkpoint's
    ema.safetensors when one is there (a resumed run), checked against the model like model.safetensors."""
    state = {k: v for k, v in _bare(model).state_dict().items() if v.dtype.is_floating_point}
    path = Path(ckpt_dir) / "ema.safetensors" if ckpt_dir is not None else None
    if path is not None and path.is_file():
        saved = W.read_safetensors(path)
        W.check_state(path, saved, state)
        return {k: saved[k].to(v.dtype).clone() for k, v in state.items()}
    return {k: v.detach().clone() for k, v in state.items()}


@torch.no_grad()
def ema_update(shadow: dict, live: dict, decay: float, step: int) -> None:
    """shadow <- d * shadow + (1 - d) * live, with d = min(decay, (1 + step) / (10 + step)): the average
    forgets its random start within the first steps (a common warm-up of the decay). `live`: the model's
    state_dict, taken once (its tensors share the parameters' storage, which the optimiser updates in place)."""
    d = min(decay, (1 + step) / (10 + step))
    for k, v in shadow.items():
        v.lerp_(live[k], 1.0 - d)


def _write_csv(path: Path, history: dict) -> None:
    keys = [k for k in history if k != "seconds"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(keys)
    w.writerows(zip(*(history[k] for k in keys)))
    mio.atomic_write_text(path, buf.getvalue())


def train(model: nn.Module, step_loss: Callable[[int], torch.Tensor | dict], steps: int, lr: float = 1e-4,
          ckpt_dir: str | Path | None = None, config: Any = None, save_every: int = 200, seed: int = 0,
          weight_decay: float = 0.0, betas: tuple[float, float] = (0.9, 0.999), schedule: str = "constant",
          warmup: int = 0, clip_grad: float | None = 1.0, log_every: int = 1, desc: str = "train",
          params=None, progress: bool = True, on_log: Callable[[int, float], None] | None = None,
          decay: int = 0, schedule_steps: int | None = None, ema: float = 0.0) -> dict:
    """Run optimiser steps [resumed step, steps) of `step_loss`; returns the loss history.

    history = {"step": [...], "loss": [...], <other logged losses>: [...], "seconds": float}.
    on_log(step, loss) is called at every logged step (notebooks use it for live plots).
    Stops early and returns the saved history when the checkpoint already reached `steps`.
    decay / schedule_steps: lr_at's linear tail over the last `decay` steps of a run `schedule_steps` long
    (default `steps`; a longer one when the run is trained in chunks).
    ema > 0: keep an exponential moving average of the weights (ema_update, checkpointed as ema.safetensors) and
    leave the model holding it when training ends (what sampling uses); the optimiser keeps the raw weights,
    which the checkpoint's model.safetensors holds.
    """
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    if not 0.0 <= ema < 1.0:
        raise ValueError(f"ema must be in [0, 1) (0: no moving average), got {ema}")
    rank, world = rank_and_world()
    params = [p for p in (params if params is not None else model.parameters()) if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=lr, betas=betas, weight_decay=weight_decay)
    start, history = 0, {"step": [], "loss": [], "seconds": 0.0}
    ckpt_dir = Path(ckpt_dir) if ckpt_dir else None
    if ckpt_dir is not None and (ckpt_dir / "state.json").is_file():
        # a finished run kept without its optimiser state (a parked or shipped copy) still loads its weights
        finished = not (ckpt_dir / "optimizer.safetensors").is_file() and \
            W.field(ckpt_dir / "state.json", W.read_json(ckpt_dir / "state.json"), "step", int) >= steps
        start, history = load_checkpoint(ckpt_dir, model, None if finished else opt, config)
    if world > 1:                                        # every rank starts from rank 0's weights
        for p in _bare(model).state_dict().values():
            torch.distributed.broadcast(p.data if isinstance(p, nn.Parameter) else p, src=0)
    shadow = ema_start(model, ckpt_dir) if ema > 0 else None
    live = _bare(model).state_dict() if shadow is not None else None
    model.train()
    t0 = time.perf_counter() - history["seconds"]
    bar = tqdm(range(start, steps), desc=desc, initial=start, total=steps, leave=False,
               disable=not progress or rank != 0)
    for step in bar:
        torch.manual_seed(seed * 1_000_003 + step)      # same randomness whether resumed or not
        for g in opt.param_groups:
            g["lr"] = lr_at(step, schedule_steps or steps, lr, schedule, warmup, decay)
        out = step_loss(step)
        losses = out if isinstance(out, dict) else {"loss": out}
        loss = losses["loss"]
        if not torch.isfinite(loss):
            raise FloatingPointError(f"{desc}: loss became {loss.item()} at step {step}; lower the learning rate "
                                     "or check the inputs for NaN")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if world > 1:                                    # gradient of the mean loss over all ranks' data
            for p in params:
                if p.grad is not None:
                    torch.distributed.all_reduce(p.grad)
                    p.grad /= world
        if clip_grad:
            torch.nn.utils.clip_grad_norm_(params, clip_grad)
        opt.step()
        if shadow is not None:
            ema_update(shadow, live, ema, step)
        if step % log_every == 0 or step == steps - 1:
            history["step"].append(step)
            for k, v in losses.items():
                history.setdefault(k, [None] * (len(history["step"]) - 1)).append(float(v.detach()))
            if progress and rank == 0:
                bar.set_postfix(loss=f"{history['loss'][-1]:.4f}")
            if on_log is not None:
                on_log(step, history["loss"][-1])
        done = step + 1
        if ckpt_dir is not None and rank == 0 and (done % save_every == 0 or done == steps):
            history["seconds"] = time.perf_counter() - t0
            save_checkpoint(ckpt_dir, model, opt, done, history, config, shadow)
            _write_csv(ckpt_dir / "losses.csv", history)
    history["seconds"] = time.perf_counter() - t0
    if shadow is not None:                               # sample with the average
        _bare(model).load_state_dict(shadow, strict=False)
    model.eval()
    return history
