"""Files that appear whole or not at all: written under a temporary name, then renamed.

Builds and results use `replacing`, so an interrupted or failed write, a full
disk or a second process writing the same file never leaves a file cut short
under the final name.  `locked` serialises the builds of one folder between
processes; `scratch_folder` makes a temporary folder that a later process removes if this one is killed.
"""

from __future__ import annotations

import fcntl
import os
import secrets
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def replacing(path: Path | str) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix), renamed to ``path`` when the block succeeds.

    On an exception the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.part{path.suffix}")
    try:
        yield temporary
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


@contextmanager
def locked(folder: Path | str) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (its file ``.lock``) against other processes."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def scratch_folder(prefix: str) -> Path:
    """A new folder ``<prefix>-<pid>-<random>`` in the temporary folder, for this process to remove.

    A process killed with SIGKILL removes nothing: so each call first removes the folders and files of
    ``prefix`` that this user's processes, now gone, left behind (their pid names no running process).
    """
    root = Path(tempfile.gettempdir())
    for left in root.glob(f"{prefix}-*"):
        pid = left.name[len(prefix) + 1:].partition("-")[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _running(int(pid)):
            try:
                if left.lstat().st_uid != os.getuid():
                    continue
                if left.is_dir() and not left.is_symlink():
                    shutil.rmtree(left)
                else:
                    left.unlink()
            except OSError:  # another process took it first, or it is not ours to remove
                continue
    return Path(tempfile.mkdtemp(prefix=f"{prefix}-{os.getpid()}-", dir=root))


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's
        return True
    return True
