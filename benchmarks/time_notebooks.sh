#!/usr/bin/env bash
# Time the README's test command piece by piece: every notebook, then every solution, one at a time, each as
#   path <TAB> wall s <TAB> user CPU s <TAB> system CPU s <TAB> exit status <TAB> load average at the end
#     bash benchmarks/time_notebooks.sh results/test_times.tsv                  # all notebooks + solutions
#     bash benchmarks/time_notebooks.sh out.tsv notebooks/05_duet.ipynb         # some of them
# Run it on an otherwise idle machine for wall times; CPU seconds (user + system, children included) stay
# meaningful on a busy one. The cache starts empty, as in a fresh clone ($MOTIONDUET_CACHE, default a temp dir).
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: time_notebooks.sh OUT.tsv [notebook ...]}; shift
[ $# -gt 0 ] || set -- notebooks/[0-9]*.ipynb notebooks/solutions/*.ipynb
export VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1 MPLBACKEND=Agg
export MOTIONDUET_CACHE=${MOTIONDUET_CACHE:-$(mktemp -d)}
PY=${PYTHON:-.venv/bin/python}
t=$(mktemp)
for nb in "$@"; do
  /usr/bin/time -f "%e	%U	%S" -o "$t" "$PY" -m pytest -q -p no:cacheprovider --nbmake --nbmake-timeout=1200 "$nb" > /dev/null 2>&1
  rc=$?
  printf "%s\t%s\t%s\t%s\n" "$nb" "$(tail -1 "$t")" "$rc" "$(cut -d' ' -f1-3 /proc/loadavg)" >> "$out"
done
rm -f "$t"
