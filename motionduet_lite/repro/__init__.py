"""The reproduction machinery: every stage of `motionduet-lite reproduce`, the grid behind the paper's tables,
its result files, every table of the paper (Sec. 4, App. D) and the claim verdicts. The method itself
(models, diffusion, guidance, losses, pipeline) sits below this package and never imports it.

    motionduet-lite reproduce --profile lite --only vae evaluator denoisers tables

Stages (each resumes: checkpoints every few hundred steps through train.py, results written atomically, a run
whose result file exists with the same config hash is skipped):

    vae         the MLD motion VAE on the training split (T2M loader: sub-segments, unit-length crops), with
                length-bucketed batches (the padded length sets the cost; a batch of similar lengths wastes none)
    evaluator   the T2M evaluator, T2M's two stages (eval/training.py), on the training split, then frozen
    denoisers   the bank (latent mu of every training item, its captions' text features, the three encoders'
                video features), then every run of `grid(cfg)`: train, then evaluate its rows with
                eval/protocol.py on the test set (or the cleaning-filtered test set) and write one result JSON
                per row to <cache>/<profile>/runs/results (the format of repro/tables.py). Runs go to
                `exp.workers` processes with one torch thread each.
    extras      the parameter table and the inference-time measurement (kind "params" / "inference")

Modules, by concern:

    reproduce.py      `motionduet-lite reproduce`: the stages in order (data, render, clean, encoders, vae,
                      evaluator, denoisers, extras, tables), each skipped when its outputs are cached
    encoder_stage.py  the encoders stage: pretrain, fine-tune, distil the video encoders, or reuse the shipped ones
    shipped.py        when a shipped stage's weights (weights/<profile>/) match this run's inputs
    runs.py           the grid: its runs (Run, grid, find_run) and the ResultKey each result row is written under
    keys.py           the result key grammar (one name per row of a table)
    bank.py           the feature bank (VAE latents, text features) and the encoders' cached video features
    training.py       the VAE, the evaluator and each denoiser run (resumable), length buckets
    evaluation.py     the protocol over a run's rows, result files, the grid on exp.workers processes
    extras.py         parameter table and inference time
    cli.py            `motionduet-lite train RUN` (also under torchrun)
    paper.py          the paper's printed numbers, table by table
    results.py        result files: format, checks, loading
    tables.py         the paper's tables with our rows beneath (Markdown, LaTeX, CSV, JSON)
    claims.py         the paper's claims, judged on the interval of the difference (seeds where they exist)
    report.py         the README's generated blocks: claims headline, protocol differences
    regenerate.py     `motionduet-lite tables`: every table, the claims and the blocks from stored results
    attributes.py     caption attributes (side, direction, turn, counts, ...) checked on joints; caption parser

Every function takes a Config (config.load once, at the CLI or in a notebook); the stage_* functions also
accept a profile name and overrides. Folders are keyed by a hash of everything that shapes them (config
sections, the data's and the VAE's hashes), so a changed setting trains a new folder instead of reusing a stale one.
Walkthrough: notebooks/08_training.ipynb (training, resume), notebooks/10_tables.ipynb (results).
"""
from __future__ import annotations

from .bank import Bank, build_bank, video_features, video_rows, view_of
from .cli import add_arguments, run, train_one
from .common import base_id, data_root, root_hash
from .evaluation import (
                         eval_hash,
                         is_done,
                         make_generator,
                         result_path,
                         row_guidance,
                         run_task,
                         stage_denoisers,
                         test_loader,
)
from .extras import stage_extras
from .runs import (
                         ENCODER_KEYS,
                         RANDOM_DROP,
                         Run,
                         claim_runs,
                         find_run,
                         grid,
                         guidance_rows,
                         kept_ids,
                         random_drop_ids,
                         safe_name,
                         seed_replicas,
                         split_hash,
                         train_ids,
)
from .training import (
                         LengthBuckets,
                         action_weights,
                         evaluator_dir,
                         gait_weights,
                         make_step_loss,
                         run_config,
                         run_dir,
                         ship_evaluator,
                         stage_evaluator,
                         stage_vae,
                         train_or_load_evaluator,
                         train_run,
                         train_vae,
                         vae_buckets,
                         vae_dir,
                         word_vectorizer,
)

__all__ = ["Bank", "ENCODER_KEYS", "LengthBuckets", "RANDOM_DROP", "Run", "action_weights", "gait_weights", "add_arguments", "base_id", "build_bank", "claim_runs", "data_root",
           "eval_hash", "evaluator_dir", "find_run", "grid", "guidance_rows", "is_done", "kept_ids",
           "make_generator", "make_step_loss", "random_drop_ids", "result_path", "root_hash", "row_guidance", "run", "run_config",
           "run_dir", "run_task", "safe_name", "seed_replicas", "ship_evaluator", "split_hash", "stage_denoisers", "stage_evaluator", "stage_extras",
           "stage_vae", "test_loader", "train_ids", "train_one", "train_or_load_evaluator", "train_run", "train_vae",
           "vae_buckets", "vae_dir", "video_features", "video_rows", "view_of", "word_vectorizer"]
