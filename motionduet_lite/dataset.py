"""Read any folder in HumanML3D layout: the embedded generated data, or a user's own real HumanML3D.

    root/new_joint_vecs/ID.npy  (T, 263) float32     root/texts/ID.txt   caption#word/POS ...#start#end
    root/Mean.npy, Std.npy      (263,)               root/{train,val,test,train_val,all}.txt

Loading follows the T2M / MLD text-motion loader: clips of 40..196 frames (longer ones cut to 196), every
caption with a sub-segment (start/end in seconds, not both 0) becomes its own item cropped to that segment,
motions are normalised with Mean/Std, lengths are cut to a multiple of `unit_length` (4) with a random crop
start, one random caption per draw, and batches are zero-padded with their lengths.
Every reader of such a folder goes through the loaders below (`load_array`, `load_motion`, `load_mean_std`,
`read_captions`, `read_split`): each error is one line naming the file, the field and what was expected, and
`check_folder` runs the same loaders over a whole folder (`motionduet-lite data check ROOT`).
Walkthrough: notebooks/01_motion_data.ipynb
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

# features.N_FEATURES, repeated so that reading a folder never imports torch (render workers read joints here);
# tests/test_data_check.py checks that the two agree
N_FEATURES = 263

SPLITS = ("train", "val", "test", "train_val", "all")
REQUIRED_SPLITS = ("train", "test", "all")     # read by every stage (training, evaluation, the clip list);
                                               # val.txt and train_val.txt are checked when present
FPS = 20


@dataclass
class Caption:
    text: str
    tokens: list[str]        # ["a/DET", "man/NOUN", ...]
    start: float = 0.0       # seconds; start == end == 0 means the whole clip
    end: float = 0.0


class DataError(ValueError):
    """A file of a HumanML3D-layout folder is unreadable or malformed; the message names the file and field."""


def _npy_problem(path: Path, what: str, e: BaseException) -> DataError:
    text = str(e)
    if "allow_pickle" in text or "Python objects" in text:
        return DataError(f"{path}: {what}: holds pickled Python objects; expected a plain numeric .npy array "
                         "(pickled files are never loaded: they can run code)")
    return DataError(f"{path}: {what}: truncated or not an .npy file ({text}); expected a complete .npy array "
                     "(copy it again or rebuild it)")


def load_array(path: str | Path, what: str, shape: tuple | None = None, finite: bool = True,
               mmap: bool = False) -> np.ndarray:
    """One numeric .npy array of a dataset folder, checked: never unpickles, names `path` and `what` in every
    error. shape: the expected shape with None for a free axis, e.g. (None, 263)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: {what}: missing; expected an .npy file")
    try:
        a = np.load(path, allow_pickle=False, mmap_mode="r" if mmap else None)
    except (ValueError, OSError, EOFError) as e:
        raise _npy_problem(path, what, e) from None
    if a.dtype.kind not in "fiu":
        raise DataError(f"{path}: {what}: dtype {a.dtype}; expected a float array")
    if shape is not None and (a.ndim != len(shape) or any(w is not None and n != w for n, w in zip(a.shape, shape))):
        want = "(" + ", ".join("T" if w is None else str(w) for w in shape) + ("," if len(shape) == 1 else "") + ")"
        raise DataError(f"{path}: {what}: shape {a.shape}; expected {want}")
    if finite and not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(np.asarray(a)))[0].tolist()
        raise DataError(f"{path}: {what}: NaN or infinite value at index {bad}; expected finite numbers")
    return a


def load_motion(path: str | Path, mmap: bool = False) -> np.ndarray:
    """new_joint_vecs/ID.npy: (T, 263) float32, T >= 1, finite."""
    a = load_array(path, "motion features", (None, N_FEATURES), mmap=mmap)
    if len(a) < 1:
        raise DataError(f"{path}: motion features: 0 frames; expected at least 1")
    return a if mmap else a.astype(np.float32, copy=False)


def load_joints(path: str | Path) -> np.ndarray:
    """new_joints/ID.npy: (T, 22, 3) joint positions, finite."""
    return load_array(path, "joint positions", (None, 22, 3)).astype(np.float32, copy=False)


def parse_caption_line(line: str, where: str = "") -> Caption:
    """One line of a HumanML3D texts file: `caption#word/POS word/POS ...#start#end`."""
    parts = line.rstrip("\n").split("#")
    if len(parts) != 4:
        raise DataError(f"{where}: caption line: expected 'caption#tokens#start#end' (4 fields separated by '#'), "
                        f"got {line!r}")
    text, toks, start, end = parts
    if not text.strip():
        raise DataError(f"{where}: caption line: empty caption in line {line!r}")
    tokens = toks.split()
    for t in tokens:
        if "/" not in t:
            raise DataError(f"{where}: caption line: token {t!r} is not in word/POS form")
    try:
        s, e = float(start), float(end)
    except ValueError:
        raise DataError(f"{where}: caption line: start/end must be numbers (seconds), got {start!r}, {end!r}") from None
    s, e = (0.0, 0.0) if np.isnan(s) or np.isnan(e) else (s, e)
    return Caption(text.strip(), tokens, s, e)


