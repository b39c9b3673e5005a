"""A run directory holds one run: checked before simulating, locked while written, replaced whole.

``legsim run --out DIR`` writes its files through :class:`RunDirectory`:

* :meth:`RunDirectory.check`, before the simulation: DIR is not a file, its parent can be
  written, and DIR is new, empty or a previous legsim run (so that replacing it loses
  nothing else);
* the lock (``with RunDirectory(DIR):``): a second writer to the same DIR fails at once with
  a message, instead of both writing the same files;
* :meth:`RunDirectory.commit`: the new run is written into a temporary directory beside
  DIR, then swapped in by renames; the old run stays intact until the new one is complete,
  and its other artifacts (a video, a report, plots) go with it. A full disk or another
  write error leaves the previous run as it was and raises :class:`OutputError`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

from legsim.errors import OutputError

__all__ = [
    "RunDirectory",
    "RUN_FILES",
    "RUN_SUFFIXES",
    "check_writable",
    "check_output_file",
    "check_directory",
    "atomic_path",
    "write_atomic",
    "lock_file",
    "study_lock",
]

#: what a legsim run directory may hold
RUN_FILES = {
    "result.npz",
    "summary.json",
    "config.toml",
    "video.mp4",
    "report.html",
    "plots",
    "inverse.npz",
    "inverse.csv",
    "inverse.png",
    "inverse.json",
    "video.json",
}
#: file kinds a run directory may also hold (videos of its run, under any name)
RUN_SUFFIXES = {".mp4", ".gif"}


def check_writable(path: Path) -> None:
    """Raise :class:`OutputError` unless ``path`` could be created or replaced (its nearest existing
    parent is a writable directory, outside /proc)."""
    probe = path.parent
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK) or str(path.resolve()).startswith("/proc"):
        raise OutputError(f"--out {path}: cannot write under {probe}; choose a writable place")


def check_directory(path: Path) -> None:
    """An output directory's place (a study's, a run's), checked before the work that fills it
    (:class:`OutputError`): not a file, and writable."""
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {path}: this is a file, not a directory; choose a directory for the results")
    check_writable(path)


def check_output_file(path: Path) -> None:
    """An output file's place, checked before the work that fills it (:class:`OutputError`)."""
    if path.is_dir():
        raise OutputError(f"--out {path}: this is a directory; give a file name, e.g. {path / 'tuned.toml'}")
    check_writable(path)


@contextlib.contextmanager
def atomic_path(path: Path):
    """A temporary path beside ``path`` (hidden, named after it and this process), renamed onto
    ``path`` when the block succeeds and removed if it fails: a partial file never looks valid."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path: Path, write, mode: str = "w") -> None:
    """``write(f)`` on a file opened in ``mode`` (``"w"``: text, ``"wb"``: bytes) at a temporary
    path, then renamed onto ``path`` (:func:`atomic_path`)."""
    with atomic_path(Path(path)) as tmp:
        with tmp.open(mode, **({"newline": ""} if mode == "w" else {})) as f:
            write(f)


def lock_file(path: Path, busy: str):
    """An exclusive advisory lock on ``path`` (created; its parent too), held until the returned file
    is closed (None where the platform has no locks); raise :class:`OutputError` with ``busy`` at once
    if another process holds it."""
    try:
        import fcntl
    except ImportError:  # (no advisory locks on this platform)
        return None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(path, "a+")
    except OSError as e:
        raise OutputError(f"{busy.split(':')[0]}: cannot create the lock {path}: {e.strerror or e}") from None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        lock.close()
        raise OutputError(busy) from None
    try:
        lock.seek(0)
        lock.truncate()
        # who holds it, for the message a second process gets (unbuffered: nothing left to flush on a close)
        os.write(lock.fileno(), f"{os.getpid()}\n".encode())
    except OSError as e:  # (a full disk: the lock is held all the same, its holder's pid unwritten)
        lock.close()
        raise OutputError(
            f"{busy.split(':')[0]}: cannot write the lock {path}: {e.strerror or e}; free space or choose another place"
        ) from None
    return lock


@contextlib.contextmanager
def study_lock(directory: Path):
    """Hold a study directory's lock (``DIR/.legsim.lock``) for the block: a second sweep or optimisation
    into it fails at once, naming the process that holds it."""
    path = Path(directory) / ".legsim.lock"
    holder = ""
    try:
        holder = path.read_text().strip()
    except OSError:
        pass
    lock = lock_file(
        path,
        f"--out {directory}: another legsim study is running in this directory now"
        + (f" (process {holder})" if holder else "")
        + "; wait for it or choose another --out",
    )
    try:
        yield
    finally:
        if lock is not None:
            lock.close()


def _run_file(entry: Path) -> bool:
    return (entry.name in RUN_FILES or entry.suffix.lower() in RUN_SUFFIXES) or entry.name.startswith(".")


class RunDirectory:
    """The output directory of one run (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock = None

    def check(self) -> None:
        """Raise :class:`OutputError` if the run could not be written to this directory."""
        p = self.path
        check_directory(p)
        if p.is_dir():
            others = sorted(e.name for e in p.iterdir() if not _run_file(e))
            if others:
                raise OutputError(
                    f"--out {p}: the directory holds other files ({', '.join(others[:3])}"
                    f"{', ...' if len(others) > 3 else ''}), not a legsim run; a run replaces its "
                    "directory whole, so choose a new or empty one"
                )

    def __enter__(self) -> RunDirectory:
        self.check()
        parent = self.path.parent if str(self.path.parent) else Path(".")
        self._lock = lock_file(
            parent / f".{self.path.name}.lock",
            f"--out {self.path}: another legsim process is writing this directory now; "
            "wait for it or choose another --out",
        )
        return self

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            self._lock.close()  # (closing releases the lock)
            self._lock = None

    def commit(self, write) -> Path:
        """``write(tmp_dir)`` writes the run; then it replaces this directory whole.

        Raises:
            OutputError: the run could not be written (a full disk, permissions); the
                previous run, if any, is untouched.
        """
        p = self.path
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.parent / f".{p.name}.new-{os.getpid()}"
        old = p.parent / f".{p.name}.old-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            tmp.mkdir()
            write(tmp)
            if p.exists():
                os.replace(p, old)
            os.replace(tmp, p)
        except OSError as e:
            shutil.rmtree(tmp, ignore_errors=True)
            if old.exists() and not p.exists():
                os.replace(old, p)  # put the previous run back
            raise OutputError(
                f"could not write the results to {p}: {e.strerror or e}; "
                "the previous results there, if any, are untouched"
            ) from None
        shutil.rmtree(old, ignore_errors=True)
        return p
