"""Safe file writing: every artifact is written to a temporary name and renamed, so an interrupted job never
leaves a half-written file behind, and every artifact can carry its config as JSON beside it.

A write that fails for a reason outside the program (a full disk, a read-only or unwritable folder) raises
`WriteError`: one line naming the path the caller asked for (never the temporary name), after the temporary
file is removed, so nothing partial is left and rerunning the job resumes it. The CLI prints that line."""
from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)


# failures that come from the machine, not the program: reported as one line naming the user's path
_WRITE_FAULTS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM}


class WriteError(OSError):
    """Writing `filename` failed (disk full, read-only or unwritable folder). `strerror` is the short reason;
    str() is one line naming the file, the reason and what to do."""

    kept: str | None = None     # what a resumable job keeps on purpose (write_error's `kept`)

    def __str__(self) -> str:
        hint = ("free some space" if self.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
                else "choose a writable folder or fix its permissions")
        left = self.kept or "nothing partial was left there"
        return f"cannot write {self.filename}: {self.strerror}; {left} ({hint}, then rerun the same command)"


def write_error(path: str | os.PathLike, e: OSError, kept: str | None = None) -> WriteError:
    """The one-line WriteError for a failed write of `path` (the path the caller asked for). kept: what a
    resumable job leaves on purpose (e.g. a staging folder of finished work), said instead of "nothing partial"."""
    reason = os.strerror(e.errno) if e.errno in _WRITE_FAULTS else (e.strerror or str(e))
    err = WriteError(e.errno, reason, str(path))
    err.kept = kept
    return err


def is_write_fault(e: BaseException, *names) -> bool:
    """True for an OSError that means the disk or folder refused a write (not, e.g., a missing input file).
    Permission errors count only when they concern one of `names` (or name no file)."""
    if isinstance(e, WriteError):
        return True
    if not isinstance(e, OSError) or e.errno not in _WRITE_FAULTS:
        return False
    if e.errno in (errno.EACCES, errno.EPERM):
        return e.filename is None or any(str(e.filename) == str(n) for n in names)
    return True


def _mkdir(folder: Path, path: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        if e.errno in _WRITE_FAULTS:
            raise write_error(path, e) from e
        raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside `path` (same suffix, so writers that go by it still work); on success it is
    renamed onto `path` (atomic on POSIX), on any error it is removed. For libraries that write to a path.

        with atomic_path("figures/x.gif") as tmp:
            anim.save(tmp)
    """
    path = Path(path)
    _mkdir(path.parent, path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    except OSError as e:
        if e.errno in _WRITE_FAULTS:
            raise write_error(path, e) from e
        raise
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)   # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if is_write_fault(e, tmp, path, path.parent):
            raise write_error(path, e) from e
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes, fsync: bool = True) -> Path:
    """Write `data` to `path` through a temporary file in the same folder, then rename (atomic on POSIX).
    fsync=False skips flushing to the disk (still atomic for the program; for many small files whose
    build has its own commit point)."""
    with atomic_path(path) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_TRUNC)
        try:
            view = memoryview(data)
            while view:                      # os.write may write less than asked (and is where ENOSPC shows)
                view = view[os.write(fd, view):]
            if fsync:
                os.fsync(fd)
        finally:
            os.close(fd)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def _to_jsonable(obj: Any) -> Any:
    """obj as JSON values (a dataclass: every field)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def save_json(path: str | os.PathLike, obj: Any, indent: int | None = 1) -> Path:
    """Atomically write `obj` (dicts, lists, dataclasses, numpy scalars) as JSON."""
    return atomic_write_text(path, json.dumps(_to_jsonable(obj), indent=indent, sort_keys=False) + "\n")


def load_json(path: str | os.PathLike) -> Any:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"expected a JSON file at {path}, found nothing")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not valid JSON ({e}); delete it and rerun the step that writes it") from e


def save_npy(path: str | os.PathLike, array: np.ndarray) -> Path:
    """Atomically write one array in .npy format (bytes are deterministic for equal arrays)."""
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(array), allow_pickle=False)
    return atomic_write_bytes(path, buf.getvalue())


def load_npy(path: str | os.PathLike) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"expected an .npy array at {path}, found nothing")
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:
        if "allow_pickle" in str(e) or "Python objects" in str(e):
            raise ValueError(f"{path}: holds a pickled object array; this project loads only plain numeric .npy "
                             "arrays (np.load allow_pickle=False: unpickling can run code)") from None
        raise ValueError(f"{path} is not a readable .npy file ({e}); it may be truncated: delete it and rerun") from e


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def omit_default_fields(cls) -> dict[str, Any]:
    """{name: default} of the dataclass `cls`'s fields declared with metadata {"hash": "omit_default"}: fields added
    later whose default is the behaviour before them (config_hash leaves them out at it; older files lack them)."""
    return {f.name: f.default for f in dataclasses.fields(cls) if f.metadata.get("hash") == "omit_default"}


def _hash_view(obj: Any) -> Any:
    """obj as JSON values for hashing: like _to_jsonable, except that a dataclass field declared with
    metadata {"hash": "omit_default"} is left out while it holds its default (so adding such a field keeps
    every existing cache key and shipped config hash)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        omitted = omit_default_fields(type(obj))
        return {f.name: _hash_view(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not (f.name in omitted and getattr(obj, f.name) == omitted[f.name])}
    if isinstance(obj, dict):
        return {str(k): _hash_view(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_hash_view(v) for v in obj]
    return _to_jsonable(obj)


def hash_view(cfg: Any) -> Any:
    """The config as config_hash sees it (JSON values, omit_default fields at their default left out): what a
    shipped config.json stores, so the stored dict hashes as the config does."""
    return _hash_view(cfg)


def config_hash(cfg: Any, n: int = 12) -> str:
    """Short stable hash of a config (dataclass or dict), used to key caches: every field counts (except one
    declared omit_default while at its default, _hash_view)."""
    text = json.dumps(_hash_view(cfg), sort_keys=True)
    return sha256_bytes(text.encode())[:n]
