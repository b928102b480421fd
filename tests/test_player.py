"""The HTML player (player.py): one self-contained page that embeds the motion, written by `generate --out
x.html` and `show FILE --out x.html`, and that headless Chromium (Debian's package) draws and plays."""
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from motionduet_lite import cli, config, player, viz
from motionduet_lite import skeleton as sk
from motionduet_lite.io import save_npy
from motionduet_lite.pipeline import MotionDuetPipeline

CHROMIUM = Path("/usr/bin/chromium")
needs_chromium = pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is not installed (Debian "
                                    "package `chromium`; scripts/setup.sh installs it)")


def walking(T=40):
    """The rest pose walking forward (+Z) with the arms swinging."""
    j = np.repeat(sk.rest_pose()[None], T, axis=0)
    t = np.arange(T) / 20.0
    j[:, :, 2] += 1.2 * t[:, None]
    j[:, [18, 20], 2] += 0.2 * np.sin(2 * np.pi * t)[:, None]
    j[:, [19, 21], 2] -= 0.2 * np.sin(2 * np.pi * t)[:, None]
    return j


def embedded(page: str) -> dict:
    m = re.search(r'<script id="motion" type="application/json">(.*?)</script>', page, re.S)
    assert m, "the page embeds no motion"
    return json.loads(m.group(1))


def test_page_is_self_contained_and_holds_the_motion(tmp_path):
    j = walking(30)
    path = player.write_html(j, tmp_path / "walk.html", caption='a person walks </script><b>"forward"</b>')
    page = path.read_text()
    assert list(tmp_path.iterdir()) == [path]                                   # no temporary file left
    assert not re.search(r"https?://|\bsrc\s*=|<link\b|@import|url\(", page)    # nothing fetched from anywhere
    data = embedded(page)                                                       # the caption cannot end the script
    assert data["caption"] == 'a person walks </script><b>"forward"</b>' and data["frames"] == 30
    assert data["fps"] == 20 and len(data["bones"]) == sum(len(c) - 1 for c in sk.KINEMATIC_CHAIN) == 21
    back = np.asarray(data["mm"], np.float64).reshape(30, 22, 3) / 1000
    np.testing.assert_allclose(back, j, atol=5e-4)                              # millimetres
    assert "<title>a person walks &lt;/script&gt;" in page
    assert player.CHAIN_COLORS == viz.CHAIN_COLORS                              # the colours of every figure


def test_bad_motions_are_refused_clearly(tmp_path):
    with pytest.raises(ValueError, match=r"joints"):
        player.write_html(np.zeros((5, 21, 3)), tmp_path / "x.html")
    bad = walking(5)
    bad[2, 3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        player.write_html(bad, tmp_path / "x.html")
    assert not list(tmp_path.iterdir())


def test_show_and_generate_write_the_page(tmp_path):
    save_npy(tmp_path / "walk.npy", walking(24).astype(np.float32))
    assert cli.main(["show", str(tmp_path / "walk.npy"), "--out", str(tmp_path / "walk.html")]) == 0
    assert embedded((tmp_path / "walk.html").read_text())["frames"] == 24
    torch.manual_seed(0)
    cfg = config.load("smoke", {"text": {"name": "hash"}})
    mean, std = np.linspace(-0.1, 0.1, 263).astype(np.float32), np.full(263, 0.05, np.float32)
    MotionDuetPipeline.from_config(cfg, mean, std).save_pretrained(tmp_path / "pipe")
    out = tmp_path / "gen.html"
    assert cli.main(["generate", "--weights", str(tmp_path / "pipe"), "--text", "a person waves", "--length", "16",
                     "--steps", "2", "--out", str(out)]) == 0
    data = embedded(out.read_text())
    side = json.loads((tmp_path / "gen.html.json").read_text())
    assert data["frames"] == 16 and data["caption"] == "a person waves" and side["lengths"] == [16]
    assert "browser" in side["format"]


def _chromium(tmp_path, url: str, *args) -> subprocess.CompletedProcess:
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}"]
    r = subprocess.run([str(CHROMIUM), *flags, *args, url], capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


@needs_chromium
def test_chromium_draws_the_figure_and_plays_it(tmp_path):
    page = player.write_html(walking(60), tmp_path / "walk.html", caption="a person walks forward")
    url = page.resolve().as_uri()
    # the page's own record of what it drew: the frame after 1.2 s of (virtual) time, the draws, the figure's box
    dom = _chromium(tmp_path, url, "--virtual-time-budget=1200", "--dump-dom").stdout
    canvas = re.search(r"<canvas[^>]*>", dom).group(0)
    attrs = dict(re.findall(r'data-(\w+)="([^"]*)"', canvas))
    assert int(attrs["frame"]) >= 5 and int(attrs["draws"]) >= 5, canvas        # it started at frame 0 and plays
    x0, y0, x1, y1 = (int(v) for v in attrs["box"].split())
    assert 0 <= x0 < x1 <= 720 and 0 <= y0 < y1 <= 480 and y1 - y0 > 100, canvas   # a standing figure, in view
    assert "a person walks forward" in dom and "20 fps" in dom
    # paused at frame 12, it stays there
    dom = _chromium(tmp_path, url + "#frame=12&paused", "--virtual-time-budget=800", "--dump-dom").stdout
    assert 'data-frame="12"' in dom
    # the pixels: bones in the left (red) and right (blue) colours on the canvas
    shot = tmp_path / "shot.png"
    _chromium(tmp_path, url, "--virtual-time-budget=600", "--window-size=800,640", f"--screenshot={shot}")
    rgb = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    for colour in (player.LEFT, player.RIGHT):
        want = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
        near = (np.abs(rgb - want).sum(-1) < 40).sum()
        assert near > 150, f"{near} pixels of {colour}: the figure was not drawn"
    background = np.array([int(player.BACKGROUND[k:k + 2], 16) for k in (1, 3, 5)])
    assert (np.abs(rgb - background).sum(-1) < 6).mean() > 0.5                   # mostly the page's background


def test_chromium_is_named_in_setup():
    setup = (Path(__file__).resolve().parents[1] / "scripts" / "setup.sh").read_text()
    pkgs = re.search(r'APT_PKGS="([^"]*)"', setup).group(1).split()
    assert "chromium" in pkgs
