"""Per-clip appearances for the renders: body colours and patterns, light, cameras, floor and background.

`render.appearance="fixed"` (the default) renders every clip with the one body colouring of body.py (left limbs
red, right limbs blue, light chest, dark back), the renderer's light kit, a grey checkered floor, a plain dark
background and the cameras of cameras.py (`camera_distance` from the subject, looking horizontally at
`camera_height`). Nothing in this module runs on that path, so those bytes are the ones rendered before it
existed.

`render.appearance="varied"` draws each clip's appearance from a generator seeded by `render.appearance_seed`
and the clip id alone (`draw(cfg, clip_id)`): the same on any machine, in any shard or worker order.

    what               drawn from (RenderConfig field: default range)
    shirt, trousers    a colour: hue uniform on the colour circle except `hue_gap` (0.28-0.56 of a turn, the
                       greens and teals), saturation in `saturation` (0.15-0.85), brightness in `value`
                       (0.25-0.95); a pattern from `patterns` (solid, stripes, checks; trousers: solid or stripes)
                       of period `pattern_period` (0.06-0.16 m) whose second colour is the first times 0.55-0.8;
                       long or short sleeves and trouser legs (short: the forearm / shin shows skin)
    skin               a tone on the line from light (235, 195, 160) to dark (95, 60, 40), at `skin_tone`
                       (0-0.75 of the way); hair a dark-to-fair brown; shoes a dark grey-brown
    light              one directional key light from any azimuth, `light_elevation_deg` (20-75 degrees) above
                       the horizon, intensity `light_intensity` (0.55-1.1), a camera headlight of 0.35, and the
                       body's ambient share `ambient` (0.15-0.45; fixed: 0.25)
    cameras            the four azimuths of the rig (east, south, west, north) as always; distance
                       `camera_distance_range` (3.0-3.6 m) from the point looked at, which sits at
                       `camera_aim_range` (0.88-1.0 m) above the floor, from `camera_elevation_deg` (-5 to 12
                       degrees) above that point's horizon: the camera centre is then 0.57-1.75 m high, and a
                       standing body with its hands over its head stays in the frame at every corner of
                       these ranges
    floor              `floors`: plain (one colour) or checks (two colours, 16-96 tiles across the 24 m floor)
    background         `backgrounds`: plain, gradient (two colours, bottom to top) or textured (a soft blotchy
                       wall: an 8 x 8 noise of two colours, smoothed by the texture's interpolation)

Left and right limbs are not told apart by colour in the varied appearances (clothes are the same on both
sides); the face and the nose still show which way the body faces.

The held-out set (`HELD_OUT`, `held_out(cfg, clip_id)`): four fixed appearances OUTSIDE those ranges, for
rendering the test clips a second time (`render.held_out=True` writes <renders>/held_out/): shirts and trousers
in the hues the training draws leave out (0.34-0.54 of a turn), skin tones beyond the training line (0.85 and
1.0), and higher, farther cameras: 3.8-4.2 m from the aim point, 18-22 degrees above its horizon (camera centres
at 2.1-2.5 m). Their light, floor and background lie inside the training ranges, so what is new is the colouring
and the camera. `check_held_out(cfg)` refuses a config whose ranges were widened over them.

The same numbers on every processor (docs/reproducibility.md#renders-across-processors): the draws come from
numpy's PCG64 (its bits are the same on every platform) and are turned into colours, directions and positions
with Python float + - * / and a Taylor series for sine and cosine (`sin_cos`), not np.sin / math.sin, whose
last bits depend on the library and the processor; positions and directions are snapped to a 2^-20 grid before
VTK sees them, and colours are rounded to uint8.

    app = draw(cfg.render, "000123")                 # an Appearance (frozen dataclass; app.to_dict() for JSON)
    colors = body_colors(body, app)                  # (V, 3) uint8
    cams = appearance_cameras(root (F, 3), app, cfg.render)   # a cameras.Cameras, the rig's azimuths
    renderer.set_appearance(app)                     # lights, floor, background, colours on a Renderer

Walkthrough: notebooks/02_render_skinned_videos.ipynb
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass

import numpy as np

from .body import Body, snap
from .cameras import VIEW_DIRECTIONS, Cameras

APPEARANCE_VERSION = 1        # bumped whenever a change here changes what a seed and clip id draw
APPEARANCES = ("fixed", "varied")
PATTERNS = ("solid", "stripes", "checks")
FLOORS = ("plain", "checks")
BACKGROUNDS = ("plain", "gradient", "textured")
GRID = 2.0 ** -20             # camera positions, aim points and light directions are snapped to this grid
SKIN_LIGHT = (235.0, 195.0, 160.0)   # the two ends of the skin-tone line (RGB 0-255)
SKIN_DARK = (95.0, 60.0, 40.0)
HEADLIGHT = 0.35              # intensity of the camera-mounted fill light of every varied appearance
FLOOR_SIZE = 24.0             # metres: renderer.floor_mesh's default size (the tile count spans it)
_SIN_TERMS = 24               # Taylor terms of sin / cos on |x| <= pi: truncation below 1e-30


def sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x) for |x| <= pi with Python float + - * / only (Horner on the Taylor series), so every
    processor and C library gives the same bits. Accurate to a few ulp."""
    x = float(x)
    if not -math.pi <= x <= math.pi:
        raise ValueError(f"sin_cos: expected |x| <= pi, got {x}")
    x2 = x * x
    s, c = 1.0, 1.0
    for n in range(_SIN_TERMS, 0, -1):      # sin = x (1 - x^2/(2*3) (1 - x^2/(4*5) (...))), cos likewise
        s = 1.0 - s * x2 / ((2 * n) * (2 * n + 1))
        c = 1.0 - c * x2 / ((2 * n - 1) * (2 * n))
    return x * s, c


