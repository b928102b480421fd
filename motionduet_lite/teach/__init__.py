"""Teaching scaffolding: the stand-in data, the toys, the tiny trainers and the sizes the notebooks use.

    motions.py   hand-made motions on HumanML3D's skeleton (procedural walk / run / wave / stand, limb swings)
                 and a tiny HumanML3D-layout folder of them, for tests and notebooks 02-07
    standin.py   paired (motion, caption, text, video) data for notebooks 05-07: the project's caches when
                 they exist, else stated stand-ins (procedural motions, word-hash text, a motion-derived video proxy)
    toy2d.py     the 2-D class-conditioned mixture and tiny MLP denoiser of notebook 07
    blobs.py     coloured-blob video clips with known motion, for the encoder tests and notebook 04
    clips.py     notebook 04's video clips from the best source available (renders, rendering now, blobs)
    trainers.py  tiny_vae, tiny_pipeline (trained in seconds, cached by config), denoising_error
    sizes.py     sizes(profile): clips, steps and learning rate of the notebooks' tiny runs

None of this is the paper's method: it is what lets each notebook run on its own, in seconds, in a fresh clone.
Walkthroughs: notebooks/04_video_encoder.ipynb, 05_duet.ipynb, 06_dash.ipynb, 07_auto_guidance.ipynb.
"""
from .motions import PROCEDURAL_ACTIONS, procedural_joints, swing_motion, write_demo_dataset
from .sizes import NotebookSizes, sizes
from .standin import fit_config, hash_text, motion_text_video, split, text_features, video_proxy
from .toy2d import CLASS_CENTERS, ToyDenoiser, toy_mixture
from .trainers import denoising_error, tiny_pipeline, tiny_vae

__all__ = ["CLASS_CENTERS", "NotebookSizes", "PROCEDURAL_ACTIONS", "ToyDenoiser", "denoising_error", "fit_config",
           "hash_text", "motion_text_video", "procedural_joints", "sizes", "split", "swing_motion", "text_features",
           "tiny_pipeline", "tiny_vae", "toy_mixture", "video_proxy", "write_demo_dataset"]
