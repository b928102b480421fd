"""A motion you can open anywhere: one self-contained HTML file that plays a motion in any browser.

    player.write_html(joints (T, 22, 3), "walk.html", caption="a person walks forward")
    motionduet-lite generate ... --out walk.html          # or: motionduet-lite show walk.bvh --out walk.html

The file needs nothing else: no network, no external script, style or font. The joint positions are embedded
as JSON (millimetres, whole numbers), and a small player written in plain JavaScript draws them on a <canvas>:
a perspective view of the 22-joint skeleton (the bones of skeleton.KINEMATIC_CHAIN, left limbs red, right limbs
blue, spine and head dark, as in viz.py and on the rendered body), a ground grid at the lowest joint, the root's
path on the ground, the caption and the frame rate. Controls: play / pause (button or space bar), a time slider
(or the arrow keys, one frame), drag to rotate, the mouse wheel to zoom, double-click to reset the view.

The page states what it shows in the DOM, so a test (or a script) can read it without pixels: the <canvas>
carries data-frame (the frame drawn last), data-draws (how many times it drew) and data-box (the figure's box
in canvas pixels, "x0 y0 x1 y1"). A URL fragment sets the start: walk.html#frame=40&paused&az=90&el=10&zoom=1.5.

Axes: HumanML3D's (Y up, the subject faces +Z at frame 0, its left is +X); the default camera stands in front
of the subject and to its left, 20 degrees above the horizon.
"""
from __future__ import annotations

import html
import json
import os
from pathlib import Path

import numpy as np

from . import io as mio
from . import skeleton as sk

LEFT, RIGHT, SPINE = "#d62728", "#1f5fbf", "#222222"     # viz.py's colours (tests/test_player.py checks)
CHAIN_COLORS = (RIGHT, LEFT, SPINE, RIGHT, LEFT)         # KINEMATIC_CHAIN order: right leg, left leg, spine, arms
BACKGROUND = "#f4f4f2"
FPS = 20   # HumanML3D


def bones() -> list[tuple[int, int, str]]:
    """(parent joint, child joint, colour) for every bone of skeleton.KINEMATIC_CHAIN."""
    return [(a, b, c) for chain, c in zip(sk.KINEMATIC_CHAIN, CHAIN_COLORS) for a, b in zip(chain[:-1], chain[1:])]


def _joints(joints) -> np.ndarray:
    if hasattr(joints, "detach"):
        joints = joints.detach().cpu().numpy()
    j = np.asarray(joints, dtype=np.float64)
    sk.check_joints(j)
    if j.ndim != 3 or len(j) < 1:
        raise ValueError(f"joints: expected one motion of shape (T, 22, 3) with T >= 1, got {j.shape}")
    if not np.isfinite(j).all():
        raise ValueError("joints: contain NaN or infinite values; expected finite positions in metres")
    return j


def motion_json(joints, caption: str = "", fps: float = FPS) -> str:
    """The data the page plays, as JSON: frames, fps, caption, bones and the positions in whole millimetres
    (T * 22 * 3 numbers, frame by frame, joint by joint, x y z). Safe inside a <script> element."""
    j = _joints(joints)
    if not fps > 0:
        raise ValueError(f"fps: expected a frame rate > 0, got {fps}")
    mm = np.round(j * 1000).astype(np.int64).ravel().tolist()
    data = {"frames": len(j), "joints": sk.N_JOINTS, "fps": float(fps), "caption": str(caption),
            "bones": bones(), "mm": mm}
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=True)
    return text.replace("</", "<\\/")           # no "</script>" can end the element early


def html_page(joints, caption: str = "", fps: float = FPS) -> str:
    """The whole HTML page for one motion (T, 22, 3): data, style and player in one string."""
    data = motion_json(joints, caption, fps)
    title = html.escape(caption or "motion", quote=True)
    return (_PAGE.replace("@TITLE@", title).replace("@BACKGROUND@", BACKGROUND)
            .replace("@DATA@", data).replace("@PLAYER@", _PLAYER_JS))