def _radians(deg: float) -> float:
    return float(deg) * (math.pi / 180.0)


def hsv_to_rgb(h: float, s: float, v: float) -> tuple[float, float, float]:
    """HSV (each 0-1, h in turns) to RGB 0-1, the textbook sextant formula (only + - * / and floor)."""
    h = (h - math.floor(h)) * 6.0
    i = math.floor(h) % 6
    f = h - math.floor(h)
    p, q, t = v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f))
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]


def to_uint8(rgb) -> tuple[int, int, int]:
    """RGB 0-1 -> three ints 0-255 (round half up, clipped)."""
    return tuple(int(min(255.0, max(0.0, math.floor(c * 255.0 + 0.5)))) for c in rgb)


@dataclass(frozen=True)
class Appearance:
    """One clip's look. Colours are RGB ints 0-255; angles in degrees; lengths in metres."""
    name: str                                  # "drawn" or the held-out entry's name
    shirt: tuple[int, int, int]
    shirt_alt: tuple[int, int, int]            # the pattern's second colour
    shirt_pattern: str                         # solid | stripes | checks
    sleeves: str                               # long | short (short: forearms show skin)
    trousers: tuple[int, int, int]
    trousers_alt: tuple[int, int, int]
    trousers_pattern: str                      # solid | stripes
    legs: str                                  # long | short (short: shins show skin)
    pattern_period: float                      # metres per stripe / check, on the rest-pose body
    skin: tuple[int, int, int]
    hair: tuple[int, int, int]
    shoes: tuple[int, int, int]
    light_azimuth_deg: float                   # where the key light comes from, around the vertical (0 = +Z)
    light_elevation_deg: float                 # above the horizon
    light_intensity: float
    ambient: float                             # the body's ambient share (diffuse = 1 - ambient - 0.05)
    camera_distance: float                     # from the aim point
    camera_elevation_deg: float                # above the aim point's horizon
    camera_aim: float                          # height of the point looked at
    floor: str                                 # plain | checks
    floor_colors: tuple[tuple[int, int, int], tuple[int, int, int]]
    floor_tiles: int                           # tiles across the floor (checks)
    background: str                            # plain | gradient | textured
    background_colors: tuple[tuple[int, int, int], tuple[int, int, int]]
    texture_seed: int                          # seeds the textured background's noise

    @property
    def camera_height(self) -> float:
        """Height of the camera centres: aim + distance * sin(elevation)."""
        s, _ = sin_cos(_radians(self.camera_elevation_deg))
        return self.camera_aim + self.camera_distance * s

    def light_direction(self) -> tuple[float, float, float]:
        """Unit vector from the scene towards the key light, snapped to GRID."""
        sa, ca = sin_cos(_radians(self.light_azimuth_deg))
        se, ce = sin_cos(_radians(self.light_elevation_deg))
        return tuple(float(snap(v, GRID)) for v in (ce * sa, se, ce * ca))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def clip_rng(seed: int, clip_id: str) -> np.random.Generator:
    """The generator of one clip's appearance: PCG64 seeded by sha256('<seed>/<clip id>') (order-free)."""
    digest = hashlib.sha256(f"appearance/{int(seed)}/{clip_id}".encode()).digest()
    return np.random.Generator(np.random.PCG64(int.from_bytes(digest[:16], "little")))


