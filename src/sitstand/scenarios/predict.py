"""Predicting a rise: build the problem once, solve from several starts, report.

``prepare(scenario)`` builds the optimisation problem (once per structure);
``Predictor.predict(scenario)`` solves it for that scenario's numbers (a new subject of
the same structure re-solves without rebuilding) and returns a :class:`Prediction`: the
solver's outcome, every time series of the solution (``trajectory``, units in the
names), and the summary metrics (``summary``, the keys other programs read).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from sitstand import __version__
from sitstand.body.human import three_link_body
from sitstand.errors import InputError
from sitstand.optimize import (
    BoundaryConditions,
    CompiledProblem,
    Duration,
    Problem,
    SolveResult,
    build,
    criterion,
    random_starts,
    solve_starts,
)
from sitstand.optimize.abandon import ABANDON_AFTER
from sitstand.optimize.multistart import Start, distinct_optima
from sitstand.optimize.solve import initial_x
from sitstand.scenarios.model import (
    ScenarioModel,
    cop_window,
    feet_contact_constraints,
    parameters_for,
    scenario_model,
    structure_key,
)
from sitstand.scenarios.scenario import HUMAN_JOINTS, Scenario, load_preset
from sitstand.scenarios.validity import Check, audit, verdict

PEAK_TOLERANCE = 1e-6
"""Relative margin within which an aided peak torque counts as not higher than unaided."""
DENSE_SAMPLES = 201
"""Samples of the reported trajectory (uniform in time, both ends included)."""
RELAXED_OPTIMA = 3
"""When the feet's contact rows bind, the full problem starts from this many of the
relaxed problem's best distinct optima (see :class:`Predictor`)."""


