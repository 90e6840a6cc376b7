"""What people look at and reuse of a finished prediction: the results folder.

:func:`write_results` writes, atomically, ``trajectory.csv``, ``summary.json``
(``comparison.json``), OpenSim's ``model.osim``, ``motion.mot``, ``grf.mot`` and
``external_loads.xml``, PNG figures, ``animation.gif``, ``snapshots.png`` and a
self-contained ``report.html``, from :class:`RunResult` objects (see :mod:`.run` for the
trajectory's keys and :mod:`.folder` for the layout).
"""

from sitstand.report.folder import check_output_folder, write_results
from sitstand.report.run import RunResult, split_device_chain

__all__ = ["RunResult", "check_output_folder", "split_device_chain", "write_results"]
