"""What the encoders read: rendered four-view clips, and the motion each clip shows at the encoder's token times.

    VideoSet(videos (N, 4, F, H, W, 3) uint8)          clips held in memory (tests, notebooks)
    VideoSet.from_render_root(root, ids=None)           videos/<ID>.npy from the render stage, memory-mapped
    motion_targets(data_root, ids, F, tubelet)          (N, Tv, 263) normalised HumanML3D features at token times
    resample_to_tokens(feats (T, D), F, tubelet)        (Tv, D): the motion at the centre of each tubelet

The render stage samples F frames uniformly over the motion (RenderConfig.n_frames) and lists the motion-frame
index of each in manifest.json ("frames"); a tubelet covers `tubelet` consecutive rendered frames, so its token
sits at the mean of their indices. Walkthrough: notebooks/04_video_encoder.ipynb
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import dataset as D
from .. import io as mio


class VideoSet:
    """Rendered clips, each (V, F, H, W, 3) uint8 with V views; indexable by clip number."""

    def __init__(self, videos=None, ids: list[str] | None = None, root: Path | None = None):
        if videos is None and root is None:
            raise ValueError("VideoSet needs in-memory videos or a render root")
        self._videos = videos
        self.root = Path(root) if root is not None else None
        if videos is not None:
            videos = np.asarray(videos)
            if videos.ndim != 6 or videos.shape[-1] != 3:
                raise ValueError(f"expected videos shaped (N, V, F, H, W, 3), got {videos.shape}")
            if videos.dtype != np.uint8:
                raise ValueError(f"expected uint8 videos, got {videos.dtype}")
            self._videos = videos
            ids = ids or [f"{i:06d}" for i in range(len(videos))]
        if not ids:
            raise ValueError("VideoSet has no clips")
        self.ids = list(ids)
        self.shape = tuple(self.get(0).shape)                                # (V, F, H, W, 3)

    @classmethod
    def from_render_root(cls, root, ids: list[str] | None = None) -> "VideoSet":
        """Clips listed in <root>/manifest.json (or the given ids), read from <root>/videos/<ID>.npy."""
        root = Path(root)
        manifest = root / "manifest.json"
        if ids is None:
            if not manifest.is_file():
                raise FileNotFoundError(f"expected rendered clips with {manifest}; run `motionduet-lite render` first")
            ids = sorted(json.loads(manifest.read_text())["clips"])
        return cls(ids=ids, root=root)

    def fingerprint(self) -> str:
        """A short hash of the clips' content: the render manifest's per-clip sha256 (or the array bytes)."""
        if self._videos is not None:
            return mio.sha256_bytes(np.ascontiguousarray(self._videos).tobytes())[:12]
        manifest = self.root / "manifest.json"
        clips = json.loads(manifest.read_text()).get("clips", {}) if manifest.is_file() else {}
        keys = [f"{i}:{(clips.get(i) or {}).get('sha256') or (self.root / 'videos' / f'{i}.npy').stat().st_size}"
                for i in self.ids]
        return mio.sha256_bytes("\n".join(keys).encode())[:12]

    def __len__(self) -> int:
        return len(self.ids)

    def get(self, i: int) -> np.ndarray:
        """Clip i: (V, F, H, W, 3) uint8."""
        if self._videos is not None:
            return self._videos[i]
        path = self.root / "videos" / f"{self.ids[i]}.npy"
        if not path.is_file():
            raise FileNotFoundError(f"expected rendered clip {path}; the render stage has not made it")
        return np.load(path, mmap_mode="r", allow_pickle=False)

    def sample(self, batch: int, rng: np.random.Generator, clips: np.ndarray | None = None):
        """A random batch of single-view videos: (B, F, H, W, 3) uint8, clip index (B,), view index (B,)."""
        pool = np.arange(len(self)) if clips is None else np.asarray(clips)
        ci = rng.choice(pool, size=batch, replace=len(pool) < batch)
        vi = rng.integers(0, self.shape[0], size=batch)
        return np.stack([np.asarray(self.get(c)[v]) for c, v in zip(ci, vi)]), ci, vi


def token_times(frames: np.ndarray, tubelet: int) -> np.ndarray:
    """Motion time of each token: the mean motion-frame index of the rendered frames in its tubelet. (Tv,)"""
    frames = np.asarray(frames, dtype=np.float64)
    if len(frames) % tubelet:
        raise ValueError(f"{len(frames)} rendered frames do not split into tubelets of {tubelet}")
    return frames.reshape(-1, tubelet).mean(1)


def resample_to_tokens(feats: np.ndarray, num_frames: int, tubelet: int, frames=None) -> np.ndarray:
    """Linear interpolation of a (T, D) motion at the token times -> (Tv, D) float32.

    frames: the motion-frame index of each rendered frame (F,); default: F frames spread uniformly over T.
    """
    feats = np.asarray(feats, dtype=np.float64)
    if feats.ndim != 2 or len(feats) < 2:
        raise ValueError(f"expected a motion shaped (T >= 2, D), got {feats.shape}")
    if frames is None:
        frames = np.linspace(0, len(feats) - 1, num_frames)
    t = np.clip(token_times(frames, tubelet), 0, len(feats) - 1)             # (Tv,)
    lo = np.floor(t).astype(int)
    hi = np.minimum(lo + 1, len(feats) - 1)
    a = (t - lo)[:, None]
    return ((1 - a) * feats[lo] + a * feats[hi]).astype(np.float32)          # (Tv, D)


def motion_targets(data_root, ids: list[str], num_frames: int, tubelet: int,
                   frames_by_id: dict | None = None) -> np.ndarray:
    """Normalised 263-feature motion of each clip at its token times: (N, Tv, 263) float32.

    Normalised with the dataset's Mean/Std (HumanML3D layout), so every feature group weighs alike in the loss.
    """
    root = Path(data_root)
    mean, std = D.load_mean_std(root)                     # one loading path: names the file in every error
    out = []
    for cid in ids:
        x = (D.load_motion(root / "new_joint_vecs" / f"{cid}.npy") - mean) / std
        # 263-features lose one frame (T-1 rows for T joint frames); render frame indices refer to joints.
        out.append(resample_to_tokens(x, num_frames, tubelet, (frames_by_id or {}).get(cid)))
    return np.stack(out)


def render_frames(render_root) -> dict:
    """{ID: rendered motion-frame indices} from a render manifest ({} when the manifest lacks them)."""
    path = Path(render_root) / "manifest.json"
    if not path.is_file():
        return {}
    clips = json.loads(path.read_text()).get("clips", {})
    return {k: v["frames"] for k, v in clips.items() if isinstance(v, dict) and "frames" in v}


def read_split(data_root, name: str) -> list[str]:
    return D.read_split(data_root, name)


def clip_actions(data_root, ids: list[str]) -> list[str]:
    """First action label of each clip from the generator's metadata.json ("?" where unknown)."""
    path = Path(data_root) / "metadata.json"
    clips = json.loads(path.read_text()).get("clips", {}) if path.is_file() else {}
    return [(clips.get(c, {}).get("actions") or ["?"])[0] for c in ids]