def _uniform(rng: np.random.Generator, lo_hi) -> float:
    lo, hi = (float(x) for x in lo_hi)
    return lo + (hi - lo) * float(rng.random())


def _choice(rng: np.random.Generator, options) -> str:
    return options[int(rng.integers(len(options)))]


def _hue(rng: np.random.Generator, gap) -> float:
    """A hue (turns) uniform on [0, 1) minus the interval `gap`."""
    g0, g1 = (float(x) for x in gap)
    u = float(rng.random()) * (1.0 - (g1 - g0))
    return u if u < g0 else u + (g1 - g0)


def _scaled(rgb, k: float) -> tuple[int, int, int]:
    return tuple(int(min(255.0, math.floor(c * k + 0.5))) for c in rgb)


def _skin(tone: float) -> tuple[int, int, int]:
    return tuple(math.floor(a + (b - a) * tone + 0.5) for a, b in zip(SKIN_LIGHT, SKIN_DARK))


def draw(cfg, clip_id: str) -> Appearance:
    """The varied appearance of `clip_id` under a RenderConfig `cfg` (its ranges and appearance_seed)."""
    rng = clip_rng(cfg.appearance_seed, clip_id)
    cloth = []
    for _ in range(2):                         # shirt, trousers
        rgb = to_uint8(hsv_to_rgb(_hue(rng, cfg.hue_gap), _uniform(rng, cfg.saturation), _uniform(rng, cfg.value)))
        cloth.append((rgb, _scaled(rgb, _uniform(rng, (0.55, 0.8)))))
    shirt_pattern = _choice(rng, cfg.patterns)
    trouser_patterns = tuple(p for p in cfg.patterns if p != "checks") or ("solid",)
    trousers_pattern = _choice(rng, trouser_patterns)
    sleeves, legs = _choice(rng, ("long", "short")), _choice(rng, ("long", "long", "short"))
    period = _uniform(rng, cfg.pattern_period)
    skin = _skin(_uniform(rng, cfg.skin_tone))
    hair = to_uint8(hsv_to_rgb(_uniform(rng, (0.05, 0.11)), _uniform(rng, (0.3, 0.7)), _uniform(rng, (0.12, 0.65))))
    shoes = to_uint8(hsv_to_rgb(_uniform(rng, (0.0, 0.12)), _uniform(rng, (0.0, 0.4)), _uniform(rng, (0.1, 0.35))))
    light = (_uniform(rng, (-180.0, 180.0)), _uniform(rng, cfg.light_elevation_deg),
             _uniform(rng, cfg.light_intensity), _uniform(rng, cfg.ambient))
    camera = (_uniform(rng, cfg.camera_distance_range), _uniform(rng, cfg.camera_elevation_deg),
              _uniform(rng, cfg.camera_aim_range))
    floor = _choice(rng, cfg.floors)
    floor_v = _uniform(rng, (0.3, 0.75))
    floor_h, floor_s = _uniform(rng, (0.0, 1.0)), _uniform(rng, (0.0, 0.35))
    floor_colors = (to_uint8(hsv_to_rgb(floor_h, floor_s, floor_v)),
                    to_uint8(hsv_to_rgb(floor_h, floor_s, floor_v * _uniform(rng, (0.55, 0.8)))))
    tiles = int(rng.integers(16, 97))
    background = _choice(rng, cfg.backgrounds)
    bg = tuple(to_uint8(hsv_to_rgb(_uniform(rng, (0.0, 1.0)), _uniform(rng, (0.0, 0.5)), _uniform(rng, (0.1, 0.8))))
               for _ in range(2))
    return Appearance("drawn", cloth[0][0], cloth[0][1], shirt_pattern, sleeves, cloth[1][0], cloth[1][1],
                      trousers_pattern, legs, period, skin, hair, shoes, *light, *camera, floor, floor_colors,
                      tiles, background, bg, int(rng.integers(1 << 31)))


def _held_out_entry(name, shirt_h, trousers_h, tone, camera, shirt_pattern="solid", trousers_pattern="solid"):
    shirt = to_uint8(hsv_to_rgb(shirt_h, 0.65, 0.8))
    trousers = to_uint8(hsv_to_rgb(trousers_h, 0.55, 0.45))
    return Appearance(name, shirt, _scaled(shirt, 0.65), shirt_pattern, "long", trousers, _scaled(trousers, 0.65),
                      trousers_pattern, "long", 0.1, _skin(tone), (70, 50, 35), (50, 45, 40),
                      35.0, 45.0, 0.85, 0.3, *camera, "checks", ((150, 150, 140), (95, 95, 90)), 48, "plain",
                      ((60, 62, 70), (60, 62, 70)), 0)


