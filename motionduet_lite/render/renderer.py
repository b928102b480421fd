"""Headless pyvista rendering of the skinned body: one plotter per worker, reused for every frame and clip.

Per frame the mesh's points are overwritten in place (no new actors), the camera moves, and `render()` runs
before `screenshot()`; without that render call VTK returns the previous frame (docs/paper_notes.md#headless). A checkered
floor gives depth and ground contact. Off-screen OpenGL comes from EGL (Mesa llvmpipe on a CPU machine):
`VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow` must be set before vtk is imported, which `headless()` does.

    r = Renderer(body, resolution=64)
    frames = r.render_clip(vertices (F, V, 3), cams)       # (C, F, H, W, 3) uint8
    r.set_appearance(app)                                  # a varied look (appearance.py); None: the fixed one

The same pixels on every processor (docs/reproducibility.md#renders-across-processors): the posed vertices and
normals are snapped to a 2^-16 grid (15 micrometres, a two-thousandth of a 64 px pixel) before VTK turns them
into float32, so last-bit differences in the float64 maths upstream cannot tip a float32 rounding; and
llvmpipe, which compiles its shaders for the processor it runs on, is told to use no instruction set beyond
AVX2 + FMA (`LLVMPIPE_ENV`, set before the first GL context), so an AVX-512 machine runs the code an AVX2
machine runs.

Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

import ctypes.util
import os
import sys

import numpy as np

from . import appearance as A
from .body import Body, snap
from .cameras import Cameras

BACKENDS = {"egl": "vtkEGLRenderWindow", "osmesa": "vtkOSOpenGLRenderWindow", "xvfb": "vtkXOpenGLRenderWindow"}
_LIBS = {"egl": ("EGL",), "osmesa": ("OSMesa",), "xvfb": ("X11", "GL")}
BACKGROUND = (0.16, 0.17, 0.2)
VERTEX_GRID = 2.0 ** -16     # metres: posed vertices are snapped to this grid before VTK casts them to float32
NORMAL_GRID = 2.0 ** -16     # the same for the unit normals
# Mesa reads these when its first GL context starts. GALLIUM_OVERRIDE_CPU_CAPS=avx hides AVX-512 from llvmpipe
# (AVX2 and FMA stay): llvmpipe's pixels depend on the instruction set it compiles for (on this project's AMD
# machine, "sse4.1", i.e. no AVX/FMA, changed the pixels of 40 of 48 smoke clips). "sse4.1" would give the same
# pixels on every x86-64 processor but costs ~25% more time per clip there, so hosts without AVX2 + FMA
# (before Haswell / Zen) render other bytes. A value already in the environment is overridden.
LLVMPIPE_ENV = {"GALLIUM_OVERRIDE_CPU_CAPS": "avx"}


class HeadlessGLError(RuntimeError):
    """No usable off-screen OpenGL: names the backend and the system packages that provide it."""


def headless(backend: str = "egl") -> None:
    """Select the off-screen OpenGL window class before vtk loads, or fail with a clear message.

    A backend whose system library is missing makes VTK segfault, so the library is looked for first.
    """
    if backend not in BACKENDS:
        raise ValueError(f"render backend: expected one of {list(BACKENDS)}, got {backend!r}")
    missing = [lib for lib in _LIBS[backend] if ctypes.util.find_library(lib) is None]
    if missing:
        hint = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6",
                "xvfb": "xvfb (and run under xvfb-run)"}[backend]
        raise HeadlessGLError(f"headless OpenGL backend {backend!r} needs lib{'/lib'.join(missing)}, which is not "
                              f"installed; on Debian/Ubuntu: apt-get install {hint} (or set render.backend)")
    wanted = BACKENDS[backend]
    current = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    if "vtkmodules" in sys.modules and current not in (None, wanted):
        raise HeadlessGLError(f"vtk was already imported with VTK_DEFAULT_OPENGL_WINDOW={current}; set it to "
                              f"{wanted} before importing pyvista, or use a fresh process")
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = wanted


def pin_llvmpipe() -> None:
    """Put LLVMPIPE_ENV into this process's environment (before the first GL context, or it has no effect).

    llvmpipe's own raster threads (LP_NUM_THREADS) only add synchronisation for 64 px frames (one thread was
    faster in benchmarks/bench_render.py-style runs here) and do not change the pixels, so that one stays a
    default: parallelism comes from worker processes instead.
    """
    os.environ.update(LLVMPIPE_ENV)
    os.environ.setdefault("LP_NUM_THREADS", "1")


def floor_texture(pv, n: int = 48):
    """A grey checkerboard texture (n x n tiles, one texel each, no interpolation)."""
    light = (np.indices((n, n)).sum(0) % 2 == 0)[..., None]
    tex = pv.Texture(np.where(light, [150, 150, 140], [95, 95, 90]).astype(np.uint8))
    tex.interpolate = False
    return tex


def floor_mesh(pv, y: float = 0.0, size: float = 24.0):
    """A square floor at height y, centred at the origin, with texture coordinates for `floor_texture`."""
    return pv.Plane(center=(0, y, 0), direction=(0, 1, 0), i_size=size, j_size=size, i_resolution=1,
                    j_resolution=1)


class Renderer:
    """Owns one off-screen pyvista plotter; render many clips with it."""

    def __init__(self, body: Body, resolution: int = 64, backend: str = "egl", floor_y: float = -0.02):
        if resolution < 8:
            raise ValueError(f"resolution: expected >= 8 pixels, got {resolution}")
        headless(backend)
        pin_llvmpipe()
        import pyvista as pv  # after headless(): the window class is read when vtk loads
        self.pv, self.body, self.resolution = pv, body, int(resolution)
        self.plotter = pv.Plotter(off_screen=True, window_size=(self.resolution, self.resolution),
                                  lighting="light kit")
        self.plotter.set_background(BACKGROUND)
        faces = np.hstack([np.full((len(body.faces), 1), 3), body.faces]).ravel()
        self.mesh = pv.PolyData(body.vertices.copy(), faces)
        self.mesh.point_data["rgb"] = body.colors
        self.mesh.point_data["Normals"] = body.normals.copy()   # skinned normals are written here per frame
        self.mesh.point_data.active_normals_name = "Normals"
        self.body_actor = self.plotter.add_mesh(self.mesh, scalars="rgb", rgb=True, ambient=0.25, diffuse=0.75,
                                                specular=0.05)
        self.floor = floor_mesh(pv, y=floor_y)
        self.floor_actor = self.plotter.add_mesh(self.floor, texture=floor_texture(pv), ambient=0.5, diffuse=0.5)
        self.camera = self.plotter.camera
        self._fixed_lights = list(self.plotter.renderer.lights)     # the light kit, to restore after set_appearance
        self.appearance = None                                       # None: body.py's colours, the light kit
        self._ensure_gl()

    def _ensure_gl(self) -> None:
        self.plotter.render()
        img = self.plotter.screenshot(return_img=True)
        if img is None or img.shape[:2] != (self.resolution, self.resolution):
            raise HeadlessGLError(f"off-screen OpenGL returned {None if img is None else img.shape}, expected "
                                  f"({self.resolution}, {self.resolution}, 3)")

    @property
    def gl_renderer(self) -> str:
        """The OpenGL renderer string, e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)' (the vector width llvmpipe uses)."""
        lines = self.plotter.render_window.ReportCapabilities().splitlines()
        return next((ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("OpenGL renderer string")), "")

    def set_floor(self, y: float) -> None:
        """Move the floor to height y (the lowest point of the clip's joints minus a sole's thickness)."""
        pts = self.floor.points
        pts[:, 1] = y
        self.floor.points = pts

    def set_appearance(self, app=None) -> None:
        """Draw the following clips under an appearance.Appearance: body colours, one directional key light
        plus a headlight, the body's ambient share, the floor texture and the background. None puts back what
        __init__ set up (body.py's colours, the light kit, the grey checkered floor, the plain background),
        which renders the same bytes as a renderer that never had an appearance. Cameras are the caller's
        (appearance.appearance_cameras)."""
        if app is None and self.appearance is None:
            return
        pv, prop, ren = self.pv, self.body_actor.prop, self.plotter.renderer
        self.plotter.remove_all_lights()
        if app is None:
            for light in self._fixed_lights:
                self.plotter.add_light(light)
            colors, ambient, diffuse, floor = self.body.colors, 0.25, 0.75, floor_texture(pv)
            self.plotter.set_background(BACKGROUND)
            ren.TexturedBackgroundOff()
        else:
            d = app.light_direction()
            self.plotter.add_light(pv.Light(position=d, focal_point=(0.0, 0.0, 0.0), light_type="scene light",
                                            intensity=app.light_intensity, positional=False))
            self.plotter.add_light(pv.Light(light_type="headlight", intensity=A.HEADLIGHT))
            colors, ambient, diffuse = A.body_colors(self.body, app), app.ambient, 0.95 - app.ambient
            floor = pv.Texture(A.floor_image(app))
            floor.interpolate = False
            bottom, top = (tuple(c / 255.0 for c in rgb) for rgb in app.background_colors)
            self.plotter.set_background(bottom, top=top if app.background == "gradient" else None)
            if app.background == "textured":
                tex = pv.Texture(A.background_image(app))
                tex.interpolate = True
                ren.SetBackgroundTexture(tex)
                ren.TexturedBackgroundOn()
            else:
                ren.TexturedBackgroundOff()
        self.mesh.point_data["rgb"] = colors          # a new array: the old one may be body.colors itself
        self.mesh.Modified()
        prop.ambient, prop.diffuse = ambient, diffuse
        self.floor_actor.texture = floor
        self.appearance = app

    def render_views(self, vertices: np.ndarray, positions, focals, fov_deg: float,
                     normals: np.ndarray | None = None) -> np.ndarray:
        """Images (C, H, W, 3) of one posed mesh (V, 3) from C cameras (C, 3); points are moved once, in place.
        Vertices and normals are snapped to VERTEX_GRID / NORMAL_GRID first (the same bits on every processor)."""
        self.mesh.points[:] = snap(vertices, VERTEX_GRID)            # the same buffer VTK draws from
        if normals is not None:
            self.mesh.point_data["Normals"][:] = snap(normals, NORMAL_GRID)
        self.mesh.Modified()
        out = np.empty((len(positions), self.resolution, self.resolution, 3), np.uint8)
        cam = self.camera
        cam.view_angle = fov_deg
        for c, (pos, foc) in enumerate(zip(positions, focals)):
            cam.SetPosition(*pos)
            cam.SetFocalPoint(*foc)
            cam.SetViewUp(0.0, 1.0, 0.0)
            cam.SetClippingRange(0.1, 50.0)
            self.plotter.render()                 # render before screenshot, or get the old frame
            out[c] = self.plotter.screenshot(return_img=True)[..., :3]
        return out

    def render_clip(self, vertices: np.ndarray, cams: Cameras, normals: np.ndarray | None = None) -> np.ndarray:
        """Render F posed meshes from every camera. vertices, normals (F, V, 3) -> (C, F, H, W, 3) uint8."""
        vertices = np.asarray(vertices)
        if vertices.ndim != 3 or vertices.shape[1:] != (self.body.n_vertices, 3):
            raise ValueError(f"vertices: expected (F, {self.body.n_vertices}, 3), got {vertices.shape}")
        if not np.isfinite(vertices).all():
            raise ValueError("vertices: contain NaN or infinite values")
        F, C = vertices.shape[0], len(cams.views)
        if cams.position.shape[:2] != (F, C):
            raise ValueError(f"cameras: expected (F={F}, C={C}) poses, got {cams.position.shape[:2]}")
        out = np.empty((C, F, self.resolution, self.resolution, 3), np.uint8)
        for f in range(F):
            out[:, f] = self.render_views(vertices[f], cams.position[f], cams.focal[f], cams.fov_deg,
                                          None if normals is None else normals[f])
        return out

    def close(self) -> None:
        self.plotter.close()
