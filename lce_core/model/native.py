"""Hand-written C loops of the hot pointwise work, compiled once per machine.

The compiler is the one FFCx uses as well ($CC, else `cc`); the shared
library is cached under $XDG_CACHE_HOME/lce_core (else ~/.cache/lce_core),
keyed by the source and the local headers it includes, the flags and the
processor (its model and feature flags: the code is built for the host,
-march=native, about 15 % faster on the branch update than portable code,
and a cache in a home directory may be shared by unlike cluster nodes), and
written atomically so concurrent ranks never load half a file. No
-ffast-math: a NaN from an invalid state must reach the convergence checks.

Only the build lives here; the bindings (cffi declarations and Python calls)
live with each kernel, e.g. `lce_core.model.branch_kernel`.
"""

from __future__ import annotations

import hashlib
import os
import platform
import re
import shlex
import subprocess
import tempfile
from pathlib import Path

FLAGS = ["-O3", "-march=native", "-fno-math-errno", "-shared", "-fPIC"]
_LOCAL_INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.MULTILINE)


def cache_root() -> Path:
    """$XDG_CACHE_HOME, else ~/.cache: where every compiled kernel of the project is kept."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")


def cache_dir() -> Path:
    return cache_root() / "lce_core"


def processor() -> str:
    """The processor model and feature flags (what -march=native compiles for)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor()
    # x86: model name, flags; ARM: CPU implementer, part, Features (no model name there)
    fields = ("model name", "flags", "CPU implementer", "CPU part", "Features")
    keep = sorted({ln.split(":", 1)[0].strip() + ":" + ln.split(":", 1)[-1] for ln in lines if ln.startswith(fields)})
    return "\n".join(keep) or platform.processor() or platform.machine()


def local_headers(source: Path) -> list[Path]:
    """The files a C source includes with #include "..." (beside it; one level, as branches.c needs)."""
    return [source.with_name(name) for name in _LOCAL_INCLUDE.findall(source.read_text())]


def build(source: Path) -> Path:
    """The shared library of one C file (compiled on first use, then taken from the cache).

    The cache key covers the included local headers as well: a declaration
    changed there must rebuild the library.
    """
    source = Path(source)
    text = "\n".join(p.read_text() for p in [source, *local_headers(source)])
    cc = os.environ.get("CC") or "cc"
    key = hashlib.sha256(" ".join([text, cc, *FLAGS, platform.machine(), processor()]).encode()).hexdigest()[:16]
    cache = cache_dir()
    so = cache / f"{source.stem}-{key}.so"
    if not so.exists():
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache) as tmp:
            out = Path(tmp) / so.name
            cmd = [*shlex.split(cc), *FLAGS, str(source), "-o", str(out), "-lm"]
            try:
                subprocess.run(cmd, check=True, capture_output=True, text=True)
            except (OSError, subprocess.CalledProcessError) as exc:
                detail = getattr(exc, "stderr", "") or str(exc)
                raise RuntimeError(f"compiling {source.name} with {cc!r} failed: {detail.strip()}") from exc
            os.replace(out, so)
    return so