def write_html(joints, path: str | os.PathLike, caption: str = "", fps: float = FPS) -> Path:
    """Write the player page for `joints` (T, 22, 3) to `path` (through a temporary file, then a rename)."""
    path = Path(path)
    mio.atomic_write_bytes(path, html_page(joints, caption, fps).encode("utf-8"))
    return path


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>@TITLE@</title>
<style>
  body { margin: 0; padding: 12px; background: @BACKGROUND@; color: #222; font: 14px/1.4 sans-serif; }
  #caption { margin: 0 0 6px 0; font-size: 17px; font-weight: 600; }
  #view { display: block; background: @BACKGROUND@; border: 1px solid #ccc; cursor: grab; touch-action: none; }
  #bar { display: flex; align-items: center; gap: 10px; margin-top: 6px; width: 720px; }
  #time { flex: 1; }
  #play { width: 70px; }
  #info { font-variant-numeric: tabular-nums; white-space: nowrap; }
  #help { color: #666; font-size: 12px; margin-top: 4px; }
</style>
</head>
<body>
<p id="caption"></p>
<canvas id="view" width="720" height="480" data-frame="-1" data-draws="0" data-box=""></canvas>
<div id="bar">
  <button id="play" type="button">pause</button>
  <input id="time" type="range" min="0" max="0" step="1" value="0" aria-label="frame">
  <span id="info"></span>
</div>
<p id="help">drag: rotate &middot; wheel: zoom &middot; double-click: reset view &middot; space: play/pause
&middot; arrows: one frame</p>
<script id="motion" type="application/json">@DATA@</script>
<script>
@PLAYER@
</script>
</body>
</html>
"""

_PLAYER_JS = r"""
"use strict";
(function () {
  const M = JSON.parse(document.getElementById("motion").textContent);
  const T = M.frames, J = M.joints;
  const P = new Float64Array(M.mm.length);
  for (let i = 0; i < P.length; i++) P[i] = M.mm[i] / 1000;            // metres
  const at = (t, j, c) => P[(t * J + j) * 3 + c];

  // the ground: at the lowest joint; the view looks at the middle of the root's path
  let floor = Infinity, x0 = Infinity, x1 = -Infinity, z0 = Infinity, z1 = -Infinity, top = -Infinity;
  for (let t = 0; t < T; t++) {
    for (let j = 0; j < J; j++) { floor = Math.min(floor, at(t, j, 1)); top = Math.max(top, at(t, j, 1)); }
    x0 = Math.min(x0, at(t, 0, 0)); x1 = Math.max(x1, at(t, 0, 0));
    z0 = Math.min(z0, at(t, 0, 2)); z1 = Math.max(z1, at(t, 0, 2));
  }
  const cx = (x0 + x1) / 2, cz = (z0 + z1) / 2;
  const reach = Math.max(x1 - x0, z1 - z0, 1.0) / 2 + 0.8;            // half the side of the ground grid
  const height = Math.max(top - floor, 1.0);
  const target = [cx, floor + 0.5 * height, cz];
  const home = { az: 35, el: 20, zoom: 1.0 };
  const view = { az: home.az, el: home.el, zoom: home.zoom };
  const baseDist = 1.1 * reach + 1.5 * height;

  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const slider = document.getElementById("time");
  const button = document.getElementById("play");
  const info = document.getElementById("info");
  document.getElementById("caption").textContent = M.caption || "(no caption)";
  slider.max = String(T - 1);

  // start options from the URL fragment: #frame=40&paused&az=90&el=10&zoom=1.5
  const opts = {};
  for (const part of location.hash.replace(/^#/, "").split("&")) {
    if (!part) continue;
    const [k, v] = part.split("=");
    opts[decodeURIComponent(k)] = v === undefined ? "" : decodeURIComponent(v);
  }
  const num = (k, d) => (k in opts && isFinite(parseFloat(opts[k])) ? parseFloat(opts[k]) : d);
  view.az = num("az", view.az); view.el = num("el", view.el); view.zoom = num("zoom", view.zoom);
  let frame = Math.min(T - 1, Math.max(0, Math.round(num("frame", 0))));
  let playing = !("paused" in opts);
  let draws = 0;

  // camera: orbit around `target`; world -> camera with right r, up u, forward f
  function camera() {
    const a = view.az * Math.PI / 180, e = view.el * Math.PI / 180;
    const d = baseDist / view.zoom;
    const eye = [target[0] + d * Math.cos(e) * Math.sin(a), target[1] + d * Math.sin(e),
                 target[2] + d * Math.cos(e) * Math.cos(a)];
    const f = norm([target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]]);
    const r = norm(cross(f, [0, 1, 0]));
    const u = cross(r, f);
    const focal = 0.5 * canvas.height / Math.tan(20 * Math.PI / 180);   // 40 degrees vertical field of view
    return { eye, f, r, u, focal };
  }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(v) { const n = Math.hypot(v[0], v[1], v[2]) || 1; return [v[0] / n, v[1] / n, v[2] / n]; }
  function toCam(c, p) {
    const d = [p[0] - c.eye[0], p[1] - c.eye[1], p[2] - c.eye[2]];
    return [d[0] * c.r[0] + d[1] * c.r[1] + d[2] * c.r[2], d[0] * c.u[0] + d[1] * c.u[1] + d[2] * c.u[2],
            d[0] * c.f[0] + d[1] * c.f[1] + d[2] * c.f[2]];
  }
  const NEAR = 0.05;
  function screen(c, q) { return [canvas.width / 2 + c.focal * q[0] / q[2], canvas.height / 2 - c.focal * q[1] / q[2]]; }
  function segment(c, p, q) {          // a 3-D segment in canvas pixels, clipped at the near plane; null if behind
    let a = toCam(c, p), b = toCam(c, q);
    if (a[2] < NEAR && b[2] < NEAR) return null;
    if (a[2] < NEAR || b[2] < NEAR) {
      const s = (NEAR - a[2]) / (b[2] - a[2]);
      const m = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), NEAR];
      if (a[2] < NEAR) a = m; else b = m;
    }
    return [screen(c, a), screen(c, b), (a[2] + b[2]) / 2];
  }
  function line(s, colour, width) {
    if (!s) return;
    ctx.strokeStyle = colour; ctx.lineWidth = width;
    ctx.beginPath(); ctx.moveTo(s[0][0], s[0][1]); ctx.lineTo(s[1][0], s[1][1]); ctx.stroke();
  }

  function draw() {
    const c = camera();
    ctx.fillStyle = getComputedStyle(canvas).backgroundColor;
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.lineCap = "round";
    // ground grid, 0.5 m squares
    const step = 0.5, n = Math.ceil(reach / step);
    for (let k = -n; k <= n; k++) {
      const w = k === 0 ? 1.2 : 0.7;
      line(segment(c, [cx + k * step, floor, cz - n * step], [cx + k * step, floor, cz + n * step]), "#c9c9c4", w);
      line(segment(c, [cx - n * step, floor, cz + k * step], [cx + n * step, floor, cz + k * step]), "#c9c9c4", w);
    }
    // the root's path on the ground, and where the root is now
    for (let t = 1; t < T; t++) {
      line(segment(c, [at(t - 1, 0, 0), floor, at(t - 1, 0, 2)], [at(t, 0, 0), floor, at(t, 0, 2)]), "#8a8a8a", 2);
    }
    const here = toCam(c, [at(frame, 0, 0), floor, at(frame, 0, 2)]);
    if (here[2] > NEAR) {
      const s = screen(c, here);
      ctx.fillStyle = "#555555"; ctx.beginPath(); ctx.arc(s[0], s[1], 4, 0, 2 * Math.PI); ctx.fill();
    }
    // bones, far ones first
    const segs = [];
    for (const [a, b, colour] of M.bones) {
      const s = segment(c, [at(frame, a, 0), at(frame, a, 1), at(frame, a, 2)],
                        [at(frame, b, 0), at(frame, b, 1), at(frame, b, 2)]);
      if (s) segs.push([s, colour]);
    }
    segs.sort((p, q) => q[0][2] - p[0][2]);
    let bx0 = Infinity, by0 = Infinity, bx1 = -Infinity, by1 = -Infinity;
    const widthAt = (depth) => Math.max(1.5, Math.min(9, 0.045 * c.focal / depth));   // 4.5 cm thick bones
    for (const [s, colour] of segs) {
      line(s, colour, widthAt(s[2]));
      for (const p of [s[0], s[1]]) {
        bx0 = Math.min(bx0, p[0]); by0 = Math.min(by0, p[1]); bx1 = Math.max(bx1, p[0]); by1 = Math.max(by1, p[1]);
      }
    }
    const head = toCam(c, [at(frame, 15, 0), at(frame, 15, 1), at(frame, 15, 2)]);
    if (head[2] > NEAR) {                                                        // the head: a disc of 10 cm
      const s = screen(c, head);
      ctx.fillStyle = "#222222"; ctx.beginPath(); ctx.arc(s[0], s[1], Math.max(2, 0.1 * c.focal / head[2]), 0, 2 * Math.PI); ctx.fill();
    }
    draws += 1;
    canvas.dataset.frame = String(frame);
    canvas.dataset.draws = String(draws);
    canvas.dataset.box = isFinite(bx0) ? [bx0, by0, bx1, by1].map(Math.round).join(" ") : "";
    slider.value = String(frame);
    info.textContent = `frame ${frame + 1} / ${T} \u00b7 ${(frame / M.fps).toFixed(2)} s of ` +
                       `${(T / M.fps).toFixed(2)} s \u00b7 ${M.fps.toFixed(M.fps % 1 ? 1 : 0)} fps`;
    button.textContent = playing ? "pause" : "play";
  }

  // playback: the frame follows the clock (real time at M.fps), looping
  let clock0 = performance.now(), frame0 = frame;
  function setPlaying(on) { playing = on; clock0 = performance.now(); frame0 = frame; draw(); }
  function tick() {
    if (playing && T > 1) {
      const f = (frame0 + Math.floor((performance.now() - clock0) * M.fps / 1000)) % T;
      if (f !== frame) { frame = f; draw(); }
    }
    setTimeout(tick, 1000 / (2 * M.fps));
  }
  button.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", () => { frame = parseInt(slider.value, 10); frame0 = frame; clock0 = performance.now(); draw(); });
  document.addEventListener("keydown", (ev) => {
    if (ev.target === slider && ev.key !== " ") return;
    if (ev.key === " ") { ev.preventDefault(); setPlaying(!playing); }
    else if (ev.key === "ArrowRight" || ev.key === "ArrowLeft") {
      playing = false; frame = (frame + (ev.key === "ArrowRight" ? 1 : T - 1)) % T; draw();
    }
  });
  let drag = null;
  canvas.addEventListener("pointerdown", (ev) => { drag = [ev.clientX, ev.clientY, view.az, view.el]; canvas.setPointerCapture(ev.pointerId); });
  canvas.addEventListener("pointermove", (ev) => {
    if (!drag) return;
    view.az = drag[2] - (ev.clientX - drag[0]) * 0.4;
    view.el = Math.max(-5, Math.min(85, drag[3] + (ev.clientY - drag[1]) * 0.4));
    draw();
  });
  canvas.addEventListener("pointerup", () => { drag = null; });
  canvas.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    view.zoom = Math.max(0.3, Math.min(6, view.zoom * Math.exp(-ev.deltaY * 0.0015)));
    draw();
  }, { passive: false });
  canvas.addEventListener("dblclick", () => { view.az = home.az; view.el = home.el; view.zoom = home.zoom; draw(); });
  draw();
  tick();
})();
"""
