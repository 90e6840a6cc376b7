"""Virtual experiments at scale: sweeps of scenarios over subjects, devices and weak joints.

``load_spec(path)`` reads a sweep file (:mod:`sitstand.batch.spec`), ``expand(spec)``
lists its cases with their content hashes (:mod:`sitstand.batch.cases`),
``run_sweep(spec, out)`` solves them on Dask and keeps the results resumably
(:mod:`sitstand.batch.run`, :mod:`sitstand.batch.store`), and ``write_report(folder)``
answers the population questions from the results (:mod:`sitstand.batch.report`).
See ``docs/sweeps.md``.
"""

from sitstand.batch.cases import Case, Expansion, case_id, expand
from sitstand.batch.run import SweepReport, results_table, run_sweep, solve_case, structure_key
from sitstand.batch.spec import KEYS, SweepSpec, Vary, load_spec, parse_spec, resolve
from sitstand.batch.store import Journal, read_journal, read_results

__all__ = [
    "KEYS",
    "Case",
    "Expansion",
    "Journal",
    "SweepReport",
    "SweepSpec",
    "Vary",
    "case_id",
    "expand",
    "load_spec",
    "parse_spec",
    "read_journal",
    "read_results",
    "resolve",
    "results_table",
    "run_sweep",
    "solve_case",
    "structure_key",
]
