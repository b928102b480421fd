"""motionduet_lite: a small, runnable re-implementation of MotionDuet (text + video conditioned motion diffusion).

Pipeline (paper Fig. 2) and where each box lives:
    synth/ skeleton.py features.py dataset.py   motion data in HumanML3D's 263-dim form
    render/                                     skinned body, four cameras, headless pyvista videos
    clean/                                      the automated cleaning geometry
    encoders/                                   VideoMAE-style ViT video encoder, frozen text encoder
    models/ diffusion.py guidance.py losses.py  MLD VAE + denoiser, DUET, DASH, auto-guidance
    eval/                                       T2M evaluator and metrics, tables
"""

__version__ = "0.1.0"
