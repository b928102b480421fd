"""Looking at motion: 3-D stick-figure animations, keyframe strips, small-multiple galleries and the
263-feature layout, all in matplotlib.

Joints come as (T, 22, 3) in HumanML3D axes (Y up, facing +Z at frame 0, left = +X). Plots use matplotlib's
Z-up 3-D axes through the proper rotation (x, y, z) -> (x, -z, y), so left stays left (no mirror image).
Colours: left limbs red, right limbs blue (as on the rendered body), spine and head black; the root's path is drawn on the ground.

    anim = viz.animate(joints, caption="a person walks forward")   # FuncAnimation
    viz.show(anim)                                                 # inline HTML in a notebook
    viz.save(anim, "figures/walk.gif")                             # or .mp4 (imageio-ffmpeg), atomically
    viz.body_animation(joints, caption)        # the skinned body (render/preview.py), beside the stick figure
    player.write_html(joints, "walk.html", caption)                # a page that plays it in any browser

Animations are kept light on purpose (at most `max_frames` frames, low dpi) so a notebook full of them still
runs in about a minute. Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Sequence

import matplotlib
import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from . import bvh, player, synth
from . import io as mio
from . import skeleton as sk
from .config import check_option
from .dataset import read_captions
from .features import FEATURE_GROUPS, N_FEATURES, check_features
from .io import load_npy
from .motion_files import FORMATS, check_writable, read_motion
from .render.preview import PREVIEW_RESOLUTION, PREVIEW_VIEWS, BodyPreview
from .render.renderer import HeadlessGLError, headless

LEFT, RIGHT, SPINE = "#d62728", "#1f5fbf", "#222222"   # as on the rendered body: left red, right blue
# KINEMATIC_CHAIN order: right leg, left leg, spine + head, right arm, left arm
CHAIN_COLORS = (RIGHT, LEFT, SPINE, RIGHT, LEFT)
FPS = 20   # HumanML3D
ZOOM = 1.15  # 3-D axes leave wide margins; this fills the panel without cutting the floor

FEATURE_DESCRIPTIONS = {
    "root_rot_vel": "root angular velocity about Y (per frame)",
    "root_lin_vel": "root linear velocity on XZ, in the root's own frame",
    "root_height": "root (pelvis) height above the floor",
    "ric": "21 joints' positions relative to the root on XZ, facing +Z",
    "rot6d": "21 joints' local rotations, continuous 6D",
    "local_vel": "22 joints' velocities in the root frame",
    "foot_contact": "foot contacts: left ankle, left toe, right ankle, right toe",
}


def _check(joints, name: str = "joints") -> np.ndarray:
    """(T, 22, 3) numpy or torch (a model's output, on any device) -> float64 numpy, or a clear error."""
    if hasattr(joints, "detach"):
        joints = joints.detach().cpu().numpy()
    j = np.asarray(joints, dtype=np.float64)
    sk.check_joints(j, name)
    if j.ndim != 3 or len(j) < 1:
        raise ValueError(f"{name}: expected one motion of shape (T, 22, 3) with T >= 1, got {j.shape}")
    return j


def _to_plot(j: np.ndarray) -> np.ndarray:
    """HumanML3D (x, y, z), Y up -> matplotlib (x, -z, y), Z up (a rotation, not a mirror)."""
    return np.stack([j[..., 0], -j[..., 2], j[..., 1]], axis=-1)


def _frame_indices(T: int, max_frames: int | None, fps: float) -> tuple[np.ndarray, float]:
    """Evenly strided frames (at most max_frames) and the playback fps that keeps real time."""
    if max_frames is not None and max_frames < 0:
        raise ValueError(f"max_frames={max_frames}: expected >= 1 (or 0 / None for every frame)")
    stride = 1 if not max_frames or T <= max_frames else int(np.ceil(T / max_frames))
    return np.arange(0, T, stride), fps / stride


def floor_radius(joints: np.ndarray) -> float:
    """Half the side of the floor square that holds the whole motion (at least 0.8 m)."""
    extent = float(np.ptp(np.asarray(joints)[..., [0, 2]].reshape(-1, 2), axis=0).max()) / 2
    return max(0.8, extent + 0.2)


class _Stick:
    """One stick figure inside one 3-D axes: bones per chain, ground square, root path, moving root marker."""

    def __init__(self, ax, joints: np.ndarray, caption: str = "", radius: float | None = None,
                 title_width: int = 38, fontsize: float = 8):
        self.ax, self.p = ax, _to_plot(joints)                                  # (T, 22, 3) plot axes
        root = self.p[:, 0, :2]
        centre = (root.min(0) + root.max(0)) / 2
        r = radius if radius is not None else floor_radius(joints)
        top = max(float(self.p[..., 2].max()) + 0.05, 1.8)
        ax.set_xlim(centre[0] - r, centre[0] + r)
        ax.set_ylim(centre[1] - r, centre[1] + r)
        ax.set_zlim(0, top)
        ax.set_box_aspect((2 * r, 2 * r, top), zoom=ZOOM)                     # metres are metres on every axis
        ax.set_axis_off()
        ax.computed_zorder = False                                              # floor below, bones on top
        ax.view_init(elev=20, azim=-60)
        x0, x1, y0, y1 = centre[0] - r, centre[0] + r, centre[1] - r, centre[1] + r
        ax.add_collection3d(Poly3DCollection([[(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)]],
                                             facecolor="#e8e8e8", edgecolor="#bbbbbb", linewidth=0.5, zorder=0))
        ax.plot(root[:, 0], root[:, 1], np.zeros(len(root)), color="#888888", lw=1.0, zorder=1)   # the root's path
        self.marker, = ax.plot([root[0, 0]], [root[0, 1]], [0.0], "o", color="#555555", ms=3, zorder=2)
        self.lines = [ax.plot([], [], [], color=c, lw=2.0, solid_capstyle="round", zorder=3)[0] for c in CHAIN_COLORS]
        if caption:
            ax.set_title("\n".join(textwrap.wrap(caption, title_width, max_lines=3, placeholder=" ...")),
                         fontsize=fontsize)
        self.update(0)

    def update(self, t: int) -> list:
        t = min(t, len(self.p) - 1)                                             # shorter clips hold their last pose
        for line, chain in zip(self.lines, sk.KINEMATIC_CHAIN):
            pts = self.p[t, list(chain)]
            line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        self.marker.set_data_3d([self.p[t, 0, 0]], [self.p[t, 0, 1]], [0.0])
        return self.lines + [self.marker]


def _figure(figsize, dpi) -> Figure:
    fig = Figure(figsize=figsize, dpi=dpi)         # not registered with pyplot: no stray static copy inline
    FigureCanvasAgg(fig)
    return fig


def _gallery_inputs(name: str, motions: Sequence, captions: Sequence[str] | None) -> tuple[list, list[str]]:
    """A gallery's checked motions (T_i, 22, 3) and one caption each ("" when none are given)."""
    if len(motions) == 0:
        raise ValueError(f"{name}: expected at least one motion of shape (T, 22, 3), got none")
    motions = [_check(m, f"motions[{i}]") for i, m in enumerate(motions)]
    captions = list(captions) if captions is not None else [""] * len(motions)
    if len(captions) != len(motions):
        raise ValueError(f"{name}: got {len(motions)} motions but {len(captions)} captions")
    return motions, captions


def gallery(motions: Sequence, captions: Sequence[str] | None = None, ncols: int = 4, fps: float = FPS,
            max_frames: int | None = 40, panel: float = 2.4, dpi: int = 60) -> FuncAnimation:
    """Small multiples: several motions animated side by side in one figure (synchronised, real time).

    motions: list of (T_i, 22, 3); captions: one title per motion. Clips shorter than the longest hold their
    last pose. Returns a FuncAnimation (`show` / `save` it).
    """
    motions, captions = _gallery_inputs("gallery", motions, captions)
    ncols = min(ncols, len(motions))
    nrows = int(np.ceil(len(motions) / ncols))
    width, fontsize = int(10 * panel) + 8, 8
    n_lines = max(len(textwrap.wrap(c, width, max_lines=3)) for c in captions)
    title_h = n_lines * fontsize * 1.4 / 72 + 0.05                          # inches above each panel
    fig = _figure((panel * ncols, nrows * (panel + title_h)), dpi)
    radius = max(floor_radius(m) for m in motions)          # one scale for all panels: sizes compare
    sticks = [_Stick(fig.add_subplot(nrows, ncols, i + 1, projection="3d"), m, c, radius=radius,
                     title_width=width, fontsize=fontsize)
              for i, (m, c) in enumerate(zip(motions, captions))]
    fig.subplots_adjust(left=0, right=1, bottom=0, top=1 - title_h / (nrows * (panel + title_h)), wspace=0,
                        hspace=title_h / panel)
    frames, play_fps = _frame_indices(max(len(m) for m in motions), max_frames, fps)
    anim = FuncAnimation(fig, lambda t: [a for s in sticks for a in s.update(int(t))], frames=frames,
                         interval=1000.0 / play_fps, blit=False)
    anim.fps, anim.n_frames = play_fps, len(frames)    # remembered for `save`
    return anim


def animate(joints, caption: str = "", fps: float = FPS, max_frames: int | None = 60, size: float = 3.6,
            dpi: int = 72) -> FuncAnimation:
    """A 3-D stick-figure animation of one motion (T, 22, 3), titled with its caption.

    At most `max_frames` frames are drawn (strided, playback fps lowered to keep real time).
    """
    return gallery([joints], [caption], ncols=1, fps=fps, max_frames=max_frames, panel=size, dpi=dpi)


def body_animation(joints, caption: str = "", fps: float = FPS, max_frames: int | None = 60,
                   beside_stick: bool = True, resolution: int = PREVIEW_RESOLUTION, views=PREVIEW_VIEWS,
                   size: float = 3.0, dpi: int = 72, preview: BodyPreview | None = None) -> FuncAnimation:
    """One motion (T, 22, 3) on the skinned body (render/preview.py: the render stage's body, skinning and
    headless renderer; `views` side by side), beside its stick figure unless beside_stick=False, titled with
    the caption. At most `max_frames` frames (strided, real time kept). Needs headless OpenGL (EGL)."""
    j = _check(joints)
    frames, play_fps = _frame_indices(len(j), max_frames, fps)
    if preview is None:
        with BodyPreview(resolution, views) as p:
            images = p.frames(j, frames)
    else:
        images = preview.frames(j, frames)
    aspect = images.shape[2] / images.shape[1]                       # the views side by side
    width = size * aspect + (size if beside_stick else 0.0)
    n_lines = len(textwrap.wrap(caption, int(9 * width), max_lines=3)) if caption else 0
    title_h = n_lines * 9 * 1.4 / 72 + 0.05
    fig = _figure((width, size + title_h), dpi)
    top = size / (size + title_h)
    stick = None
    if beside_stick:
        stick = _Stick(fig.add_axes([0, 0, size / width, top], projection="3d"), j)
    ax = fig.add_axes([(size if beside_stick else 0.0) / width, 0, size * aspect / width, top])
    ax.set_axis_off()
    img = ax.imshow(images[0], interpolation="nearest")
    for i, v in enumerate(views):                                     # which camera each view is
        ax.text((i + 0.5) / len(views), 0.98, v, transform=ax.transAxes, ha="center", va="top", fontsize=7,
                color="#dddddd")
    if caption:
        fig.suptitle("\n".join(textwrap.wrap(caption, int(9 * width), max_lines=3, placeholder=" ...")),
                     fontsize=9, y=1 - 0.02 / (size + title_h))

    def update(k):
        img.set_data(images[int(k)])
        out = [img]
        if stick is not None:
            out += stick.update(int(frames[int(k)]))
        return out

    anim = FuncAnimation(fig, update, frames=np.arange(len(frames)), interval=1000.0 / play_fps, blit=False)
    anim.fps, anim.n_frames = play_fps, len(frames)
    return anim


def body_gallery(motions: Sequence, captions: Sequence[str] | None = None, ncols: int = 4, fps: float = FPS,
                 max_frames: int | None = 40, resolution: int = 96, views=("east",), panel: float = 1.8,
                 dpi: int = 60, fontsize: float = 7) -> FuncAnimation:
    """Small multiples on the skinned body: several motions side by side in one animation, like `gallery`
    (synchronised, real time, shorter clips hold their last pose), each drawn by one headless renderer."""
    motions, captions = _gallery_inputs("body_gallery", motions, captions)
    frames, play_fps = _frame_indices(max(len(m) for m in motions), max_frames, fps)
    with BodyPreview(resolution, views) as p:
        clips = [p.frames(m, np.minimum(frames, len(m) - 1)) for m in motions]
    ncols = min(ncols, len(motions))
    nrows = int(np.ceil(len(motions) / ncols))
    aspect = clips[0].shape[2] / clips[0].shape[1]
    pw = panel * aspect
    width = int(10 * pw) + 6
    n_lines = max(len(textwrap.wrap(c, width, max_lines=3)) for c in captions) if any(captions) else 0
    title_h = n_lines * fontsize * 1.4 / 72 + 0.05
    fig = _figure((pw * ncols, nrows * (panel + title_h)), dpi)
    H = nrows * (panel + title_h)
    images = []
    for i, (clip, cap) in enumerate(zip(clips, captions)):
        r, c = divmod(i, ncols)
        ax = fig.add_axes([c / ncols, 1 - (r * (panel + title_h) + title_h + panel) / H, 1 / ncols, panel / H])
        ax.set_axis_off()
        images.append(ax.imshow(clip[0], interpolation="nearest"))
        if cap:
            ax.set_title("\n".join(textwrap.wrap(cap, width, max_lines=3, placeholder=" ...")), fontsize=fontsize)

    def update(k):
        for im, clip in zip(images, clips):
            im.set_data(clip[int(k)])
        return images

    anim = FuncAnimation(fig, update, frames=np.arange(len(frames)), interval=1000.0 / play_fps, blit=False)
    anim.fps, anim.n_frames = play_fps, len(frames)
    return anim


def show(anim: FuncAnimation):
    """Inline HTML player for a notebook (frames embedded as PNGs)."""
    from IPython.display import HTML
    return HTML(anim.to_jshtml(default_mode="loop"))


def save(anim: FuncAnimation, path: str | os.PathLike, fps: float | None = None) -> Path:
    """Write an animation as .gif (pillow) or .mp4 (ffmpeg from imageio-ffmpeg), atomically. Returns the path."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"save: expected a path ending in .gif or .mp4, got {path}")
    fps = fps if fps is not None else getattr(anim, "fps", FPS)
    if suffix == ".mp4":
        import imageio_ffmpeg
        matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        writer = "ffmpeg"
    else:
        writer = "pillow"
    with mio.atomic_path(path) as tmp:
        anim.save(tmp, writer=writer, fps=fps)
    return path


def keyframes(joints, n: int = 6, caption: str = "", fps: float = FPS, panel: float = 1.8,
              dpi: int = 100) -> Figure:
    """A strip of n evenly spaced poses side by side (each panel centred on its pose), for figures."""
    j = _check(joints)
    if n < 1:
        raise ValueError(f"keyframes: expected n >= 1 poses, got {n}")
    idx = np.linspace(0, len(j) - 1, min(n, len(j))).round().astype(int)
    fig = _figure((panel * len(idx), panel * 1.25), dpi)
    for k, t in enumerate(idx):
        ax = fig.add_subplot(1, len(idx), k + 1, projection="3d")
        pose = j[t:t + 1].copy()
        trail = j[: t + 1].copy()
        shift = pose[0, 0] * np.array([1.0, 0.0, 1.0])                        # centre the panel on this pose
        _Stick(ax, pose - shift, radius=0.8)
        path = _to_plot(trail[:, 0] - shift)
        path = path[np.abs(path[:, :2]).max(1) <= 0.8]                         # the part of the path on the floor
        ax.plot(path[:, 0], path[:, 1], np.zeros(len(path)), color="#888888", lw=1.0, zorder=1)
        ax.text2D(0.5, 0.02, f"t = {t / fps:.2f} s", transform=ax.transAxes, ha="center", fontsize=7)
    if caption:
        fig.suptitle(caption, fontsize=9)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.88 if caption else 1, wspace=0)
    return fig


def strobe(ax, joints, n: int = 5, radius: float | None = None, title: str = "", fontsize: float = 7,
           title_width: int = 34) -> None:
    """n evenly spaced poses of one motion drawn in one 3-D axes where they stand (early poses faint, the last
    one solid), over the floor and the root's path: a still picture of where a motion goes and what it does."""
    j = _check(joints)
    idx = np.linspace(0, len(j) - 1, min(n, len(j))).round().astype(int)
    stick = _Stick(ax, j, title, radius=radius, title_width=title_width, fontsize=fontsize)
    for line in stick.lines:
        line.remove()
    stick.marker.remove()
    p = stick.p
    for k, t in enumerate(idx):
        alpha = 0.25 + 0.75 * (k + 1) / len(idx)
        for chain, c in zip(sk.KINEMATIC_CHAIN, CHAIN_COLORS):
            pts = p[t, list(chain)]
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=c, lw=1.4, alpha=alpha, solid_capstyle="round", zorder=3)


