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
