"""Making a results folder appear whole or not at all."""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
from pathlib import Path


def new_partial(final: Path) -> Path:
    """Create the hidden sibling folder in which ``final`` is written, and return it.

    Its name, ``.<name>.partial-<pid>@<host>-XXXXXXXX``, says who writes it; the partial
    folders of ``final`` that a process of this host left behind when it was killed (its
    pid no longer runs) are deleted first, so that killed runs do not pile up.
    """
    parent = final.absolute().parent
    host = socket.gethostname()
    prefix = f".{final.name}.partial-"
    for old in parent.glob(f"{prefix}*@{host}-*"):
        pid = old.name[len(prefix):].split("@", 1)[0]
        if pid.isdigit() and not _running(int(pid)) and old.is_dir():
            shutil.rmtree(old, ignore_errors=True)
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}@{host}-", dir=parent))


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def swap_in(partial: Path, final: Path) -> None:
    """Rename the finished folder ``partial`` to ``final``.

    An existing ``final`` is first renamed into a hidden sibling, then deleted, so that at
    every instant ``final`` is either the old folder or the new one, never half of either.
    """
    if not final.exists():
        os.rename(partial, final)
        return
    trash = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
    os.rename(final, trash / final.name)
    os.rename(partial, final)
    shutil.rmtree(trash, ignore_errors=True)
