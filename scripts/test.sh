#!/usr/bin/env bash
# The test command: the fast test suite, every notebook and every exercise solution (executed headless in the
# smoke profile), in one pytest run spread over the cores (pytest-xdist). The notebooks that depend on each
# other's caches run in order on one worker, each notebook's solutions after it (conftest.py).
#   MOTIONDUET_TEST_WORKERS=1 bash scripts/test.sh     # one process, in collection order
#   bash scripts/test.sh -k render                     # extra arguments go to pytest
set -euo pipefail
cd "$(dirname "$0")/.."
export VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1 MPLBACKEND=Agg
export MOTIONDUET_CACHE=${MOTIONDUET_CACHE:-$PWD/.cache}
# one compute thread per worker: the workers already fill the cores (torch would start one thread per core each)
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
WORKERS=${MOTIONDUET_TEST_WORKERS:-auto}
if [ "$WORKERS" = "1" ]; then DIST=(); else DIST=(-n "$WORKERS" --dist loadgroup); fi
.venv/bin/python -m pytest -q "${DIST[@]}" --durations=15 --nbmake --nbmake-timeout=1200 \
  tests notebooks/[0-9]*.ipynb notebooks/solutions "$@"
