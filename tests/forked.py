"""A test's independent cases side by side on the machine's cores (forked processes).

The long tests over 20 subjects solve each subject on its own, and CI's machine has two
cores where pytest uses one. ``side_by_side(case, items)`` runs ``case(item)`` for each
item in forked children (:func:`sitstand.report.parallel.run_jobs`; a child's failed
assertion fails the test with the child's traceback) and returns the return values in
the order of ``items``; each child starts from the parent's state as it is, so the
results are those of the same calls one after the other.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import partial
from typing import Any

from sitstand.report.parallel import run_jobs


def side_by_side(case: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
    return run_jobs([partial(case, item) for item in items])
