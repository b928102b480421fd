#!/usr/bin/env bash
# Set up everything on a fresh Debian/Ubuntu machine (idempotent; safe to rerun):
#   system libraries for headless OpenGL (EGL via Mesa), a virtual environment in .venv with the package,
#   its notebook and test extras, and the CPU build of PyTorch.
# Optional: MOTIONDUET_POSE=1 also builds .venv-pose with mediapipe==0.10.21 (it pins numpy<2, so it lives
# in its own environment; the cleaning code calls it as a subprocess).
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
APT_PKGS="libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 libglib2.0-0 libxrender1 chromium"   # MP4 previews use the ffmpeg binary that imageio-ffmpeg ships; chromium: the HTML player's test (tests/test_player.py)

if command -v apt-get >/dev/null 2>&1; then
  missing=""
  for p in $APT_PKGS; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
  if [ -n "$missing" ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    echo "[setup] installing system packages:$missing"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
  fi
fi

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  $PY -m venv .venv
fi
# the installs are skipped when nothing they depend on changed since the last successful setup (a stamp of
# pyproject.toml and this script in .venv); MOTIONDUET_SETUP_FORCE=1 reinstalls anyway
STAMP=.venv/.motionduet-setup
WANT=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ "${MOTIONDUET_SETUP_FORCE:-0}" = "1" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ] \
   || ! .venv/bin/python -c "import torch, motionduet_lite" >/dev/null 2>&1; then
  .venv/bin/python -m pip install -q --upgrade pip
  # torch first, pinned: on this project's machines 2.13.0 is a local CPU build; elsewhere pip takes the
  # official wheel (use --index-url https://download.pytorch.org/whl/cpu there to avoid the CUDA build)
  .venv/bin/python -m pip install -q "torch==2.13.0"
  .venv/bin/python -m pip install -q -e ".[notebooks,test]"
  echo "$WANT" > "$STAMP"
else
  echo "[setup] .venv is up to date with pyproject.toml (MOTIONDUET_SETUP_FORCE=1 reinstalls)"
fi

if [ "${MOTIONDUET_POSE:-0}" = "1" ] && [ ! -x .venv-pose/bin/python ]; then
  echo "[setup] creating .venv-pose (mediapipe==0.10.21)"
  $PY -m venv .venv-pose
  .venv-pose/bin/python -m pip install -q --upgrade pip
  .venv-pose/bin/python -m pip install -q "mediapipe==0.10.21" "numpy<2"
fi
echo "[setup] done: $(.venv/bin/python -c 'import torch, numpy; print("torch", torch.__version__, "numpy", numpy.__version__)')"
