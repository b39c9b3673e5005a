"""Keeping numba's on-disk cache of legsim's compiled kernels in step with their sources.

numba caches each compiled function in ``__pycache__`` beside its module and checks only
that module's own source: a kernel that calls a kernel of another module keeps running the
old callee after that module changes (an edited checkout, an updated editable install).
:func:`refresh` fingerprints every kernel module, with the numba and Python versions, and
deletes the cached kernels when the fingerprint differs from the one stored beside them,
so that they are compiled again from the current sources. It runs before any kernel is
compiled (``legsim.physics`` and ``legsim.robots.terrain`` call it when imported), costs a
hash of about 200 kB of source, and does nothing where the package cannot be written.
"""

from __future__ import annotations

import hashlib
import os
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

__all__ = ["KERNEL_MODULES", "fingerprint", "refresh", "engine_cached", "COMPILE_NOTICE"]

#: what a run says before it compiles the engine (the first run after an install or an edit)
COMPILE_NOTICE = (
    "legsim: compiling its kernels, once, one to two minutes (make setup or `legsim warmup` does it "
    "ahead); later runs load them from the cache"
)

#: the modules (relative to the package) with compiled kernels or code they call
KERNEL_MODULES = (
    "compiled.py",
    "physics/soil.py",
    "physics/regions.py",
    "physics/contact.py",
    "physics/engine.py",
    "physics/control.py",
    "physics/feedback.py",
    "physics/reflex.py",
    "physics/timing.py",
    "physics/adaptation.py",
    "physics/balance.py",
    "physics/lookahead.py",
    "physics/heading.py",
    "physics/native.py",
    "robots/terrain.py",
    "gaits/cpg_kernel.py",
    "analysis/metrics.py",
)
STAMP = "legsim-kernels.sha256"
_refreshed: list[bool] = []  # (legsim's package was checked in this process)


def fingerprint(root: Path) -> str:
    """SHA-256 of the kernel modules' sources under ``root`` and of the numba and Python versions."""
    h = hashlib.sha256()
    try:
        h.update(version("numba").encode())
    except PackageNotFoundError:
        pass
    h.update(sys.version.encode())
    for rel in KERNEL_MODULES:
        path = root / rel
        h.update(rel.encode())
        h.update(path.read_bytes() if path.is_file() else b"")
    return h.hexdigest()


def refresh(root: Path | None = None) -> bool:
    """Delete the cached kernels under ``root`` (default: legsim's package) if their sources
    changed since they were cached. Returns whether it deleted (or found nothing to keep)."""
    if root is None:  # legsim's own kernels: checked once per process
        if _refreshed:
            return False
        _refreshed.append(True)
        root = Path(__file__).resolve().parent
    root = Path(root)
    digest = fingerprint(root)
    stamp = root / "physics" / "__pycache__" / STAMP
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for folder in {(root / rel).parent / "__pycache__" for rel in KERNEL_MODULES}:
        for cached in list(folder.glob("*.nbi")) + list(folder.glob("*.nbc")):
            try:
                cached.unlink()
            except OSError:
                pass  # (read-only or already gone: numba then recompiles or uses what it can read)
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:
        pass
    return True


def engine_cached(root: Path | None = None) -> bool:
    """Whether the engine's compiled loop is in numba's cache (else the next run compiles it)."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    return any((root / "physics" / "__pycache__").glob("engine.engine_loop-*.nbi"))
