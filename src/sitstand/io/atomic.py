"""Making a results folder appear whole or not at all."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path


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
