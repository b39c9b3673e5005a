"""Input files (configurations, robot files, height fields): regular files of bounded size, checked
before they are read, so that a device, a FIFO or a huge file is a message, never a hang."""

from __future__ import annotations

import stat
from pathlib import Path

__all__ = ["check_input_file", "CONFIG_BYTES", "ROBOT_BYTES", "HEIGHTFIELD_BYTES"]

#: the largest configuration file read, bytes
CONFIG_BYTES = 4 * 2**20
#: the largest robot file (MJCF, URDF) read, bytes
ROBOT_BYTES = 64 * 2**20
#: the largest height-field file read, bytes
HEIGHTFIELD_BYTES = 256 * 2**20


def check_input_file(path: Path, what: str, limit: int, error) -> Path:
    """``path`` if it is a regular file of at most ``limit`` bytes, else raise ``error(message)``
    naming ``what`` (the field or argument that gave it) and the fix."""
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(f"{what}: {path} does not exist") from None
    except OSError as e:
        raise error(f"{what}: cannot read {path}: {e.strerror or e}") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{what}: {path} is a directory; give a file") from None
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{what}: {path} is not a regular file (a device, FIFO or socket); give a file") from None
    if info.st_size > limit:
        raise error(
            f"{what}: {path} is {info.st_size / 2**20:.1f} MiB, more than the {limit / 2**20:.0f} MiB "
            "legsim reads; is it the right file?"
        ) from None
    return path