# Four appearances outside every training range above (module docstring): hues in the left-out gap, skin beyond
# the training tones, cameras higher and farther; (distance m, elevation degrees, aim height m)
HELD_OUT = (
    _held_out_entry("held_out_teal_high", 0.50, 0.42, 0.85, (3.8, 20.0, 0.9)),
    _held_out_entry("held_out_green_far", 0.34, 0.52, 1.0, (4.2, 18.0, 0.9), "stripes"),
    _held_out_entry("held_out_cyan_higher", 0.54, 0.36, 0.85, (4.0, 22.0, 0.9), "checks", "stripes"),
    _held_out_entry("held_out_jade_far_high", 0.42, 0.47, 1.0, (4.2, 22.0, 0.9)),
)


def held_out(cfg, clip_id: str) -> Appearance:
    """The held-out appearance of a test clip: one of HELD_OUT, picked by the clip id's hash (seed-free, so
    the same clip always gets the same one). cfg: the RenderConfig the training renders drew from."""
    check_held_out(cfg)
    k = int.from_bytes(hashlib.sha256(f"held_out/{clip_id}".encode()).digest()[:4], "little") % len(HELD_OUT)
    return HELD_OUT[k]


def rgb_hsv(rgb) -> tuple[float, float, float]:
    """uint8 RGB -> HSV (turns, 0-1, 0-1): used to check the held-out hues against the training gap."""
    r, g, b = (c / 255.0 for c in rgb)
    mx, mn = max(r, g, b), min(r, g, b)
    d = mx - mn
    if d == 0:
        h = 0.0
    elif mx == r:
        h = ((g - b) / d) % 6.0
    elif mx == g:
        h = (b - r) / d + 2.0
    else:
        h = (r - g) / d + 4.0
    return h / 6.0, (d / mx if mx else 0.0), mx


def outside_training(cfg, app: Appearance) -> dict[str, bool]:
    """For each held-out property, whether `app` lies outside the training ranges of RenderConfig `cfg`."""
    def out(v, lo_hi):
        return not lo_hi[0] <= v <= lo_hi[1]
    g0, g1 = cfg.hue_gap
    tone = (app.skin[0] - SKIN_LIGHT[0]) / (SKIN_DARK[0] - SKIN_LIGHT[0])
    return {"shirt_hue": g0 < rgb_hsv(app.shirt)[0] < g1, "trousers_hue": g0 < rgb_hsv(app.trousers)[0] < g1,
            "skin_tone": out(tone, cfg.skin_tone),
            "camera_distance": out(app.camera_distance, cfg.camera_distance_range),
            "camera_elevation": out(app.camera_elevation_deg, cfg.camera_elevation_deg),
            "camera_height": app.camera_height > camera_height_range(cfg)[1]}


def camera_height_range(cfg) -> tuple[float, float]:
    """The camera centres' heights the training draws can give (aim + distance * sin(elevation))."""
    lo = [sin_cos(_radians(e))[0] for e in cfg.camera_elevation_deg]
    d0, d1 = cfg.camera_distance_range
    return (cfg.camera_aim_range[0] + min(d0 * lo[0], d1 * lo[0]), cfg.camera_aim_range[1] + max(d0 * lo[1], d1 * lo[1]))


def check_held_out(cfg) -> None:
    """Raise when a RenderConfig's training ranges cover a held-out appearance's colouring or camera."""
    for app in HELD_OUT:
        inside = [k for k, v in outside_training(cfg, app).items() if not v]
        if inside:
            raise ValueError(f"render: the held-out appearance {app.name} lies inside the training ranges for "
                             f"{', '.join(inside)}; narrow render.hue_gap / skin_tone / camera ranges back "
                             f"(render/appearance.py lists the held-out values)")


# ---------------------------------------------------------------------------------------------------- pixels
_CLOTH_PARTS = {"torso": "shirt", "left_shoulder": "shirt", "right_shoulder": "shirt", "left_upper_arm": "shirt",
                "right_upper_arm": "shirt", "pelvis": "trousers", "left_thigh": "trousers",
                "right_thigh": "trousers"}


