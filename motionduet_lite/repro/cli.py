"""`motionduet-lite train RUN`: the VAE (if not cached) and one denoiser of the grid, also under torchrun."""
from __future__ import annotations

import torch

from .. import config as C
from ..train import finish_distributed, init_distributed
from .bank import build_bank
from .common import barrier, data_root, rank, threads
from .runs import find_run
from .training import train_run, train_vae


def add_arguments(p) -> None:
    p.add_argument("--profile", default="lite", choices=C.PROFILE_NAMES)
    p.add_argument("run", help="a run of the grid, e.g. ours_filtered, baseline, fusion:duet")
    C.add_set_argument(p)
    p.add_argument("--threads", type=int, default=1, help="torch threads per process (>= 1)")


def train_one(cfg: C.Config, name: str, progress: bool = True):
    """Train (or load) the run `name` of the grid; returns (pipeline, folder)."""
    _, weights = find_run(cfg, name)
    if rank() == 0:
        data_root(cfg)                                                # built once, before the others read it
    barrier()
    vae, vae_folder, _ = train_vae(cfg, progress=progress and rank() == 0)
    bank = build_bank(cfg, vae, vae_folder, progress=progress and rank() == 0)
    pipe, folder, _ = train_run(cfg, weights, vae, bank, progress and rank() == 0)
    return pipe, folder


def run(args) -> int:
    """Train the VAE (if not cached) and one denoiser of the grid; with torchrun, on every process:

        torchrun --nproc_per_node=2 -m motionduet_lite.cli train ours_filtered --profile lite

    Each process takes its share of every batch (gradients averaged by train.py), rank 0 writes the
    checkpoints. The run's results are not evaluated here (`reproduce --only denoisers` does that). To spread
    the whole grid over machines instead (one run per process, each evaluated), use `reproduce --shard auto`
    under torchrun or a SLURM array, then `reproduce --merge` (docs/reproduce.md).
    """
    C.check_option("--threads", args.threads, 1)
    cfg = C.load(args.profile, args.set)                              # parsed and checked once, here
    find_run(cfg, args.run)                                           # an unknown run fails before any work
    distributed = init_distributed()
    threads(args.threads)
    _, folder = train_one(cfg, args.run)
    if rank() == 0:
        world = torch.distributed.get_world_size() if distributed else 1
        print(f"trained {args.run} on {world} process(es): {folder / 'pipeline'}")
    if distributed:
        finish_distributed()
    return 0
