"""The two frozen condition encoders of MotionDuet (paper Sec. 3.1.1, Eq. 1; encoder ablation Tab. 4).

Video V = E_Vim(I), text T = E_CLIP(t).

    video.py     VideoMAE-style ViT: tubelet Conv3d, fixed sine-cosine positions, pre-norm blocks (q/v bias, no k bias)
    masking.py   tube masking with an exact ratio
    pretrain.py  masked autoencoder: narrow decoder, per-patch normalised pixel loss
    finetune.py  supervised stage: time tokens regress the motion features at their time
    distill.py   a smaller student distilled from the fine-tuned teacher
    hf.py        load Hugging Face VideoMAE weights (transformers 4.x and 5.x names)
    text.py      frozen all-MiniLM-L6-v2 (default), local CLIP, or a hash encoder for tests
    data.py      rendered clips (VideoSet) and motion targets at the token times
    cache.py     the feature job: <stage_dir(profile, "encoders")>/<tag>/features/<ID>.npy (4, Tv, D) float32
    probe.py     linear-probe and retrieval scores of motion from video features
    jobs.py      the stages end to end (resumable); cli.py: `motionduet-lite encoders ...`
    trainer.py, store.py   training loop, checkpoints (the synthetic clips of the tests and notebook 04: teach/)

Walkthrough: notebooks/04_video_encoder.ipynb
"""
from .text import TextFeatures, load_text_encoder
from .video import VideoFeatures, VideoViT, preprocess

__all__ = ["TextFeatures", "VideoFeatures", "VideoViT", "load_text_encoder", "preprocess"]