def _pattern(v: np.ndarray, kind: str, period: float) -> np.ndarray:
    """Which rest-pose vertices (V, 3) take the pattern's second colour: horizontal stripes or 3-D checks."""
    if kind == "solid":
        return np.zeros(len(v), bool)
    k = np.floor(v[:, 1] / period)
    if kind == "checks":
        k = k + np.floor(v[:, 0] / period) + np.floor(v[:, 2] / period)
    return (k.astype(np.int64) % 2) == 1


def body_colors(body: Body, app: Appearance) -> np.ndarray:
    """Per-vertex colours (V, 3) uint8 of the body under an appearance: shirt (torso, shoulders, upper arms,
    forearms with long sleeves), trousers (pelvis, thighs, shins with long legs), skin (face, neck, nose,
    hands, bare forearms / shins), hair (head behind the hairline, as body.py draws it), shoes (feet)."""
    colors = np.zeros((body.n_vertices, 3), np.uint8)
    head_c = body.rest[15] + np.array([0.0, 0.04, 0.0])         # body.HEAD_CENTER
    for i, p in enumerate(body.parts):
        m = body.part == i
        v = body.vertices[m]
        role = _CLOTH_PARTS.get(p.name)
        if p.name.endswith("forearm"):
            role = "shirt" if app.sleeves == "long" else "skin"
        elif p.name.endswith("shin"):
            role = "trousers" if app.legs == "long" else "skin"
        elif p.name.endswith("hand") or p.name in ("neck", "nose"):
            role = "skin"
        elif p.name.endswith("foot"):
            role = "shoes"
        if role in ("shirt", "trousers"):
            base, alt = (app.shirt, app.shirt_alt) if role == "shirt" else (app.trousers, app.trousers_alt)
            kind = app.shirt_pattern if role == "shirt" else app.trousers_pattern
            colors[m] = np.where(_pattern(v, kind, app.pattern_period)[:, None], alt, base)
        elif p.name == "head":
            d = v - head_c
            face = (d[:, 2] > 0.02) & (d[:, 1] < 0.07)
            colors[m] = np.where(face[:, None], app.skin, app.hair)
        else:
            colors[m] = {"skin": app.skin, "shoes": app.shoes}[role]
    return colors


def appearance_cameras(root: np.ndarray, app: Appearance, cfg) -> Cameras:
    """The rig's cameras (cfg.views, the same azimuths) placed as `app` says: each looks at a point
    `camera_aim` above the floor over the root (following it on XZ when cfg.track_root), from
    `camera_distance` away and `camera_elevation_deg` above that point's horizon. root: (F, 3) -> Cameras."""
    root = np.asarray(root, dtype=np.float64)
    if root.ndim != 2 or root.shape[1] != 3:
        raise ValueError(f"root: expected shape (F, 3), got {root.shape}")
    s, c = sin_cos(_radians(app.camera_elevation_deg))
    target = root.copy() if cfg.track_root else np.repeat(root[:1], len(root), axis=0)
    target[:, 1] = app.camera_aim
    target = snap(target, GRID)
    dirs = np.array([VIEW_DIRECTIONS[v] for v in cfg.views])                    # (C, 3) unit, horizontal
    offset = snap(app.camera_distance * c * dirs + np.array([0.0, app.camera_distance * s, 0.0]), GRID)
    focal = np.repeat(target[:, None], len(cfg.views), axis=1)                  # (F, C, 3)
    return Cameras(focal + offset[None], focal, float(cfg.fov_deg), tuple(cfg.views))


def checker(n: int, a, b) -> np.ndarray:
    """An n x n checkerboard image (uint8) of colours a and b."""
    light = (np.indices((n, n)).sum(0) % 2 == 0)[..., None]
    return np.where(light, np.array(a, np.uint8), np.array(b, np.uint8)).astype(np.uint8)


def floor_image(app: Appearance) -> np.ndarray:
    """The floor texture: checks of app.floor_tiles tiles, or one texel of the first colour (plain)."""
    if app.floor == "plain":
        return np.array(app.floor_colors[0], np.uint8).reshape(1, 1, 3)
    return checker(app.floor_tiles, *app.floor_colors)


def background_image(app: Appearance, n: int = 8) -> np.ndarray:
    """The textured background: n x n cells, each a blend of the two colours by a seeded uniform weight."""
    w = np.random.Generator(np.random.PCG64(app.texture_seed)).random((n, n, 1))
    a, b = (np.array(c, np.float64) for c in app.background_colors)
    return np.floor(a + (b - a) * w + 0.5).astype(np.uint8)
