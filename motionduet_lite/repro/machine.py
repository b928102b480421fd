"""The machine a stage ran on, for the stage log and shard manifests: CPU model and the flags that change code
paths, core count, torch and numpy builds and their BLAS, and (where rendering ran) the Mesa/llvmpipe build.

    machine()                 {"cpu", "cores", "torch", "numpy", "cpu_flags", "blas"}
    machine(rendered=True)    ... and "gl": {"renderer", "mesa", ...}
"""
from __future__ import annotations

import functools
import os
import platform
import re
import subprocess

import numpy as np
import torch

from .. import io as mio
from ..render import job

# the CPU flags that change which code paths numpy, BLAS, torch and llvmpipe take (the rest are summarised by a hash)
_FLAGS = ("sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512bw", "avx512vl", "avx512_vnni", "avx512_bf16",
          "avx512_fp16", "amx_tile", "amx_bf16", "neon", "asimd", "sve")


@functools.lru_cache(maxsize=None)
def _machine_base() -> tuple:
    cpu, flags = platform.processor() or "unknown", []
    try:
        with open("/proc/cpuinfo") as f:
            info = f.read().splitlines()
        cpu = next((ln.split(":", 1)[1].strip() for ln in info if ln.startswith("model name")), cpu)
        flags = next((ln.split(":", 1)[1].split() for ln in info if ln.split(":")[0].strip() in ("flags", "Features")),
                     [])
    except OSError:
        pass
    out = {"cpu": cpu, "cores": os.cpu_count(), "torch": torch.__version__,
           "cpu_flags": {"arch": platform.machine(), "simd": [f for f in _FLAGS if f in flags],
                         "all_sha256": mio.sha256_bytes(" ".join(sorted(flags)).encode())[:12] if flags else "unknown"},
           "numpy": np.__version__, "blas": _blas()}
    return tuple(out.items())


def _blas() -> dict:
    """torch's BLAS (its build configuration and the CPU capability it dispatches to) and numpy's (its build
    configuration, and the library loaded at run time with the core type it picked, from threadpoolctl)."""
    out = {}
    try:
        conf = torch.__config__.show()
        out["torch"] = {"blas": (re.findall(r"BLAS_INFO=(\w+)", conf) or ["unknown"])[0],
                        "cpu_capability": torch.backends.cpu.get_cpu_capability()}
    except Exception:                                     # noqa: BLE001 - a record, never a failure
        out["torch"] = "unknown"
    try:
        dep = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        out["numpy"] = {"name": dep.get("name"), "version": dep.get("version")}
    except Exception:                                     # noqa: BLE001
        out["numpy"] = "unknown"
    try:
        import threadpoolctl
        out["loaded"] = [{k: i.get(k) for k in ("internal_api", "version", "architecture")}
                         for i in threadpoolctl.threadpool_info() if i.get("user_api") == "blas"]
    except Exception:                                     # noqa: BLE001
        pass
    return out


def gl_info() -> dict:
    """The OpenGL renderer and the Mesa version, read cheaply: the renderer string of a renderer already open in
    this process (render workers are other processes, so usually none), the Mesa version from the libraries this
    process has loaded (libgallium-<version>.so), or else from the system's package list; "unknown" otherwise."""
    renderer = "unknown"
    r = job._W.get("renderer")
    if r is not None:
        try:
            renderer = r.gl_renderer or renderer
        except Exception:                                 # noqa: BLE001
            pass
    mesa = "unknown"
    try:
        with open("/proc/self/maps") as f:
            found = re.findall(r"libgallium-([\w.~+-]+?)\.so", f.read())
        if found:
            mesa = found[0]
    except OSError:
        pass
    if mesa == "unknown":
        try:
            res = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "libegl-mesa0"], capture_output=True,
                                 text=True, timeout=5)
            mesa = res.stdout.strip() if res.returncode == 0 and res.stdout.strip() else mesa
        except (OSError, subprocess.SubprocessError):
            pass
    return {"renderer": renderer, "mesa": mesa,
            "cpu_caps_override": os.environ.get("GALLIUM_OVERRIDE_CPU_CAPS", "")}


def machine(rendered: bool = False) -> dict:
    """The machine a stage ran on: CPU model, a summary of its instruction-set flags, core count, torch and numpy
    versions and their BLAS, and (rendered=True: the render stage) the OpenGL renderer / Mesa version. Trained
    bytes follow the CPU's arithmetic (a rerun on another CPU model differs from the first steps on, README), so
    the stage log records it."""
    out = dict(_machine_base())
    out["blas"] = dict(out["blas"])
    if rendered:
        out["gl"] = gl_info()
    return out


