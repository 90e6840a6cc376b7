"""What people look at and reuse of a finished prediction: the results folder.

:func:`write_results` writes, atomically, ``trajectory.csv``, ``summary.json``
(``comparison.json``), OpenSim's ``model.osim``, ``motion.mot``, ``grf.mot`` and
``external_loads.xml``, PNG figures, ``animation.gif``, ``snapshots.png`` and a
self-contained ``report.html``, from :class:`RunResult` objects (see :mod:`.run` for the
trajectory's keys and :mod:`.folder` for the layout).

The names below are imported on first use: a submodule (``sitstand.report.parallel``,
say) is then importable without the folder's writers and their SciPy and matplotlib
(0.66 s of imports).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sitstand.report.folder import check_output_folder, write_results
    from sitstand.report.run import RunResult, split_device_chain

_WHERE = {"check_output_folder": "folder", "write_results": "folder", "RunResult": "run",
          "split_device_chain": "run"}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"sitstand.report.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'sitstand.report' has no attribute {name!r}")


__all__ = ["RunResult", "check_output_folder", "split_device_chain", "write_results"]
