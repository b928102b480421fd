"""Where artifacts live. Everything a stage makes goes under one cache root, keyed by profile:

    $MOTIONDUET_CACHE (default: <repo>/.cache)/<profile>/data      the HumanML3D-layout dataset
                                                      /renders   videos (render/)
                                                      /clean     cleaning results (clean/)
                                                      /encoders  video encoder weights and feature cache
                                                      /runs      VAE, denoisers, evaluator, metrics

Shipped lite weights (small safetensors) live in <repo>/weights/ and are read-only inputs.
"""
from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def cache_root() -> Path:
    return Path(os.environ.get("MOTIONDUET_CACHE", REPO_ROOT / ".cache")).expanduser()


def stage_dir(profile: str, stage: str) -> Path:
    """<cache>/<profile>/<stage>, created on demand."""
    p = cache_root() / profile / stage
    p.mkdir(parents=True, exist_ok=True)
    return p


def figures_dir(profile: str = "lite") -> Path:
    """Where figures go: the committed <repo>/figures for the lite profile (the reported run), and
    <cache>/<profile>/figures otherwise, so a smoke run in CI never overwrites the committed figures."""
    p = REPO_ROOT / "figures" if profile == "lite" else cache_root() / profile / "figures"
    p.mkdir(parents=True, exist_ok=True)
    return p


def weights_dir() -> Path:
    return REPO_ROOT / "weights"