@dataclass
class Predictor:
    """A scenario's problem, built once; re-solved for other subjects of the same shape.

    **Contact rows are tried relaxed first.** Feet on the floor (``feet = "contact"``)
    add five rows per sample (vertical force, centre of pressure, friction), which are
    often all inactive (the unaided rise's CoP stays centimetres from heel and toe) yet
    triple IPOPT's iterations. So the problem is built twice: ``relaxed`` without those
    rows (left out of g, ``Problem.left_out``, but computed: the two share their
    compiled functions but for the constraint Jacobian), and the full one (``compiled``,
    built on first use). Every prediction solves the relaxed problem first and audits
    its best motion with every check of the full scenario on the dense grid; if all
    pass, that motion satisfies the full problem's constraints, so it is also a local
    optimum of the full problem (its feasible set is a subset of the relaxed one's), and
    it is the answer. Otherwise the full problem is solved from the relaxed problem's
    best ``RELAXED_OPTIMA`` distinct optima (every start, the named motions' too, went
    through the relaxed problem first). The summary's ``solver.feet_contact_rows`` says
    which: ``"relaxed"`` (inactive, verified), ``"imposed"`` or ``"none"`` (pinned
    feet). Where IPOPT found the relaxed problem infeasible from every start, so is the
    full one, and it is not solved: the status is ``"infeasible"``, the rows
    ``"relaxed"``, and the message says so.

    **Strength rows likewise** (``[limits] capacity``): six rows per sample whose
    capacities are costly to evaluate and, from random starts, hard to satisfy (hundreds
    of iterations where the relaxed problem takes ten). The relaxed problem leaves them out
    too; the audit checks the relaxed optimum's torques against the subject's strength on
    the dense grid (:func:`sitstand.body.strength.torque_bounds`); if they fail, the full
    problem starts from the default start and the named motions only (the relaxed optima
    lie beyond the person's strength and are poor starts). ``solver.strength_rows`` says
    ``"relaxed"``, ``"imposed"`` or ``"none"`` (capacity off).
    """

    scenario: Scenario
    model: ScenarioModel
    problem: Problem
    build_time_s: float
    relaxed: Predictor | None = None
    jit: bool = True
    _compiled: CompiledProblem | None = None
    ipopt_options: dict[str, Any] | None = None
    _key: str | None = None

    @property
    def compiled(self) -> CompiledProblem:
        """The full problem, every constraint (built on first use, and again once the
        optimised libraries a build with an empty compiled-C cache waited for are there:
        the same numbers, faster; :meth:`CompiledProblem.upgradable`)."""
        if self._compiled is None or self._compiled.upgradable():
            start = time.perf_counter()
            # The relaxed build's compiled functions are this one's but the Jacobian.
            twin = self.relaxed._compiled if self.relaxed is not None else None
            self._compiled = build(self.problem, jit=self.jit, ipopt_options=self.ipopt_options,
                                   twin=twin)
            self.build_time_s += time.perf_counter() - start
        return self._compiled

    def predict(
        self,
        scenario: Scenario | None = None,
        starts: int | None = None,
        processes: int = 2,
        start_from: Prediction | Sequence[Prediction] | None = None,
    ) -> Prediction:
        """Solve for ``scenario`` (default: the one built for) from its seeded starts.

        Args:
            start_from: predictions of the same task (boundary conditions, duration,
                segments), e.g. the unaided rise for the aided one: each one's motion
                (and the values of its design variables that this problem has too) is
                one more start, after the seeded ones (the co-design's problem has
                several local optima, and the person's own unaided rise is a natural
                start that the random ones can miss).
        """
        sc = scenario or self.scenario
        self._check_structure(sc)
        numbers = _numbers(sc)
        n_starts = sc.starts if starts is None else starts
        if start_from is None:
            others: list[tuple[str, dict[str, Any]]] = []
        else:
            chosen = (start_from,) if isinstance(start_from, Prediction) else start_from
            others = [(f"the {o.scenario.name} motion", _motion(o.best)) for o in chosen]
        start = time.perf_counter()
        rows = "none"
        if self.relaxed is not None:
            relaxed = self.relaxed
            results = relaxed._solve_all(sc, numbers, n_starts, processes, others)
            best = _best(results)
            checks, cop = relaxed.audit(sc, best)
            rows = "relaxed"
            if _infeasible_from_every_start(results):
                # The full problem's feasible set is a subset of the relaxed one's, so it
                # has no feasible point that the relaxed problem lacks; from the same
                # starts it ended infeasible too in every case measured (20 of 40 design
                # points), after as long again (a design sweep's too-stiff springs:
                # 7-15 s a point). The relaxed problem's verdict is the answer.
                best.message += _not_imposed(sc)
            elif not (best.success and checks and verdict(checks) is None):
                # The contact rows matter. The relaxed starts have explored the problem's
                # basins; the full problem starts once from each of its best few distinct
                # optima (a contact that binds moves an optimum, it rarely changes its
                # basin). Not again from the raw starts: on the aided-spring preset and 7
                # subjects around it (mass ±20 %, stature ±7 %, either sex), the full
                # solve from the relaxed optimum was always at the best objective found
                # (to 1e-8), from the unaided motion as well, and from the default start 3
                # times of 8 at a worse one (3 185 against 2 441).
                rows = "imposed"
                solved = distinct_optima(results)
                more = [(f"the relaxed optimum {k + 1} (reached from "
                         f"{', '.join(_start_name(m) for m in o.members)})", _motion(o.result))
                        for k, o in enumerate(solved[:RELAXED_OPTIMA])]
                if sc.limits.capacity:
                    # A relaxed optimum beyond the person's strength is a poor start:
                    # measured on the unaided preset with capacity at strengths 1.0 and
                    # 0.8, 156-500 iterations from it against 20-24 from the default start.
                    # So from the default start and the named motions.
                    results = self._solve_all(sc, numbers, 1 if solved else n_starts,
                                              processes, others)
                elif more:
                    results = self._solve_all(sc, numbers, 0, processes, more)
                else:  # no relaxed start succeeded: every start again, on the full problem
                    results = self._solve_all(sc, numbers, n_starts, processes, others)
                best = _best(results)
        else:
            results = self._solve_all(sc, numbers, n_starts, processes, others)
            best = _best(results)
        P = None
        if rows != "relaxed":
            P = self.compiled.arguments(**numbers)["p"]
            checks, cop = self.audit(sc, best, P)
        return self._finish(sc, numbers, rows, best, results, checks, cop, start, P)

    def resolve(self, scenario: Scenario, previous: Prediction) -> Prediction:
        """The prediction for ``scenario`` from one warm solve started at ``previous``.

        Meant for small changes (a slider of the live designer: mass, stature, stiffness,
        ground point, a joint's strength): one solve from ``previous``'s untightened
        solution, primal *and* dual, on the problem that solved ``previous`` (the relaxed
        one when its rows were verified inactive there), by the dense active-set SQP
        (:mod:`sitstand.optimize.sqp`, which carries the active set over), then the
        back-off's walk with the cold solve's rule (:mod:`sitstand.optimize.solve`). If
        the SQP does not converge, or the walk leaves its answer not solved, the
        problem's method (:func:`solve_method`: IPOPT, or the dense interior point with
        IPOPT behind it) solves from ``previous``'s motion, cold: the reference a
        re-solve is held to (the optimum a new solve from that motion reaches).
        ``best.extra["method"]`` says which answered. The answer is audited and reported
        exactly as by :meth:`predict` (trajectory, summary, validity); if the relaxed
        problem's answer fails the audit, the full problem is solved once, from it. No
        multistart: a re-solve follows ``previous``'s local optimum (the co-design has
        several); :meth:`predict` explores, ``resolve`` tracks.

        Args:
            scenario: of this build's structure (else InputError, as :meth:`predict`).
            previous: a prediction of this predictor (any scenario of its structure).
        """
        self._check_structure(scenario)
        numbers = _numbers(scenario)
        start = time.perf_counter()
        info = previous.summary["solver"]
        relaxed = "relaxed" in (info.get("feet_contact_rows"), info.get("strength_rows"))
        checks: list[Check] = []
        cop = None
        if relaxed and self.relaxed is not None:
            cold = solve_method(scenario, self.relaxed.compiled)
            best = self.relaxed.compiled.solve(initial=previous.best, warm_start=True,
                                               method="sqp", cold=cold, **numbers)
            P = self.relaxed.compiled.arguments(**numbers)["p"]
            checks, cop = self.relaxed.audit(scenario, best, P)
            rows = "relaxed"
            if _infeasible_from_every_start([best]):  # as in predict
                best.message += _not_imposed(scenario)
            elif not (best.success and checks and verdict(checks) is None):
                rows = "imposed"  # the rows bind now: the full problem, from the new motion
                best = self.compiled.solve(initial=_motion(best),
                                           method=solve_method(scenario, self.compiled),
                                           **numbers)
        else:
            best = self.compiled.solve(initial=previous.best, warm_start=True, method="sqp",
                                       cold=solve_method(scenario, self.compiled), **numbers)
            rows = "imposed" if self.relaxed is not None else "none"
        best.extra["start"] = "warm: the previous prediction"
        if rows != "relaxed":
            P = self.compiled.arguments(**numbers)["p"]
            checks, cop = self.audit(scenario, best, P)
        return self._finish(scenario, numbers, rows, best, [best], checks, cop, start, P)

    def _check_structure(self, sc: Scenario) -> None:
        if self._key is None:  # the built scenario's key, once (60-80 µs)
            self._key = structure_key(self.scenario)
        if sc is not self.scenario and structure_key(sc) != self._key:
            # A limit the build does not have would silently not be imposed.
            raise InputError(
                f"{sc.name}: its problem's structure differs from the built one "
                f"({self.scenario.name}): rebuild it with prepare()"
            )

    def _finish(
        self, sc: Scenario, numbers: dict[str, Any], rows: str, best: SolveResult,
        results: list[SolveResult], checks: list[Check], cop: dict[str, float] | None,
        start: float, P: np.ndarray | None = None,
    ) -> Prediction:
        """The prediction of a solved motion: its trajectory, summary and validity.
        ``P``: the solving problem's parameter values, if already built (0.15 ms)."""
        solver = self if rows != "relaxed" else self.relaxed
        assert solver is not None
        if P is None:
            P = solver.compiled.arguments(**numbers)["p"]
        wall = time.perf_counter() - start
        x = np.asarray(best.x, dtype=float)
        dense = solver.compiled.evaluate(x, P, np.linspace(0.0, 1.0, DENSE_SAMPLES))
        trajectory = _trajectory(sc, self.model, dense)
        if cop is None:  # not audited (a failed solve): the reported samples' range
            reported = trajectory["cop_x_m"][np.isfinite(trajectory["cop_x_m"])]
            if reported.size:
                cop = {"min": float(reported.min()), "max": float(reported.max())}
        build_time = self.build_time_s + (self.relaxed.build_time_s if self.relaxed else 0.0)
        summary = _summary(sc, self.model, best, results, trajectory, build_time, wall)
        if "arm_torque" in dense["signals"]:
            _add_arms(summary, sc, trajectory, dense["signals"])
        summary["solver"]["feet_contact_rows"] = rows if sc.feet == "contact" else "none"
        summary["solver"]["strength_rows"] = rows if sc.limits.capacity else "none"
        summary.update(capacity_use(sc, trajectory))
        summary.update(_validity_summary(sc, best, checks, cop))
        return Prediction(sc, best, results, trajectory, summary, checks)

    def _solve_all(
        self,
        sc: Scenario,
        numbers: dict[str, Any],
        n_starts: int,
        processes: int,
        others: list[tuple[str, dict[str, Any]]],
    ) -> list[SolveResult]:
        """The default start, ``n_starts − 1`` seeded ones, then each named motion, all
        side by side in ``processes`` workers (:func:`~sitstand.optimize.solve_starts`).
        ``n_starts = 0``: the named motions alone."""
        compiled = self.compiled
        args = compiled.arguments(**numbers)
        jobs: list[Start] = [(None, initial_x(compiled, None, args), None)] if n_starts else []
        if n_starts > 1:
            seeded = random_starts(compiled, n_starts - 1, sc.seed, args=args,
                                   **seeded_draw(sc))
            jobs += [(k, x0, None) for k, x0 in enumerate(seeded)]
        jobs += [(None, initial_x(compiled, motion, args), label) for label, motion in others]
        return solve_starts(compiled, jobs, processes, abandon_after=abandon_after(sc),
                            method=solve_method(sc, compiled), **numbers)[0]

    def evaluate(self, prediction: Prediction, s: np.ndarray) -> dict[str, Any]:
        """A prediction's solved motion and every signal at normalised times ``s``.

        Evaluated on the problem that solved it (the relaxed one when its motion was
        verified there: ``feet_contact_rows`` or ``strength_rows`` is ``"relaxed"``), with the
        prediction's own scenario's numbers, so that any grid (e.g. quadrature nodes) sees
        exactly the reported motion.

        Args:
            prediction: a prediction made by this predictor.
            s: (N,) times over the duration, 0 = start, 1 = end.

        Returns:
            as :meth:`CompiledProblem.evaluate`: ``t`` (N,) s, ``q``/``qd``/``qdd`` (N, 3)
            and ``signals`` (name -> (N, k)).
        """
        info = prediction.summary["solver"]
        relaxed = "relaxed" in (info.get("feet_contact_rows"), info.get("strength_rows"))
        solver = self.relaxed if relaxed and self.relaxed is not None else self
        P = solver.compiled.arguments(**_numbers(prediction.scenario))["p"]
        return solver.compiled.evaluate(
            np.asarray(prediction.best.x, dtype=float), P, np.asarray(s, dtype=float)
        )

    def audit(
        self, scenario: Scenario, best: SolveResult, P: np.ndarray | None = None
    ) -> tuple[list[Check], dict[str, float] | None]:
        """The physical checks of a solution on the dense grid (:mod:`.validity`), and the
        centre of pressure's range there (m from the ankle; None where the feet never
        press). Nothing is audited when the solver failed (the status says so already).

        Args:
            P: the NLP's parameter values (default: ``scenario``'s, as :meth:`predict`
                passes them).
        """
        if not best.success:
            return [], None
        compiled = self.compiled
        if P is None:
            P = compiled.arguments(**_numbers(scenario))["p"]
        ev = compiled.dense_evaluation(best.x, P)  # as the solver's re-check: once
        signals = ev["signals"]
        checks = audit(scenario, self.model, ev["t"], ev["q"], signals,
                       np.asarray(P[: compiled.n_p], dtype=float), best.design, ev["qd"])
        fy = signals["grf"][:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = signals["ground_moment"][:, 0][fy > 0] / fy[fy > 0]
        cop = cop[np.isfinite(cop)]
        cop_range = {"min": float(cop.min()), "max": float(cop.max())} if cop.size else None
        return checks, cop_range


def _not_imposed(sc: Scenario) -> str:
    """The message's note where the relaxed problem's infeasibility is the answer."""
    rows = [what for what, left_out in (("the feet's contact rows", sc.feet == "contact"),
                                        ("the strength rows", sc.limits.capacity)) if left_out]
    return f" (even without {' and '.join(rows)}; the full problem was not solved)"


def _infeasible_from_every_start(results: list[SolveResult]) -> bool:
    """Whether IPOPT ended every start at a point of local infeasibility
    (``Infeasible_Problem_Detected``; not a failed restoration, nor an unconverged run)."""
    return bool(results) and all(r.return_status == "Infeasible_Problem_Detected"
                                 for r in results)


def _numbers(sc: Scenario) -> dict[str, Any]:
    """What may differ from the built scenario, for every solve and evaluation: the
    subject's numbers, the boundary values and the duration (or its bounds)."""
    return {
        "parameters": parameters_for(sc),
        "boundary": _boundary(sc),
        "duration": _duration(sc) if sc.duration_range_s else sc.duration_s,
    }


HANDS_ON_SUPPORT = ("armrests", "grab-bar")
"""The assists whose problems ``"auto"`` leaves to IPOPT (see :func:`solve_method`)."""


def abandon_after(sc: Scenario) -> int | None:
    """From which IPOPT iteration a seeded start of ``sc`` that is still far from feasible
    is abandoned (:mod:`sitstand.optimize.abandon`), or None: never.

    Only the hands on a support, where it was measured: there a seeded start that far
    from feasible at iteration 100 never reached a better optimum than the other starts
    (8 subjects, 56 seeded starts). Not elsewhere: on the pushing device's relaxed
    problem (IPOPT alone, 3 subjects, 7 seeded starts each) 17 of the 18 seeded starts
    that converged were still violating a row by 39-6 400 (its own units) at iteration
    100, and all 18 reached their subject's best optimum, at iterations 211-424.
    """
    kind = sc.assist.kind if sc.assist is not None else None
    return ABANDON_AFTER if kind in HANDS_ON_SUPPORT else None


HANDS_ON_SPREAD = 0.5
"""The seeded starts' ``spread`` on the hands on a support (see :func:`seeded_draw`)."""
PUSHING_DEVICE_SPREAD = 0.5
"""The seeded starts' ``spread`` with the pushing device (see :func:`seeded_draw`)."""


def seeded_draw(sc: Scenario) -> dict[str, Any]:
    """How ``sc``'s seeded starts are drawn: the keywords ``spread`` and ``random_design``
    of :func:`~sitstand.optimize.multistart.random_starts`.

    Everywhere motions uniform in the joint ranges and design values uniform in their
    bounds (the co-design's values are what the device's starts explore), but with the
    pushing device (below) and on the hands on a support: motions at half that spread
    about the straight line, and on the hands the default start's hand-off time and hand
    forces. There the uniform draws put the hands out of the arms' reach for much of the
    rise: measured on the armrests' and the grab bar's relaxed problems, 4 subjects each
    (the preset's and mass ±20 %, stature ±7 %), 8 starts, only 2–4 of 8 starts
    converged (the rest were abandoned) against 5–8 of 8 drawn this way, whose best
    optimum was the same in 5 of the 8 cases and lower in 3 (the armrests' preset
    7 041.99 against 7 043.57, the grab bar's 10 456.99 against 10 537.22, and 13 272.84
    against 13 363.53). With two other seeds on each preset: lower in 2 of 4, the same
    in 1, higher in 1 (the grab bar's 10 537.22, where the uniform draws found
    10 456.99). A multistart stays a sample: 6–8 of 8 starts converged there, 2–4
    before. The 8 starts took 6.3–13.7 s against 14.6–35.4 s on the armrests, 3.1–13.4 s
    against 8.3–16.6 s on the grab bar.
    Either half alone did less: half the spread with random hand forces (the grab bar's
    preset) solved 5 of 8, best 10 537.22; the default hand forces with the full spread
    (the armrests' preset) 4 of 8, best 7 041.99, in 14.9 s.

    And on the pushing device (``device.force = "push"``): motions at half the spread,
    the design values uniform as everywhere. Its push is the inverse dynamics' answer,
    so a uniform draw asks it for forces that violate its rows by 8e3–6e5, and the
    interior point first restores each such start (``InteriorOptions.restoration``)
    and then took 130–430 iterations. Measured December 25 (8 starts, 2 processes), the
    aided preset and 5 subjects around it (mass ±20 %, stature ±6 %) with seed 0, and
    the preset with seeds 1–3: every best optimum the same (to 1.7e-7), 4.2–6.5 → 1.5–2.0 s
    on the subjects and 3.7–5.0 → 1.6–2.9 s on the seeds, 7–8 → 8 of 8 starts solved.
    The spring's starts (the aided-spring preset and 5 subjects) gained nothing (1.4–1.8 s
    against 1.3–2.0 s uniform), at the same optima, so they keep the uniform draws.
    """
    if sc.assist is not None and sc.assist.kind in HANDS_ON_SUPPORT:
        return {"spread": HANDS_ON_SPREAD, "random_design": False}
    if sc.device is not None and sc.device.force == "push":
        return {"spread": PUSHING_DEVICE_SPREAD, "random_design": True}
    return {"spread": 1.0, "random_design": True}


def solve_method(sc: Scenario, compiled: CompiledProblem) -> str:
    """How ``sc``'s starts are solved on ``compiled`` (``Scenario.solver``, the ``method``
    of :func:`~sitstand.optimize.solve.solve`).

    ``"auto"`` is the dense interior point (:mod:`sitstand.optimize.interior`; IPOPT
    where it does not converge) for a problem with per-sample rows, and IPOPT for a
    problem without them and for the hands on a support (:data:`HANDS_ON_SUPPORT`).
    A prediction may solve two problems of one scenario (the relaxed one first), so the
    choice is the problem's. Measured (``docs/speed.md``), IPOPT against the interior
    point from the same starts:

    - Without per-sample rows (the unaided rise's relaxed problem: 45 variables, no
      rows) IPOPT's iterations cost about 0.5 ms and the interior point's more: 0.10 s
      against 0.33 s for the same 5 starts.
    - With them, a solve by IPOPT costs 3-14 ms an iteration (MUMPS on the sparse KKT
      system of 200-1 200 rows) and by the dense interior point 1-2 ms (3.4 ms on the
      six-bar's 1 800 rows). From the default and 4 seeded starts of each, the same
      optimum by both (to 1e-6) from every start: the unaided rise's full problem
      (1 000 rows; 3.38 s against 0.50 s in all), the helper's (8.58 against 1.07 s) and
      the knee spring's (relaxed and full); from 47 of 48 starts of 12 cases of the
      population sweep's knee torque limit (200 rows on the relaxed problem; 5.91
      against 4.09 s), and from the 48th a higher optimum (3.551e5 against 3.417e5,
      which both reach from that case's other starts). Whole predictions on 20
      subjects each: the same status and optimum.
    - On the armrests' relaxed problem the interior point reached higher optima than
      IPOPT's from 2 of 5 starts (9 161 and 9 788 against 7 059 and 7 044); on their
      full problem and the grab bar's it converged from 1-2 of 5, and IPOPT solved the
      rest after it.
    """
    if sc.solver != "auto":
        return sc.solver
    if sc.assist is not None and sc.assist.kind in HANDS_ON_SUPPORT:
        return "ipopt"
    return "interior" if compiled.n_per_sample else "ipopt"


def _start_name(result: SolveResult) -> str:
    """Where a solve started, in words (as ``solver.log`` names it)."""
    if result.extra.get("start"):
        return str(result.extra["start"])
    return "the default start" if result.seed is None else f"seeded start {result.seed}"


def _motion(result: SolveResult) -> dict[str, Any]:
    """A solution as a start of another problem of the same task."""
    return {"control_points": result.control_points, "duration": result.duration,
            "design": dict(result.design or {})}


@dataclass
class Prediction:
    """A solved scenario.

    Attributes:
        scenario: what was predicted.
        best: the best solve (or the least bad one if none succeeded).
        results: every start's result.
        trajectory: name (with unit) -> (N,) array, see :func:`_trajectory`.
        summary: JSON-ready metrics (``summary.json``).
        checks: the physical validity audit of ``best`` (empty if the solver failed).
    """

    scenario: Scenario
    best: SolveResult
    results: list[SolveResult]
    trajectory: dict[str, np.ndarray]
    summary: dict[str, Any]
    checks: list[Check] = field(default_factory=list)

    @property
    def status(self) -> str:
        """``solved`` (or ``acceptable``) only if the solver succeeded *and* every validity
        check passed; ``physically_invalid`` if a check failed; else the solver's status."""
        return str(self.summary["status"])

    @property
    def failed_check(self) -> Check | None:
        """The first validity check that failed (None if all passed)."""
        return verdict(self.checks)

    @property
    def success(self) -> bool:
        return bool(self.best.success) and self.failed_check is None


def prepare(
    scenario: Scenario, jit: bool = True, ipopt_options: dict[str, Any] | None = None
) -> Predictor:
    """Build the scenario's optimisation problem (the expensive, once-per-structure step).

    With feet on the floor, the problem without the feet's contact rows is built now and
    the full one when a prediction first needs it (see :class:`Predictor`). The two share
    their per-sample model: the relaxed problem leaves the contact rows out of g
    (``Problem.left_out``) but still computes them, so both run the same compiled
    functions but for the constraint Jacobian, and the full problem's build takes the
    relaxed build's compiled functions as they are and builds that Jacobian alone
    (``build``'s ``twin``: the aided-spring's full build 0.42–0.49 → 0.07 s with the
    compiled-C cache's recipes). (With strength rows the relaxed model has no strength
    margins, a model of its own: their capacities are costly to evaluate.)

    Args:
        ipopt_options: IPOPT options over the defaults (``nlp.DEFAULT_IPOPT``) for every
            solve of this build, e.g. ``{"expect_infeasible_problem": "yes"}``.
    """
    start = time.perf_counter()
    model = scenario_model(scenario)
    problem = _problem(scenario, model)
    relaxed = None
    if scenario.feet == "contact" or scenario.limits.capacity:
        loose_model, loose_problem = model, problem
        if scenario.limits.capacity:
            loose = replace(scenario, limits=replace(scenario.limits, capacity=False))
            loose_model = scenario_model(loose)
            loose_problem = _problem(loose, loose_model)
        left_out = tuple(c.label for c in feet_contact_constraints(scenario)
                         ) if scenario.feet == "contact" else ()
        relaxed = Predictor(scenario, loose_model, replace(loose_problem, left_out=left_out),
                            0.0, jit=jit, ipopt_options=ipopt_options)
    predictor = Predictor(scenario, model, problem, 0.0, relaxed, jit,
                          ipopt_options=ipopt_options)
    first = relaxed or predictor
    first.compiled  # noqa: B018 - the problem every prediction solves first, built now
    first.build_time_s = time.perf_counter() - start
    return predictor


def _problem(scenario: Scenario, model: ScenarioModel) -> Problem:
    criteria = [criterion(name, weight) for name, weight in scenario.criterion.items()]
    return Problem(
        signals=model.signals,
        boundary=_boundary(scenario),
        lower=scenario.limits.q_min,
        upper=scenario.limits.q_max,
        segments=scenario.segments,
        samples=scenario.samples,
        duration=_duration(scenario),
        criteria=criteria,
        constraints=list(model.constraints),
        design=list(model.design),
        parameters=model.parameters,
        fixed_parameters=model.fixed,
        names=HUMAN_JOINTS,
        constraint_stride=scenario.constraint_stride,
        report_samples=DENSE_SAMPLES,  # every prediction's trajectory: compiled
    )


def unaided_twin(aided: Scenario) -> Scenario:
    """The unaided rise of the same task: the ``unaided`` preset (3R human, ankle, knee
    and hip actuated) with the aided scenario's subject, boundary conditions, duration,
    joint limits, discretisation, starts and seed, so that a comparison differs by the
    device alone and the twin's motion is a valid start for the aided problem."""
    return replace(
        load_preset("unaided"),
        name="unaided",
        subject=aided.subject,
        boundary=aided.boundary,
        duration_s=aided.duration_s,
        duration_range_s=aided.duration_range_s,
        limits=replace(aided.limits),
        segments=aided.segments,
        samples=aided.samples,
        starts=aided.starts,
        seed=aided.seed,
    )


class Progress(Protocol):
    """What a long prediction tells as it goes (the command line's progress lines).

    Called with a line once a step is done (``"unaided: built in 0.52 s"``); ``busy``,
    if the object has it, is a context manager around a step under way (a spinner).
    """

    def __call__(self, text: str) -> None: ...


def _busy(progress: Progress | None, text: str) -> AbstractContextManager[Any]:
    busy = getattr(progress, "busy", None)
    return busy(text) if busy is not None else nullcontext()


def _starts(scenario: Scenario, starts: int | None) -> int:
    n = scenario.starts if starts is None else starts
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"starts: must be a whole number >= 1, got {n!r}")
    return n