def strobe_grid(motions: Sequence[Sequence], row_titles: Sequence[str], col_titles: Sequence[str],
                n: int = 5, panel: float = 1.9, dpi: int = 80, notes: Sequence[Sequence[str]] | None = None) -> Figure:
    """A rows x columns grid of `strobe` panels (motions[r][c]), one floor scale per row, rows titled on the
    left and columns on top; notes[r][c] (optional) is printed under each panel."""
    rows, cols = len(motions), len(col_titles)
    if rows != len(row_titles) or any(len(m) != cols for m in motions):
        raise ValueError(f"strobe_grid: expected {len(row_titles)} rows of {cols} motions, got "
                         f"{[len(m) for m in motions]}")
    label_w = 2.2
    fig = _figure((label_w + panel * cols, panel * rows + 0.4), dpi)
    for r in range(rows):
        radius = max(floor_radius(_check(m)) for m in motions[r])
        for c in range(cols):
            ax = fig.add_axes([(label_w + c * panel) / (label_w + panel * cols), 1 - (r + 1) * panel /
                               (panel * rows + 0.4) - 0.4 / (panel * rows + 0.4), panel / (label_w + panel * cols),
                               panel / (panel * rows + 0.4)], projection="3d")
            strobe(ax, motions[r][c], n=n, radius=radius)
            if notes is not None and notes[r][c]:
                ax.text2D(0.5, 0.0, notes[r][c], transform=ax.transAxes, ha="center", fontsize=6.5)
        y = 1 - (r + 0.5) * panel / (panel * rows + 0.4) - 0.4 / (panel * rows + 0.4)
        fig.text(0.005, y, "\n".join(textwrap.wrap(row_titles[r], 30, max_lines=3, placeholder=" ...")),
                 fontsize=7.5, va="center", ha="left")
    for c, t in enumerate(col_titles):
        fig.text((label_w + (c + 0.5) * panel) / (label_w + panel * cols), 1 - 0.2 / (panel * rows + 0.4), t,
                 fontsize=9, ha="center", va="center", weight="bold")
    return fig


