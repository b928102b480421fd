"""Every notebook's opening cell states its run time from results/notebook_times.tsv (teach/run_times.py)."""
import json
import shutil

from motionduet_lite import paths
from motionduet_lite.teach import run_times as RT
from motionduet_lite.teach.key_figures import TIMES, read_times


def test_every_notebook_states_the_committed_run_time():
    bad = RT.check(read_times(paths.REPO_ROOT / TIMES))
    assert not bad, "\n".join(bad) + "\n(python -m motionduet_lite.teach.run_times rewrites them)"


def test_a_changed_measurement_is_caught_and_rewritten(tmp_path):
    folder = tmp_path / "notebooks"
    folder.mkdir()
    shutil.copy(RT.NOTEBOOKS / "05_duet.ipynb", folder)
    times = {"notebooks/05_duet.ipynb": {"path": "notebooks/05_duet.ipynb", "wall_s": 125.0},
             "notebooks/solutions/05_duet_solutions.ipynb": {"wall_s": 30.4}}
    assert RT.check(times, folder) and "05_duet.ipynb" in RT.check(times, folder)[0]
    assert RT.write(times, folder) == [folder / "05_duet.ipynb"]
    assert RT.check(times, folder) == []
    text = "".join(json.loads((folder / "05_duet.ipynb").read_text())["cells"][0]["source"])
    assert "**Runs in** 2.1 min in the smoke profile; its solutions notebook 30 s" in text
    assert text.count(RT.RUNS_IN) == 1 and "## " not in text.split(RT.RUNS_IN)[1][:200]   # one paragraph replaced
    assert RT.write(times, folder) == []                                                # nothing left to change
    assert "not measured yet" in RT.sentence({}, "05_duet")