def solve(
    scenario: Scenario,
    starts: int | None = None,
    start_from: Prediction | Sequence[Prediction] | None = None,
    jit: bool = True,
    processes: int = 2,
    progress: Progress | None = None,
) -> Prediction:
    """Build ``scenario``'s problem and solve it from ``starts`` starts (default: the
    scenario's) and the ``start_from`` motions, saying so to ``progress``."""
    n = _starts(scenario, starts)
    with _busy(progress, f"building {scenario.name}"):
        predictor = prepare(scenario, jit=jit)
    if progress is not None:  # with the relaxed problem's build, as the summary counts it
        built = predictor.build_time_s + (predictor.relaxed.build_time_s
                                          if predictor.relaxed else 0.0)
        progress(f"{scenario.name}: built in {built:.2f} s")
    with _busy(progress, f"solving {scenario.name} from {n} starts"):
        prediction = predictor.predict(starts=n, processes=processes, start_from=start_from)
    if progress is not None:
        s = prediction.summary["solver"]
        abandoned = f", {s['abandoned']} abandoned" if s["abandoned"] else ""
        progress(f"{scenario.name}: {prediction.status} ({s['successes']}/{s['starts']} starts "
                 f"solved{abandoned}, best in {s['iterations']} iterations, "
                 f"{s['wall_time_s']:.2f} s)")
    return prediction