def pose_figure(pose=None, title: str = "", size: float = 3.6, dpi: int = 90) -> Figure:
    """One pose (22, 3) seen from the front, each joint labelled with its index (names: skeleton.JOINT_NAMES).

    Default pose: the uniform skeleton's rest pose (bones along skeleton.RAW_OFFSETS).
    """
    p = sk.rest_pose() if pose is None else _check(pose[None])[0]
    p = p - p[0] * np.array([1.0, 0.0, 1.0])
    fig = _figure((size, size * 1.15), dpi)
    ax = fig.add_subplot(projection="3d")
    _Stick(ax, p[None], caption=title, radius=0.55)
    ax.view_init(elev=5, azim=-90)
    q = _to_plot(p)
    for i, (x, y, z) in enumerate(q):
        side = 1 if i in sk.LEFT_JOINTS else -1 if i in sk.RIGHT_JOINTS else 1
        ax.text(x + 0.05 * side, y, z, str(i), fontsize=7, ha="left" if side > 0 else "right", va="center", zorder=4)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92 if title else 1)
    return fig


def feature_table() -> list[tuple[str, int, int, int, str]]:
    """Rows (name, start, stop, dims, meaning) of the 263-dim layout, from features.FEATURE_GROUPS."""
    return [(name, sl.start, sl.stop, sl.stop - sl.start, FEATURE_DESCRIPTIONS.get(name, ""))
            for name, sl in FEATURE_GROUPS.items()]


