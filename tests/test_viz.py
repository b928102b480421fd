import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from PIL import Image

from motionduet_lite import features, viz
from motionduet_lite import skeleton as sk


def swaying(T=30):
    """Rest pose walking forward (+Z) with the arms swinging: cheap, deterministic, non-trivial."""
    j = np.repeat(sk.rest_pose()[None], T, axis=0)
    t = np.arange(T) / 20.0
    j[:, :, 2] += 1.2 * t[:, None]
    j[:, [18, 20], 2] += 0.2 * np.sin(2 * np.pi * t)[:, None]
    j[:, [19, 21], 2] -= 0.2 * np.sin(2 * np.pi * t)[:, None]
    return j


def test_plot_axes_are_a_rotation_not_a_mirror():
    m = viz._to_plot(np.eye(3))              # rows: images of x, y, z
    assert np.linalg.det(m) == pytest.approx(1.0)
    assert tuple(m[1]) == (0.0, 0.0, 1.0)    # HumanML3D's up (Y) is matplotlib's up (Z)


def test_gif_has_the_right_frame_count(tmp_path):
    anim = viz.animate(swaying(30), caption="a person walks forward swinging the arms", max_frames=None, dpi=40)
    path = viz.save(anim, tmp_path / "walk.gif")
    assert path.stat().st_size > 1000
    with Image.open(path) as im:
        assert im.n_frames == 30
        assert im.size[0] > 50
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(15)
        middle = np.asarray(im.convert("RGB"))
    assert np.abs(first.astype(int) - middle).sum() > 0        # the figure moves
    assert list(tmp_path.iterdir()) == [path]                   # no temporary file left behind


def test_long_clips_are_strided_to_max_frames(tmp_path):
    anim = viz.animate(swaying(100), max_frames=25, dpi=30)
    assert anim.n_frames == 25 and anim.fps == pytest.approx(5.0)   # stride 4 at 20 fps keeps real time
    with Image.open(viz.save(anim, tmp_path / "long.gif")) as im:
        assert im.n_frames == 25


def test_gallery_and_mp4(tmp_path):
    clips = [swaying(20), swaying(12)]
    import torch
    clips[1] = torch.from_numpy(clips[1]).requires_grad_(True)   # a model's output works as it is
    anim = viz.gallery(clips, ["long one", "short one"], ncols=2, dpi=30)
    assert anim.n_frames == 20                                   # the longest clip sets the length
    path = viz.save(anim, tmp_path / "gallery.mp4")
    assert path.stat().st_size > 1000 and path.read_bytes()[4:8] == b"ftyp"


def test_static_figures(tmp_path):
    j = swaying(40)
    fig = viz.keyframes(j, n=4, caption="keyframes")
    assert len(fig.axes) == 4
    fig = viz.pose_figure(j[0], title="frame 0")
    assert len(fig.axes[0].texts) == 22                          # every joint labelled
    feats = features.joints_to_features(j, uniform=False)
    fig = viz.feature_layout(feats, title="layout")
    assert len(fig.axes) == len(features.FEATURE_GROUPS)
    path = viz.save_figure(fig, tmp_path / "layout.png")
    assert Image.open(path).size[0] > 300
    rows = viz.feature_table()
    assert sum(r[3] for r in rows) == features.N_FEATURES and rows[-1][2] == features.N_FEATURES
    assert "| `ric` | [4:67] | 63 |" in viz.feature_table_markdown()


def test_bad_inputs(tmp_path):
    j = swaying(10)
    with pytest.raises(ValueError, match=r"\(\.\.\., 22, 3\)"):
        viz.animate(j[:, :20])
    nan = j.copy()
    nan[3, 3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        viz.animate(nan)
    with pytest.raises(ValueError, match=r"\(T, 22, 3\)"):
        viz.keyframes(j[None])
    with pytest.raises(ValueError, match="at least one motion"):
        viz.gallery([])
    with pytest.raises(ValueError, match="captions"):
        viz.gallery([j, j], ["only one"])
    anim = viz.animate(j, dpi=20)
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        viz.save(anim, tmp_path / "x.avi")
    assert not list(tmp_path.iterdir())
    viz.save(anim, tmp_path / "x.gif")          # the same animation still saves under a good name
    with pytest.raises(ValueError, match="263"):
        viz.feature_layout(np.zeros((10, 262)))


def test_show_command_exports_a_clip(tmp_path):
    from motionduet_lite import cli
    from motionduet_lite.io import save_npy
    save_npy(tmp_path / "new_joints" / "000007.npy", swaying(24).astype(np.float32))
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "000007.txt").write_text("a person walks.#a/DET person/NOUN walk/VERB#0.0#0.0\n")
    for name in ("walk.gif", "walk.png", "walk.bvh"):
        assert cli.main(["show", "000007", "--root", str(tmp_path), "--out", str(tmp_path / name)]) == 0
        assert (tmp_path / name).stat().st_size > 500
    assert cli.main(["show", "000007", "--root", str(tmp_path), "--out", str(tmp_path / "walk.avi")]) == 2
    assert cli.main(["show", "404", "--root", str(tmp_path), "--out", str(tmp_path / "x.gif")]) == 2


def test_strobe_grid_draws_every_pose_where_it_stands(tmp_path):
    a, b = swaying(30), swaying(10)
    fig = viz.strobe_grid([[a, b], [b, a]], ["first row", "second row"], ["one", "two"], n=4,
                          notes=[["1/1 checks", ""], ["", "0/1 checks"]])
    axes = fig.axes
    assert len(axes) == 4
    # 4 poses x 5 chains plus the root's path in each panel; a 10-frame clip still gets 4 poses
    assert all(len(ax.lines) == 4 * 5 + 1 for ax in axes)
    assert [t.get_text() for t in axes[0].texts] == ["1/1 checks"]
    first = axes[0].lines[1].get_data_3d()
    last = axes[0].lines[-1].get_data_3d()
    assert np.ptp(np.concatenate([first[1], last[1]])) > 0.5        # the walk moves the figure along -z (plot y)
    assert viz.save_figure(fig, tmp_path / "g.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="rows of 2 motions"):
        viz.strobe_grid([[a]], ["only"], ["one", "two"])