def predict(
    scenario: Scenario,
    starts: int | None = None,
    jit: bool = True,
    processes: int = 2,
    progress: Progress | None = None,
) -> Prediction:
    """Build and solve one scenario, as ``sitstand predict`` and ``sitstand.predict`` do.

    An aided scenario's rise also starts from the unaided rise of the same task
    (:func:`unaided_twin`, solved from one start first): the co-design has several
    local optima, and the seeded starts alone can miss the one next to the person's own
    rise. One policy for the library and the command line, so that both give the same
    answer (``tests/test_api.py``).
    """
    _starts(scenario, starts)  # refused before the twin is solved
    start_from = None
    if scenario.device is not None:
        start_from = solve(unaided_twin(scenario), 1, jit=jit, processes=processes,
                           progress=progress)
    return solve(scenario, starts, start_from, jit=jit, processes=processes, progress=progress)


def _boundary(scenario: Scenario) -> BoundaryConditions:
    b = scenario.boundary
    return BoundaryConditions(
        q_start=b.q_start, q_end=b.q_end, qd_start=b.qd_start, qd_end=b.qd_end
    )


def _duration(scenario: Scenario) -> Duration:
    if scenario.duration_range_s is None:
        return Duration.fixed(scenario.duration_s)
    return Duration.free(*scenario.duration_range_s, initial=scenario.duration_s)


