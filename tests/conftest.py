import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

REPO = Path(__file__).resolve().parent.parent
REAL = REPO.parent / "shared" / "reference-data" / "humanml3d"


@pytest.fixture(scope="session")
def real_clip():
    """The real HumanML3D clip 012314 (features, joints) and the real Mean/Std; skipped when ../shared is absent."""
    vec, jnt = REAL / "new_joint_vecs" / "012314.npy", REAL / "new_joints" / "012314.npy"
    if not (vec.is_file() and jnt.is_file()):
        pytest.skip("real HumanML3D reference clip not present (../shared/reference-data/humanml3d)")
    return {"vecs": np.load(vec), "joints": np.load(jnt),
            "mean": np.load(REAL / "Mean.npy"), "std": np.load(REAL / "Std.npy")}