def feature_table_markdown() -> str:
    rows = ["| group | slice | dims | content |", "|---|---|---|---|"]
    rows += [f"| `{n}` | [{a}:{b}] | {d} | {m} |" for n, a, b, d, m in feature_table()]
    return "\n".join(rows)


def feature_layout(feats, mean=None, std=None, fps: float = FPS, title: str = "", dpi: int = 80) -> Figure:
    """Each slice of the 263 features over time: lines for the small groups, heat maps for the large ones.

    feats: (T, 263). With mean/std (263,) the heat maps show normalised values (z-scores).
    """
    f = np.asarray(feats, dtype=np.float64)
    check_features(f)
    if f.ndim != 2:
        raise ValueError(f"feature_layout: expected one clip of shape (T, {N_FEATURES}), got {f.shape}")
    if mean is not None and std is not None:
        f = (f - np.asarray(mean)) / np.asarray(std)
    groups = list(FEATURE_GROUPS.items())
    heights = [1.0 if sl.stop - sl.start <= 4 else 1.8 for _, sl in groups]
    fig = _figure((9, 1.0 * sum(heights) + 0.6), dpi)
    axes = fig.subplots(len(groups), 1, sharex=True, gridspec_kw=dict(height_ratios=heights))
    t = np.arange(len(f)) / fps
    for ax, (name, sl), h in zip(axes, groups, heights):
        block = f[:, sl]
        if block.shape[1] <= 4:
            for d in range(block.shape[1]):
                ax.plot(t, block[:, d], lw=1, label=f"[{sl.start + d}]")
            ax.legend(fontsize=6, loc="upper right", ncols=4, frameon=False)
        else:
            lim = np.percentile(np.abs(block), 99) or 1.0
            ax.imshow(block.T, aspect="auto", cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest",
                      extent=(t[0], t[-1] if len(t) > 1 else 1.0 / fps, sl.stop - 0.5, sl.start - 0.5))
        ax.set_ylabel(f"{name}\n[{sl.start}:{sl.stop}]", fontsize=7, rotation=0, ha="right", va="center")
        ax.tick_params(labelsize=6)
    axes[-1].set_xlabel("time (s)", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.16, right=0.98, top=0.95 if title else 0.98, bottom=0.08, hspace=0.25)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int | None = None) -> Path:
    """Write a static figure (png, pdf, svg) atomically."""
    with mio.atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    return Path(path)


