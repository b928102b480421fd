import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

REPO = Path(__file__).resolve().parent.parent
REAL = REPO / "tests" / "data" / "humanml3d"      # HumanML3D's example clip 012314 (see its README)


@pytest.fixture(scope="session")
def real_clip():
    """The real HumanML3D clip 012314 (features, joints) and the real Mean/Std, shipped in tests/data/humanml3d."""
    vec, jnt = REAL / "new_joint_vecs" / "012314.npy", REAL / "new_joints" / "012314.npy"
    return {"vecs": np.load(vec), "joints": np.load(jnt),
            "mean": np.load(REAL / "Mean.npy"), "std": np.load(REAL / "Std.npy")}


@pytest.fixture(scope="session")
def smoke_reproduction(tmp_path_factory):
    """One full `reproduce --profile smoke` in a fresh cache, made once for the tests that read it (the stage log
    and resume in test_reproduce, the first of the two runs in test_same_bytes): (cache folder, stage log)."""
    import json
    from motionduet_lite import cli
    cache = tmp_path_factory.mktemp("smoke-reproduction")
    mp = pytest.MonkeyPatch()
    mp.setenv("MOTIONDUET_CACHE", str(cache))
    try:
        assert cli.main(["reproduce", "--profile", "smoke"]) == 0
        log = json.loads((cache / "smoke" / "reproduce" / "stages.json").read_text())
    finally:
        mp.undo()
    return cache, log
