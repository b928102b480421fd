#!/usr/bin/env bash
# The test command: the fast test suite, then every notebook and every exercise solution executed headless in
# the smoke profile (the solutions after the notebooks, so they reuse the caches the notebooks built).
set -euo pipefail
cd "$(dirname "$0")/.."
export VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1 MPLBACKEND=Agg
export MOTIONDUET_CACHE=${MOTIONDUET_CACHE:-$PWD/.cache}
.venv/bin/python -m pytest -q tests "$@"
.venv/bin/python -m pytest -q --nbmake --nbmake-timeout=1200 notebooks/[0-9]*.ipynb
.venv/bin/python -m pytest -q --nbmake --nbmake-timeout=600 notebooks/solutions