# ------------------------------------------------------------------------------------------- CLI: `show`
def add_arguments(parser) -> None:
    parser.description = ("Export one clip of a HumanML3D-layout folder, or a file `generate` wrote (.npy, .npz, .bvh, "
                          ".gif, .mp4), as an animation, a page that plays it in a browser, a keyframe strip or BVH.")
    parser.add_argument("clip_id", help="clip ID (e.g. 000001 or M000001), or the path of a generated file")
    parser.add_argument("--out", required=True, help="output file: .gif or .mp4 (animation), .html (a self-contained "
                        "page that plays it in a browser, player.py), .png (keyframes), .bvh")
    parser.add_argument("--profile", default="smoke", help="which embedded data set to read (default smoke)")
    parser.add_argument("--root", default="", help="a HumanML3D-layout folder to read instead (e.g. a real one)")
    parser.add_argument("--index", type=int, default=0, help="which clip of a multi-clip .npz (default 0)")
    parser.add_argument("--max-frames", type=int, default=120, help="animation frames at most (strided)")
    parser.add_argument("--body", choices=BODIES, default="stick",
                        help=".gif/.mp4: the stick figure (default) or the skinned body beside it (headless OpenGL)")


SHOW_FORMATS = (".gif", ".mp4", ".png", ".bvh", ".html")
BODIES = ("stick", "skinned")     # what a .gif / .mp4 draws: the stick figure, or the skinned body beside it