def _best(results: list[SolveResult]) -> SolveResult:
    """The best success; where none succeeded, the failure to report: one that ran to
    its end before an abandoned seeded start (a scenario's verdict never rests on a
    random start alone, :mod:`sitstand.optimize.abandon`), then the least violation."""
    solved = [r for r in results if r.success]
    if solved:
        return min(solved, key=lambda r: r.objective)
    return min(results, key=lambda r: (r.status == "abandoned", r.constraint_violation,
                                       r.objective))


def _trajectory(sc: Scenario, model: ScenarioModel, dense: dict[str, Any]) -> dict[str, np.ndarray]:
    """Every series of the solution, keys with units (the results-folder contract)."""
    s = dense["signals"]
    out: dict[str, np.ndarray] = {"time_s": np.asarray(dense["t"], dtype=float)}
    if model.closed is None:
        q, qd, qdd = dense["q"], dense["qd"], dense["qdd"]
        joints: tuple[str, ...] = HUMAN_JOINTS
    else:
        q, qd, qdd = s["q_full"], s["qd_full"], s["qdd_full"]
        joints = model.closed.chain.joint_names
    for i, j in enumerate(joints):
        if j == "device":
            out["device_q_m"], out["device_qd_m_s"], out["device_qdd_m_s2"] = (
                q[:, i],
                qd[:, i],
                qdd[:, i],
            )
        else:
            out[f"{j}_q_rad"], out[f"{j}_qd_rad_s"], out[f"{j}_qdd_rad_s2"] = (
                q[:, i],
                qd[:, i],
                qdd[:, i],
            )
    tau_human = s["tau_human"]
    for i, j in enumerate(HUMAN_JOINTS):
        if j in model.actuated:
            out[f"{j}_tau_Nm"] = tau_human[:, i]
    out["feet_grf_x_N"], out["feet_grf_y_N"] = s["grf"][:, 0], s["grf"][:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.where(s["grf"][:, 1] > 0, s["ground_moment"][:, 0] / s["grf"][:, 1], np.nan)
    out["cop_x_m"] = cop
    out["com_x_m"], out["com_y_m"] = s["com"][:, 0], s["com"][:, 1]
    # The help of the other strategies (issue 17), where the model has it
    if "arm_torque" in s:  # hands on a support: both arms together
        out["shoulder_tau_Nm"], out["elbow_tau_Nm"] = s["arm_torque"][:, 0], s["arm_torque"][:, 1]
        out["shoulder_strength_use"] = s["arm_use"][:, 0]  # over the arms' strength
        out["elbow_strength_use"] = s["arm_use"][:, 1]
        out["hand_force_x_N"], out["hand_force_y_N"] = s["hand_force"][:, 0], s["hand_force"][:, 1]
    if "helper_force" in s:  # a helper's lift at the trunk
        out["helper_force_x_N"] = s["helper_force"][:, 0]
        out["helper_force_y_N"] = s["helper_force"][:, 1]
    if "assist_torque" in s:  # a knee exoskeleton's extension torque, both knees
        out["knee_assist_tau_Nm"] = s["assist_torque"][:, 0]
    if model.closed is not None:
        out["device_length_m"] = s["device_length"][:, 0]
        out["device_force_N"] = s["device_force"][:, 0]
        out["tip_grf_x_N"], out["tip_grf_y_N"] = s["tip"][:, 0], s["tip"][:, 1]
        out["lambda_x_N"], out["lambda_y_N"] = s["tip"][:, 0], s["tip"][:, 1]
        out["singularity_measure"] = np.abs(s["det"][:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            out["required_friction"] = np.where(
                s["tip"][:, 1] > 0, np.abs(s["tip"][:, 0]) / s["tip"][:, 1], np.nan
            )
    return out


def _add_arms(summary: dict[str, Any], sc: Scenario, traj: dict[str, np.ndarray],
              signals: dict[str, np.ndarray]) -> None:
    """The arms' part of a hands-on rise's summary (armrests, grab bar), in place.

    Their effort is charged in the criterion (the shoulder's and elbow's torques, until
    the hand-off), so ``dynamic_effort`` and ``effort_joints`` include it, and
    ``dynamic_effort_arms`` says how much it is; ``dynamic_effort_human_joints`` stays
    the three leg and trunk joints' (what a comparison with the unaided rise compares).
    Torques and forces are both arms' together.
    """
    t = traj["time_s"]
    charged = signals["tau"][:, -2:]  # the criterion's shoulder and elbow entries
    arms = _integral(t, np.sum(charged**2, axis=1))
    force = float(np.max(np.hypot(traj["hand_force_x_N"], traj["hand_force_y_N"])))
    summary["effort_joints"] = [*summary["effort_joints"], "shoulder", "elbow"]
    summary["dynamic_effort"] = summary["dynamic_effort"] + arms
    summary["dynamic_effort_arms"] = arms
    summary["peak_abs_torque_arms_Nm"] = {
        "shoulder": float(np.max(np.abs(traj["shoulder_tau_Nm"]))),
        "elbow": float(np.max(np.abs(traj["elbow_tau_Nm"]))),
    }
    summary["peak_hand_force_N"] = force
    summary["hand_force_body_weight_share"] = force / three_link_body(sc.subject).weight_N


def _integral(t: np.ndarray, y: Any) -> float:
    return float(np.trapezoid(y, t))


def _summary(
    sc: Scenario,
    model: ScenarioModel,
    best: SolveResult,
    results: list[SolveResult],
    traj: dict[str, np.ndarray],
    build_time: float,
    wall: float,
) -> dict[str, Any]:
    t = traj["time_s"]
    human_tau = {j: traj[f"{j}_tau_Nm"] for j in HUMAN_JOINTS if f"{j}_tau_Nm" in traj}
    effort_all = sum(tau**2 for tau in human_tau.values())
    effort_own = sum(traj[f"{j}_tau_Nm"] ** 2 for j in sc.effort_joints if j in HUMAN_JOINTS)
    peak = {j: float(np.max(np.abs(human_tau[j]))) if j in human_tau else 0.0 for j in HUMAN_JOINTS}
    device = model.closed is not None
    summary: dict[str, Any] = {
        "sitstand_version": __version__,
        "scenario": sc.name,
        "model": sc.model,
        "subject": {
            "mass_kg": sc.subject.mass_kg,
            "height_m": sc.subject.height_m,
            "sex": sc.subject.sex,
        },
        "duration_s": float(best.duration),
        "solver": {
            "status": best.status,
            "message": best.message,
            "iterations": int(best.iterations),
            "method": str(best.extra.get("method", "ipopt")),
            "solve_time_s": float(best.solve_time_s),
            "build_time_s": float(build_time),
            "wall_time_s": float(wall),
            "starts": len(results),
            "successes": sum(bool(r.success) for r in results),
            "abandoned": sum(r.status == "abandoned" for r in results),
            "objective": float(best.objective),
        },
        "actuated": list(sc.actuated),
        "effort_joints": list(sc.effort_joints),
        "dynamic_effort": _integral(t, effort_own),
        "dynamic_effort_human_joints": _integral(t, effort_all),
        "peak_abs_torque_Nm": peak,
        "peak_abs_torque_Nm_per_kg": {j: v / sc.subject.mass_kg for j, v in peak.items()},
        "peak_device_force_N": float(np.max(traj["device_force_N"])) if device else None,
        "min_device_force_N": float(np.min(traj["device_force_N"])) if device else None,
        "device_force_mode": sc.device.force if sc.device else None,
        "feet_grf_vertical_N": {
            "min": float(traj["feet_grf_y_N"].min()),
            "max": float(traj["feet_grf_y_N"].max()),
        },
        "com_x_m": {"min": float(traj["com_x_m"].min()), "max": float(traj["com_x_m"].max())},
        "required_friction": float(np.nanmax(traj["required_friction"])) if device else None,
        "min_singularity_measure": float(traj["singularity_measure"].min()) if device else None,
        "constraint_violation_max": float(best.constraint_violation),
        "design": {k: float(v) for k, v in best.design.items()},
    }
    if device:
        body_weight = three_link_body(sc.subject).weight_N  # this scenario's, not the build's
        summary["device_peak_body_weight_share"] = float(traj["tip_grf_y_N"].max() / body_weight)
        summary["device_ground_x_m"] = float(
            best.design.get("ground_x_m", sc.device.ground_x_m if sc.device else np.nan)
        )
        summary["device_length_m"] = {
            "min": float(traj["device_length_m"].min()),
            "max": float(traj["device_length_m"].max()),
        }
        summary["tip_grf_x_abs_max_N"] = float(np.abs(traj["tip_grf_x_N"]).max())
    return summary


def capacity_use(sc: Scenario, traj: dict[str, np.ndarray]) -> dict[str, Any]:
    """How much of the person's strength the rise uses, per joint, on the reported samples.

    The capacity is :mod:`sitstand.body.strength` (Anderson et al. 2007, both legs
    combined, the subject's sex, age group and per-joint strength factor) at each
    sample's angle and rate, in the direction of that sample's torque; the use is
    ``|τ| / capacity``. Adds ``{joint}_capacity_use`` (fraction, (N,)) to ``traj`` and
    returns ``capacity_use_pct`` (peak, %) and ``capacity_use_peak_at_s`` by joint.
    Reported whether or not ``[limits] capacity`` imposes it.
    """
    from sitstand.body.strength import torque_bounds

    peak: dict[str, float] = {}
    when: dict[str, float] = {}
    t = traj["time_s"]
    for j in HUMAN_JOINTS:
        tau = traj.get(f"{j}_tau_Nm", np.zeros_like(t))
        lower, upper = torque_bounds(j, traj[f"{j}_q_rad"], traj[f"{j}_qd_rad_s"], sc.subject)
        with np.errstate(divide="ignore", invalid="ignore"):
            use = np.where(tau >= 0, tau / upper, tau / lower)
        traj[f"{j}_capacity_use"] = use
        k = int(np.nanargmax(use)) if np.isfinite(use).any() else 0
        peak[j] = float(100.0 * use[k])
        when[j] = float(t[k])
    return {
        "capacity_use_pct": peak,
        "capacity_use_peak_at_s": when,
        "capacity_model": {
            "source": "Anderson, Madigan & Nussbaum 2007, Table 3; both legs combined",
            "age_years": sc.subject.age_years,
            "strength": {j: sc.subject.strength_factor(j) for j in HUMAN_JOINTS},
        },
    }


def _validity_summary(
    sc: Scenario,
    best: SolveResult,
    checks: list[Check],
    cop: dict[str, float] | None,
) -> dict[str, Any]:
    """``status``, ``validity`` (one entry per check), the feet's mode, ``foot_x_m`` and
    ``cop_x_m`` (m from the ankle, +x forward, heel negative; on the dense grid)."""
    failed = verdict(checks)
    if not best.success:
        status = best.status
    elif failed is not None:
        status = "physically_invalid"
    else:
        status = best.status
    body = three_link_body(sc.subject)  # this scenario's (the build's may differ)
    low, high = cop_window(sc, body)
    foot = body.foot
    return {
        "status": status,
        "valid": bool(checks) and failed is None,
        "first_failed_check": failed.line() if failed else None,
        "feet": sc.feet,
        "foot_x_m": {"heel": -foot.heel_m, "toe": foot.toe_m},
        "cop_x_window_m": {"min": low, "max": high},
        "cop_x_m": cop,
        "validity": [c.as_dict() for c in checks],
    }


def comparison(unaided: Prediction, aided: Prediction) -> dict[str, Any]:
    """How the device changes the rise: peak torques and effort, in per cent (negative:
    the device lowers it)."""

    def change(a: float, b: float) -> float:
        return 100.0 * (a - b) / b if b else 0.0

    pu, pa = unaided.summary["peak_abs_torque_Nm"], aided.summary["peak_abs_torque_Nm"]
    out: dict[str, Any] = {}
    for j in HUMAN_JOINTS:
        out[f"{j}_peak_reduction_pct"] = -change(pa[j], pu[j])
    out["effort_reduction_pct"] = -change(
        aided.summary["dynamic_effort_human_joints"], unaided.summary["dynamic_effort_human_joints"]
    )
    # Higher by more than the solver's tolerance on a torque cap (1e-6 relative): a design
    # with the unaided peaks imposed as caps (goal no-joint-higher) meets them to that.
    higher = [j for j in HUMAN_JOINTS if pa[j] > pu[j] * (1 + PEAK_TOLERANCE)]
    out["joints_peak_higher_with_device"] = higher
    out["any_joint_peak_higher_with_device"] = bool(higher)
    out["unaided"] = unaided.summary
    out["aided"] = aided.summary
    return out