def read_utf8(path: Path, what: str) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        line = path.read_bytes()[:e.start].count(b"\n") + 1
        raise DataError(f"{path}:{line}: {what}: byte 0x{path.read_bytes()[e.start]:02x} is not UTF-8 (a Latin-1 "
                        "file?); expected UTF-8 text (re-save the file as UTF-8)") from None


def read_captions(path: Path) -> list[Caption]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"missing captions file {path} (HumanML3D layout: texts/ID.txt)")
    numbered = [(i + 1, ln) for i, ln in enumerate(read_utf8(path, "captions").splitlines()) if ln.strip()]
    if not numbered:
        raise DataError(f"{path}: captions: the file is empty; expected one 'caption#tokens#start#end' line or more")
    return [parse_caption_line(ln, f"{path}:{i}") for i, ln in numbered]


def check_layout(root: str | Path) -> Path:
    """Raise a clear error unless `root` looks like a HumanML3D folder; return it as a Path."""
    root = Path(root).expanduser()
    if not root.is_dir():
        raise FileNotFoundError(f"dataset folder {root} does not exist (expected a HumanML3D-layout folder)")
    missing = [n for n in ("new_joint_vecs", "texts", "Mean.npy", "Std.npy", "all.txt") if not (root / n).exists()]
    if missing:
        raise FileNotFoundError(f"{root} is not in HumanML3D layout: missing {', '.join(missing)} "
                                "(expected new_joint_vecs/, texts/, Mean.npy, Std.npy and split files)")
    return root


def read_split(root: str | Path, split: str | Path) -> list[str]:
    """IDs of a split name ('train', ...) or of an ID-list file (e.g. the cleaning job's filtered split)."""
    root = Path(root)
    path = Path(split) if str(split) not in SPLITS else root / f"{split}.txt"
    if not path.is_file():
        raise FileNotFoundError(f"split file {path} not found; expected one of {SPLITS} in {root} or a path")
    ids = [ln.strip() for ln in read_utf8(path, "clip IDs").splitlines() if ln.strip()]
    if not ids:
        raise ValueError(f"split file {path} is empty")
    return ids