def check_body(body: str, out: Path, flag: str = "--out") -> None:
    """A one-line error now (before any work) when --body skinned cannot be honoured: an output that is not an
    animation, or no headless OpenGL on this machine."""
    if body not in BODIES:
        raise ValueError(f"--body {body}: expected one of {', '.join(BODIES)}")
    if body == "skinned":
        if out.suffix.lower() not in (".gif", ".mp4"):
            raise ValueError(f"--body skinned: draws .gif or .mp4 animations only, got {flag} {out}")
        try:
            headless("egl")
        except HeadlessGLError as e:
            raise ValueError(f"--body skinned: {e}") from None


def run(args) -> int:
    out = Path(args.out)
    kind = out.suffix.lower()
    if kind not in SHOW_FORMATS:
        raise ValueError(f"--out: expected a file ending in {', '.join(SHOW_FORMATS)}, got {out}")
    check_option("--max-frames", args.max_frames, 1)
    check_option("--index", args.index, 0)
    check_writable(out)
    check_body(args.body, out)
    source = Path(args.clip_id)
    if source.is_file() and source.suffix.lower() not in FORMATS:       # named at once, before any data is built
        raise ValueError(f"{source}: not a motion file (its extension is {source.suffix or '(none)'!r}); expected "
                         f"a file `generate` writes ({', '.join(FORMATS)}) or a clip ID of the dataset")
    if source.suffix.lower() in FORMATS and not args.root:             # a file that `generate` wrote
        joints, caption = read_motion(source, args.index)
        caption = caption or source.name
        name = str(source)
    else:
        if args.root:
            root = Path(args.root)
        else:
            root = synth.ensure_dataset(args.profile)
        joints = load_npy(root / "new_joints" / f"{args.clip_id}.npy")             # (T, 22, 3)
        caps = root / "texts" / f"{args.clip_id}.txt"
        caption = read_captions(caps)[0].text if caps.is_file() else args.clip_id
        name = args.clip_id
    if kind == ".bvh":
        bvh.write_bvh(out, joints)
    elif kind == ".png":
        save_figure(keyframes(joints, caption=caption), out)
    elif kind == ".html":
        player.write_html(joints, out, caption)
    elif args.body == "skinned":
        save(body_animation(joints, caption, max_frames=args.max_frames), out)
    else:
        save(animate(joints, caption, max_frames=args.max_frames), out)
    print(f"{name} ({len(joints)} frames, '{caption}') -> {out}")
    return 0
