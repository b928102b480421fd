"""Every notebook ends with its exercises, which name a solutions notebook that exists (and runs in the test
command); every solutions notebook belongs to a notebook; the test command's scheduling groups the notebooks that
share caches (conftest.py)."""
import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO / "notebooks").glob("[0-9]*.ipynb"))


def _cells(path):
    return json.loads(path.read_text())["cells"]


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_ends_with_exercises_and_their_solutions_exist(nb):
    last = "".join(_cells(nb)[-1]["source"])
    assert last.startswith("## Exercises"), f"{nb.name}: the last cell should be the exercises"
    solution = REPO / "notebooks" / "solutions" / f"{nb.stem}_solutions.ipynb"
    assert f"notebooks/solutions/{solution.name}" in last, f"{nb.name}: the exercises should name {solution.name}"
    assert solution.is_file()
    numbered = [line for line in last.splitlines() if re.match(r"\d+\. ", line)]
    assert 2 <= len(numbered) <= 3, f"{nb.name}: {len(numbered)} exercises (expected two or three)"
    assert nb.name in "".join(_cells(solution)[0]["source"])                    # the solutions link back


def test_every_solutions_notebook_has_its_notebook():
    for sol in sorted((REPO / "notebooks" / "solutions").glob("*.ipynb")):
        assert (REPO / "notebooks" / sol.name.replace("_solutions", "")).is_file(), sol.name


def test_notebooks_that_share_caches_share_a_worker():
    import importlib.util
    spec = importlib.util.spec_from_file_location("root_conftest", REPO / "conftest.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    groups = {nb.name[:2]: mod.notebook_group(nb) for nb in NOTEBOOKS}
    assert len({groups[n] for n in mod.DATA_CHAIN}) == 1                       # data, renders, encoders in order
    sol = REPO / "notebooks" / "solutions" / "04_video_encoder_solutions.ipynb"
    assert mod.notebook_group(sol) == groups["04"]                              # a solution runs after its notebook
    assert len(set(groups.values())) == len(groups) - len(mod.DATA_CHAIN) + 1