def load_mean_std(root: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Mean.npy and Std.npy, (263,) float32 each, finite, Std > 0 (a zero would make normalised items inf)."""
    root = Path(root)
    mean = load_array(root / "Mean.npy", "feature mean", (N_FEATURES,))
    return mean.astype(np.float32), load_std(root)


def load_std(root: str | Path) -> np.ndarray:
    path = Path(root) / "Std.npy"
    std = load_array(path, "feature std", (N_FEATURES,))
    if (std <= 0).any():
        k = int(np.flatnonzero(std <= 0)[0])
        raise DataError(f"{path}: feature std: {std[k]} at feature {k} ({int((std <= 0).sum())} such); "
                        "expected every std > 0 (normalising divides by it)")
    return std.astype(np.float32)


def check_folder(root: str | Path) -> list[str]:
    """Every problem of a HumanML3D-layout folder, one line each (file, field, what was expected); [] when
    the folder is good: new_joint_vecs/ and texts/, Mean.npy and Std.npy, the split files (REQUIRED_SPLITS,
    and val / train_val when present). Runs the same loaders as HumanML3D, over every clip listed in all.txt
    (or found in new_joint_vecs/ when all.txt is missing)."""
    root = Path(root).expanduser()
    if not root.is_dir():
        return [f"{root}: dataset folder: does not exist; expected a HumanML3D-layout folder"]
    problems: list[str] = []

    def attempt(fn, *a):
        try:
            return fn(*a)
        except (ValueError, FileNotFoundError) as e:
            problems.append(str(e))
            return None

    for name in ("new_joint_vecs", "texts"):
        if not (root / name).is_dir():
            problems.append(f"{root / name}: folder: missing; expected {name}/ with one file per clip")
    attempt(load_array, root / "Mean.npy", "feature mean", (N_FEATURES,))
    attempt(load_std, root)
    splits = {}
    for name in SPLITS:
        if (root / f"{name}.txt").is_file():
            splits[name] = attempt(read_split, root, name) or []
        elif name in REQUIRED_SPLITS:
            problems.append(f"{root / (name + '.txt')}: split file: missing; expected one clip ID a line "
                            f"(HumanML3D layout: {', '.join(k + '.txt' for k in REQUIRED_SPLITS)} at least)")
            splits[name] = []
    if (root / "all.txt").is_file():
        ids = splits["all"]
    else:
        ids = sorted(q.stem for q in (root / "new_joint_vecs").glob("*.npy"))
    known = set(ids)
    for name, listed in splits.items():
        extra = [c for c in listed if c not in known]
        if name != "all" and extra:
            problems.append(f"{root / (name + '.txt')}: clip IDs: {len(extra)} not in all.txt (e.g. {extra[0]}); "
                            "expected every split ID to be listed in all.txt")
        dup = len(listed) - len(set(listed))
        if dup:
            problems.append(f"{root / (name + '.txt')}: clip IDs: {dup} repeated; expected each ID once")
    for cid in ids:
        motion = attempt(load_motion, root / "new_joint_vecs" / f"{cid}.npy", True)
        attempt(read_captions, root / "texts" / f"{cid}.txt")
        jpath = root / "new_joints" / f"{cid}.npy"
        if jpath.is_file():
            joints = attempt(load_joints, jpath)
            if motion is not None and joints is not None and len(joints) not in (len(motion), len(motion) + 1):
                problems.append(f"{jpath}: joint positions: {len(joints)} frames; expected {len(motion) + 1} "
                                f"(one more than the {len(motion)} feature rows)")
    return problems


class HumanML3D:
    """Text-motion pairs from a HumanML3D-layout folder (a map-style torch dataset: len() and [i]).

    Each item: dict(motion (T, 263) normalised float32, length int, caption str, tokens list[str], id str).
    `split` is a split name or a path to an ID list. `ids` restricts further (e.g. a cleaning filter).
    """

    def __init__(self, root: str | Path, split: str | Path = "train", min_frames: int = 40, max_frames: int = 196,
                 unit_length: int = 4, normalize: bool = True, random_crop: bool = True,
                 ids: list[str] | None = None, seed: int | None = None):
        self.root = check_layout(root)
        self.mean, self.std = load_mean_std(self.root)
        self.min_frames, self.max_frames, self.unit_length = min_frames, max_frames, unit_length
        self.normalize, self.random_crop = normalize, random_crop
        self.rng = random.Random(seed)
        wanted = read_split(self.root, split)
        if ids is not None:
            keep = set(ids)
            wanted = [i for i in wanted if i in keep]
        self.items: list[tuple[str, np.ndarray, list[Caption]]] = []
        for cid in wanted:
            path = self.root / "new_joint_vecs" / f"{cid}.npy"
            if not path.is_file():
                raise FileNotFoundError(f"{path} listed in split {split!r} but missing")
            motion = load_motion(path)
            whole, segments = [], []
            for cap in read_captions(self.root / "texts" / f"{cid}.txt"):
                (whole if cap.start == 0.0 and cap.end == 0.0 else segments).append(cap)
            if whole and min_frames <= len(motion):
                self.items.append((cid, motion[:max_frames], whole))
            for k, cap in enumerate(segments):       # T2M: a sub-segment caption is its own cropped item
                crop = motion[int(cap.start * FPS):int(cap.end * FPS)]
                if min_frames <= len(crop):
                    self.items.append((f"{cid}#{k}", crop[:max_frames], [cap]))
        if not self.items:
            raise ValueError(f"{self.root}: split {split!r} has no clips of {min_frames}..{max_frames} frames")

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict:
        cid, motion, caps = self.items[i]
        cap = caps[self.rng.randrange(len(caps))]
        length = len(motion)
        if self.unit_length > 1:
            # T2M: sometimes drop one more unit, so lengths vary a little between epochs
            coin = self.rng.choice(["single", "single", "double"]) if self.random_crop else "single"
            length = (length // self.unit_length - (1 if coin == "double" and length // self.unit_length > 1 else 0)) * self.unit_length
        start = self.rng.randint(0, len(motion) - length) if self.random_crop else 0
        m = motion[start:start + length]
        if self.normalize:
            m = (m - self.mean) / self.std
        return dict(motion=m.astype(np.float32), length=length, caption=cap.text, tokens=cap.tokens, id=cid)


def collate(batch: list[dict]) -> dict:
    """Pad motions to the longest in the batch. Returns motion (B, T, 263), length (B,), mask (B, T) bool, lists."""
    if not batch:
        raise ValueError("collate: empty batch")
    T = max(b["length"] for b in batch)
    motion = torch.zeros(len(batch), T, N_FEATURES)
    for k, b in enumerate(batch):
        motion[k, :b["length"]] = torch.from_numpy(b["motion"])
    length = torch.tensor([b["length"] for b in batch])
    return dict(motion=motion, length=length, mask=torch.arange(T)[None] < length[:, None],
                caption=[b["caption"] for b in batch], tokens=[b["tokens"] for b in batch],
                id=[b["id"] for b in batch])


def dataloader(ds: HumanML3D, batch_size: int, shuffle: bool = True, seed: int = 0, drop_last: bool = False):
    g = torch.Generator().manual_seed(seed)
    return torch.utils.data.DataLoader(ds, batch_size=batch_size, shuffle=shuffle, collate_fn=collate,
                                       generator=g, drop_last=drop_last)
