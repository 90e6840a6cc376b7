"""sitstand from Python: predict, compare and design in a few lines.

::

    import sitstand as ss
    rise = ss.predict("unaided", mass=82, height=1.80)
    rise.summary["peak_abs_torque_Nm"]["knee"]     # summary.json's numbers
    rise.trajectory                                # pandas DataFrame, trajectory.csv's
    rise.write("out/unaided")                      # the results folder, report.html ...

These are the calls the command line makes: ``sitstand predict``, ``compare`` and
``design`` check their options with the same functions here (:func:`checked_scenario`,
:func:`comparison_scenarios`, :func:`design_inputs`) and then call :func:`predict`,
:func:`compare` and :func:`design`, so the same inputs give the same answers (the same
``summary.json``, bit for bit, apart from the timings).

Bad input raises :class:`sitstand.errors.InputError`, one line naming the argument
(``mass: must be within 20-250 kg, got 300``). Heavy modules (CasADi, matplotlib,
pandas) load on first use, so that ``import sitstand`` stays fast.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sitstand.body.human import Subject
from sitstand.errors import InputError
from sitstand.io.inputs import HEIGHT_RANGE_M, MASS_RANGE_KG, number, within
from sitstand.scenarios.scenario import (
    HUMAN_JOINTS,
    Scenario,
    _duration_value,
    check_goal,
    check_scenario,
    checked_subject,
    load_scenario,
    load_subject_file,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from sitstand.scenarios.design import DesignStudy
    from sitstand.scenarios.predict import Prediction, Progress

Names = Callable[[str], str]
"""How an argument is named in error messages: a Python keyword (``mass``) as itself,
or as the command line's option (``--mass``, see :func:`option_name`)."""


def keyword_name(field: str) -> str:
    """A Python argument's name as itself: ``"ground_points"``."""
    return field


def option_name(field: str) -> str:
    """A Python argument's name as the command line's option: ``"--ground-points"``."""
    return "--" + field.replace("_", "-")


SEXES = ("male", "female")
DEFAULT_GROUND_POINTS_M = (0.15, 0.25, 0.35, 0.45)
"""The design's ground-point sweep for the goal min-effort (m in front of the ankle)."""
DEFAULT_STIFFNESS_FACTORS = (0.5, 1.0, 2.0)
"""The design's stiffness sweep, multiples of the co-designed stiffness."""
MAX_SWEEP_POINTS = 50
"""Values of ground_points and of stiffness_factors, each."""
MAX_STRENGTHS = 50
"""Strengths of a strength sweep."""


# --- the inputs ------------------------------------------------------------------------


def scenario_of(scenario: str | Path | Scenario, names: Names = keyword_name) -> Scenario:
    """A :class:`Scenario` as given, or loaded from a preset name or a TOML file."""
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, str | Path):
        raise InputError(f"{names('scenario')}: give a preset name, a TOML file or a "
                         f"Scenario, got {type(scenario).__name__}")
    return load_scenario(scenario)


def with_subject(
    scenario: Scenario,
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    names: Names = keyword_name,
) -> Scenario:
    """The scenario with ``subject`` (a :class:`Subject`, or a TOML file holding a
    ``[subject]`` table) and then ``mass`` (kg), ``height`` (m), ``sex``, ``age`` (years)
    and ``strength`` (joint -> factor, over the subject's own) applied.

    A subject the scenario cannot take (a device that no longer reaches its ground
    point, say) is refused naming the arguments given.
    """
    if subject is None:
        base = scenario.subject
    elif isinstance(subject, Subject):
        base = subject
    elif isinstance(subject, str | Path):
        base = load_subject_file(subject)
    else:
        raise InputError(f"{names('subject')}: give a Subject or a TOML file, "
                         f"got {type(subject).__name__}")
    changes: dict[str, Any] = {}
    if mass is not None:
        changes["mass_kg"] = within(mass, *MASS_RANGE_KG, names("mass"), "kg")
    if height is not None:
        changes["height_m"] = within(height, *HEIGHT_RANGE_M, names("height"), "m")
    if sex is not None:
        if sex not in SEXES:
            raise InputError(f"{names('sex')}: must be 'male' or 'female', got {sex!r}")
        changes["sex"] = sex
    if age is not None:
        changes["age_years"] = within(age, 18.0, 100.0, names("age"), "years")
    if strength:
        changes["strength"] = {**base.strength, **strength_factors(strength, names)}
    if not (changes or subject is not None):
        return scenario
    given = [names(k) for k, v in (("subject", subject), ("mass", mass), ("height", height),
                                   ("sex", sex), ("age", age), ("strength", strength or None))
             if v is not None]
    where = "/".join(given) + ": subject"
    person = base
    if changes:
        person = checked_subject(lambda: Subject(**{**base.__dict__, **changes}), where)
    out = scenario.with_subject(person)
    check_scenario(out, "/".join(given))
    return out


def strength_factors(strength: Mapping[str, float], names: Names = keyword_name
                     ) -> dict[str, float]:
    """``{"knee": 0.5}`` checked: joints ankle, knee, hip; factors within 0.01-2."""
    if not isinstance(strength, Mapping):
        raise InputError(f"{names('strength')}: give joint -> factor, e.g. {{'knee': 0.5}}, "
                         f"got {type(strength).__name__}")
    out: dict[str, float] = {}
    for joint, factor in strength.items():
        if joint not in HUMAN_JOINTS:
            raise InputError(f"{names('strength')}: unknown joint {joint!r} (use "
                             f"{', '.join(HUMAN_JOINTS)})")
        out[joint] = within(factor, 0.01, 2.0, f"{names('strength')} {joint}")
    return out


def with_duration(scenario: Scenario, duration: float | None, names: Names = keyword_name
                  ) -> Scenario:
    """The scenario with the rise's duration fixed at ``duration`` s (None: as it is)."""
    if duration is None:
        return scenario
    where = names("duration")
    out = replace(scenario, duration_s=_duration_value(duration, where), duration_range_s=None)
    check_scenario(out, where)
    return out


def checked_scenario(
    scenario: str | Path | Scenario = "unaided",
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    duration: float | None = None,
    names: Names = keyword_name,
) -> Scenario:
    """The scenario :func:`predict` solves for these arguments (checked, nothing solved)."""
    sc = with_subject(scenario_of(scenario, names), subject, mass=mass, height=height,
                      sex=sex, age=age, strength=strength, names=names)
    return with_duration(sc, duration, names)


def comparison_scenarios(
    scenario: str | Path | Scenario = "aided-spring",
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    names: Names = keyword_name,
) -> tuple[Scenario, Scenario]:
    """(unaided, aided): the aided scenario for this subject and its unaided twin
    (:func:`~sitstand.scenarios.predict.unaided_twin`: same subject, task, duration and
    limits, so that they differ by the device alone). A scenario without a device is
    refused (there would be nothing to compare)."""
    from sitstand.scenarios.predict import unaided_twin

    aided = with_subject(_aided(scenario, names), subject, mass=mass, height=height, sex=sex,
                         age=age, strength=strength, names=names)
    return unaided_twin(aided), aided


def _aided(scenario: str | Path | Scenario, names: Names) -> Scenario:
    """The scenario, refused (naming the file or preset given) if it has no device."""
    aided = scenario_of(scenario, names)
    if aided.device is None:
        given = aided.name if isinstance(scenario, Scenario) else scenario
        raise InputError(
            f"{names('scenario')}: {given}: has no device (model = 'human'); "
            "compare and design need an aided scenario (model = 'human-device')"
        )
    return aided


@dataclass(frozen=True)
class DesignInputs:
    """What :func:`design` designs, checked (see :func:`design_inputs`)."""

    unaided: Scenario
    aided: Scenario
    goal: str
    ground_points_m: tuple[float, ...]
    stiffness_factors: tuple[float, ...]
    strength_sweep: tuple[str, tuple[float, ...]] | None


def design_inputs(
    scenario: str | Path | Scenario = "aided-spring",
    goal: str | None = None,
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    ground_points: Sequence[float] | None = None,
    stiffness_factors: Sequence[float] = DEFAULT_STIFFNESS_FACTORS,
    strength_sweep: tuple[str, Sequence[float]] | None = None,
    names: Names = keyword_name,
) -> DesignInputs:
    """:func:`design`'s arguments checked, nothing solved: the goal (default: the
    scenario's ``[design] goal``), a spring device, each sweep ground point reachable
    from both poses, positive stiffness factors, the strength sweep's joint and values."""
    chosen = check_goal(goal, names("goal")) if goal is not None else None
    sweep = _strength_sweep(strength_sweep, names) if strength_sweep is not None else None
    factors = _numbers(stiffness_factors, names("stiffness_factors"), positive=True)
    base = _aided(scenario, names)
    if base.device is not None and base.device.force != "spring":
        raise InputError(f"{names('scenario')}: {base.name}: design needs a device with "
                         "force = 'spring'")
    unaided, aided = comparison_scenarios(base, subject, mass=mass, height=height, sex=sex,
                                          age=age, strength=strength, names=names)
    chosen = chosen or aided.design_goal
    if ground_points is None:
        ground_points = DEFAULT_GROUND_POINTS_M if chosen == "min-effort" else ()
    grounds = _numbers(ground_points, names("ground_points"))
    assert aided.device is not None
    for x in grounds:  # each sweep point must be reachable from both poses
        device = replace(aided.device, ground_x_m=x, ground_x_range_m=None)
        check_scenario(replace(aided, device=device), f"{names('ground_points')}: {x:g}")
    return DesignInputs(unaided, aided, chosen, grounds, factors, sweep)


def _numbers(values: Sequence[float], where: str, positive: bool = False
             ) -> tuple[float, ...]:
    """Finite numbers (> 0 with ``positive``), at most MAX_SWEEP_POINTS of them."""
    if isinstance(values, str | bytes) or not isinstance(values, Sequence):
        raise InputError(f"{where}: give a list of numbers, got {type(values).__name__}")
    if len(values) > MAX_SWEEP_POINTS:
        raise InputError(f"{where}: at most {MAX_SWEEP_POINTS} values, got {len(values)}")
    out = tuple(number(v, where) for v in values)
    if positive and any(v <= 0 for v in out):
        raise InputError(f"{where}: must be finite numbers > 0, got "
                         f"{min(out):g}")
    return out


def _strength_sweep(sweep: tuple[str, Sequence[float]], names: Names
                    ) -> tuple[str, tuple[float, ...]]:
    where = names("strength_sweep")
    try:
        joint, values = sweep
    except (TypeError, ValueError):
        raise InputError(f"{where}: give (joint, strengths), e.g. ('knee', [0.4, 0.7, 1.0])"
                         ) from None
    if joint not in HUMAN_JOINTS:
        raise InputError(f"{where}: {joint!r}: the joint must be one of "
                         f"{', '.join(HUMAN_JOINTS)}")
    strengths = _numbers(values, where)
    if not 1 <= len(strengths) <= MAX_STRENGTHS:
        raise InputError(f"{where}: give 1-{MAX_STRENGTHS} strengths, got {len(strengths)}")
    for v in strengths:
        if not 0.0 < v <= 2.0:
            raise InputError(f"{where}: strengths must be within (0, 2], got {v:g}")
    return joint, strengths


# --- the results -----------------------------------------------------------------------


def _frame(trajectory: Mapping[str, Any]) -> pd.DataFrame:
    """A trajectory as a DataFrame: one row per sample, ``trajectory.csv``'s columns."""
    import pandas as pd

    from sitstand.report.tables import column_order

    return pd.DataFrame({k: trajectory[k] for k in column_order(trajectory)})


def _plot(runs: Sequence[tuple[str, Prediction]], ax: Any = None) -> Figure:
    """Joint torques against time, one axis per joint, every run on it."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, axes = plt.subplots(1, len(HUMAN_JOINTS), figsize=(11, 3.2), sharex=True,
                                 layout="constrained")
    else:
        axes, fig = ax, ax[0].figure
    for axis, joint in zip(axes, HUMAN_JOINTS):
        for label, p in runs:
            key = f"{joint}_tau_Nm"
            if key in p.trajectory:
                axis.plot(p.trajectory["time_s"], p.trajectory[key], label=label)
        axis.set_title(joint)
        axis.set_xlabel("time (s)")
        axis.axhline(0.0, color="0.7", lw=0.8)
    axes[0].set_ylabel("joint torque, both legs combined (N·m)")
    if len(runs) > 1:
        axes[0].legend()
    return fig


def solver_log(predictions: Sequence[Prediction]) -> str:
    """``solver.log``: every start of every prediction, one line each."""
    lines = []
    for p in predictions:
        lines.append(f"[{p.scenario.name}]")
        for r in p.results:
            start = r.extra.get("start") or ("default" if r.seed is None else str(r.seed))
            lines.append(
                f"  start {start}: {r.status}, {r.iterations} iterations, objective "
                f"{r.objective:.6g}, violation {r.constraint_violation:.2g}, "
                f"{r.solve_time_s * 1e3:.1f} ms — {r.message}"
            )
    return "\n".join(lines) + "\n"


def _json(value: Any) -> Any:
    from sitstand.report.run import json_ready

    return json_ready(value)


@dataclass(frozen=True)
class Rise:
    """One predicted rise (:func:`predict`).

    Attributes:
        prediction: the library's :class:`~sitstand.scenarios.predict.Prediction` (the
            solver's every start, the validity checks).
    """

    prediction: Prediction

    @property
    def scenario(self) -> Scenario:
        return self.prediction.scenario

    @property
    def status(self) -> str:
        """``solved`` only if the solver succeeded and every validity check passed;
        ``physically_invalid`` if a check failed; else the solver's status."""
        return self.prediction.status

    @property
    def success(self) -> bool:
        return self.prediction.success

    @property
    def summary(self) -> dict[str, Any]:
        """``summary.json``'s content (JSON types: NaN as None, tuples as lists)."""
        return dict(_json(self.prediction.summary))

    @property
    def trajectory(self) -> pd.DataFrame:
        """Every series of the rise, one row per sample (201, uniform in time), the
        columns of ``trajectory.csv`` (units in the names: ``time_s``, ``knee_tau_Nm``
        (both legs combined), ``feet_grf_y_N`` ...)."""
        return _frame(self.prediction.trajectory)

    def write(self, folder: str | Path, overwrite: bool = False, frames: int = 40,
              progress: Callable[[str], None] | None = None) -> Path:
        """Write the results folder ``sitstand predict --out`` writes; returns it.

        An existing folder is refused unless ``overwrite``, which replaces only a folder
        sitstand wrote (see :func:`sitstand.report.write_results`)."""
        from sitstand.report import write_results
        from sitstand.report.prediction import run_result

        return write_results(folder, run_result(self.prediction), overwrite=overwrite,
                             frames=frames, solver_log=solver_log([self.prediction]),
                             progress=progress)

    def plot(self, ax: Any = None) -> Figure:
        """The joint torques against time (a matplotlib figure; ``ax``: three axes to
        draw on)."""
        return _plot([(self.scenario.name, self.prediction)], ax)


@dataclass(frozen=True)
class Comparison:
    """The same rise without and with the device (:func:`compare`).

    Attributes:
        unaided, aided: the two rises.
        record: ``comparison.json``: the changes in per cent (``knee_peak_reduction_pct``
            ..., negative: higher with the device), ``joints_peak_higher_with_device``,
            and both summaries (``unaided``, ``aided``).
    """

    unaided: Rise
    aided: Rise
    record: dict[str, Any]

    @property
    def changes(self) -> dict[str, Any]:
        """The comparison's numbers without the two summaries."""
        return {k: v for k, v in self.record.items() if k not in ("unaided", "aided")}

    @property
    def summary(self) -> dict[str, Any]:
        """The top-level ``summary.json``: the aided rise's summary, ``comparison``
        (:attr:`changes`) and ``runs`` (each rise's summary)."""
        return dict(_json(self._summary(with_runs=True)))

    def _summary(self, with_runs: bool) -> dict[str, Any]:
        out = {**self.aided.prediction.summary, "comparison": self.changes}
        if with_runs:  # as write_results adds it
            out["runs"] = {"unaided": self.unaided.prediction.summary,
                           "aided": self.aided.prediction.summary}
        return out

    @property
    def trajectory(self) -> pd.DataFrame:
        """Both rises' trajectories, rows indexed by (run, sample): ``.loc["aided"]``."""
        import pandas as pd

        return pd.concat({"unaided": self.unaided.trajectory, "aided": self.aided.trajectory},
                         names=["run", "sample"])

    def write(self, folder: str | Path, overwrite: bool = False, frames: int = 40,
              progress: Callable[[str], None] | None = None) -> Path:
        """Write the results folder ``sitstand compare --out`` writes; returns it."""
        from sitstand.report import write_results
        from sitstand.report.prediction import run_result

        u, a = self.unaided.prediction, self.aided.prediction
        return write_results(
            folder, {"unaided": run_result(u, "unaided"), "aided": run_result(a, "aided")},
            overwrite=overwrite, comparison=self.record, frames=frames,
            solver_log=solver_log([u, a]), progress=progress,
            summary=self._summary(with_runs=False),
        )

    def plot(self, ax: Any = None) -> Figure:
        """Both rises' joint torques on the same axes (a matplotlib figure)."""
        return _plot([("unaided", self.unaided.prediction), ("aided", self.aided.prediction)],
                     ax)


@dataclass(frozen=True)
class Design:
    """The device designed for a goal (:func:`design`).

    Attributes:
        study: the library's :class:`~sitstand.scenarios.design.DesignStudy` (the
            goal design, the spring, the sweeps, whether the person rises alone).
    """

    study: DesignStudy

    @property
    def unaided(self) -> Rise:
        return Rise(self.study.unaided)

    @property
    def aided(self) -> Rise:
        """The rise with the device designed for the goal."""
        return Rise(self.study.goal.prediction)

    @property
    def goal(self) -> str:
        return str(self.study.goal.goal)

    @property
    def verdict(self) -> str:
        """The design in one or two sentences (the top of the report)."""
        return self.study.verdict()

    @property
    def record(self) -> dict[str, Any]:
        """``design.json``."""
        from sitstand.scenarios.predict import comparison

        return dict(_json({**self.study.record(),
                           "comparison": comparison(self.study.unaided,
                                                    self.study.goal.prediction)}))

    @property
    def summary(self) -> dict[str, Any]:
        """The top-level ``summary.json``: the designed rise's summary, the goal, the
        verdict, the spring and the tip (when sized), and ``runs``."""
        out = self._summary(self.record)
        out["runs"] = {"unaided": self.study.unaided.summary,
                       "aided": self.study.goal.prediction.summary}
        return dict(_json(out))

    def _summary(self, record: Mapping[str, Any]) -> dict[str, Any]:
        study = self.study
        out = {**study.goal.prediction.summary, "design_goal": self.goal,
               "design_verdict": study.verdict()}
        if study.device is not None:
            out["design_spring"] = record["design"]["spring"]
            out["design_tip"] = record["design"]["tip"]
        return out

    @property
    def trajectory(self) -> pd.DataFrame:
        """Both rises' trajectories, rows indexed by (run, sample): ``.loc["aided"]``."""
        return Comparison(self.unaided, self.aided, {}).trajectory

    def write(self, folder: str | Path, overwrite: bool = False, frames: int = 40,
              progress: Callable[[str], None] | None = None) -> Path:
        """Write the results folder ``sitstand design --out`` writes; returns it."""
        import json

        from sitstand.report import write_results
        from sitstand.report.prediction import run_result
        from sitstand.scenarios.design import sweep_csv

        study = self.study
        record = self.record
        chosen, headline = study.goal.prediction, study.min_effort
        extra = {"design.json": json.dumps(record, indent=2)}
        if study.device is not None and study.device.sweep:
            extra["design_sweep.csv"] = sweep_csv(study.device.sweep)
        if study.feasibility is not None:
            extra["feasibility.json"] = json.dumps(_json(study.feasibility.as_json()),
                                                   indent=2)
        logged = [study.unaided, headline, *([chosen] if chosen is not headline else [])]
        return write_results(
            folder,
            {"unaided": run_result(study.unaided, "unaided"), "aided": run_result(chosen, "aided")},
            overwrite=overwrite, comparison=record["comparison"], frames=frames,
            solver_log=solver_log(logged), progress=progress, summary=self._summary(record),
            extra_files=extra, design=record,
        )

    def plot(self, ax: Any = None) -> Figure:
        """The unaided and the designed rise's joint torques (a matplotlib figure)."""
        return Comparison(self.unaided, self.aided, {}).plot(ax)


# --- the calls -------------------------------------------------------------------------


def predict(
    scenario: str | Path | Scenario = "unaided",
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    duration: float | None = None,
    starts: int | None = None,
    progress: Progress | None = None,
) -> Rise:
    """Predict one rise, as ``sitstand predict`` does.

    Args:
        scenario: a preset name (``unaided``, ``aided``, ``aided-spring``), a scenario
            TOML file or a :class:`Scenario`.
        subject: a :class:`Subject`, or a TOML file with a ``[subject]`` table; replaces
            the scenario's.
        mass: body mass, kg, over the subject's.
        height: stature, m.
        sex: ``"male"`` or ``"female"`` (de Leva's table).
        age: years (the strength model's age group).
        strength: joint -> factor of the modelled strength, e.g. ``{"knee": 0.6}``.
        duration: the rise's duration, s (default: the scenario's).
        starts: multistart count (default: the scenario's). An aided scenario's rise
            also starts from the unaided rise of the same task (one more start, solved
            first; see :func:`sitstand.scenarios.predict.predict`).
        progress: called with a line as each step ends (e.g. ``print``).
    """
    from sitstand.scenarios import predict as library

    sc = checked_scenario(scenario, subject, mass=mass, height=height, sex=sex, age=age,
                          strength=strength, duration=duration)
    return Rise(library.predict(sc, starts, progress=progress))


def _pair(unaided: Scenario, aided: Scenario, starts: int | None,
          progress: Progress | None) -> tuple[Prediction, Prediction]:
    """Both rises of a comparison; the unaided rise is one more start of the aided one."""
    from sitstand.scenarios.predict import solve

    without = solve(unaided, starts, progress=progress)
    return without, solve(aided, starts, without, progress=progress)


def compare(
    scenario: str | Path | Scenario = "aided-spring",
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    starts: int | None = None,
    progress: Progress | None = None,
) -> Comparison:
    """Predict the same rise without and with the device, as ``sitstand compare`` does.

    ``scenario`` is the aided one (default ``aided-spring``, the device as built;
    ``aided`` is the study's model); the unaided rise gets its subject, boundary
    conditions, duration and joint limits, so that the difference is the device's
    alone, and its motion is one more start of the aided solve. Other arguments as
    :func:`predict`.
    """
    from sitstand.scenarios.predict import comparison

    unaided, aided = comparison_scenarios(scenario, subject, mass=mass, height=height,
                                          sex=sex, age=age, strength=strength)
    without, with_device = _pair(unaided, aided, starts, progress)
    return Comparison(Rise(without), Rise(with_device), comparison(without, with_device))


def design(
    scenario: str | Path | Scenario = "aided-spring",
    goal: str | None = None,
    subject: Subject | str | Path | None = None,
    *,
    mass: float | None = None,
    height: float | None = None,
    sex: str | None = None,
    age: float | None = None,
    strength: Mapping[str, float] | None = None,
    ground_points: Sequence[float] | None = None,
    stiffness_factors: Sequence[float] = DEFAULT_STIFFNESS_FACTORS,
    strength_sweep: tuple[str, Sequence[float]] | None = None,
    starts: int | None = None,
    progress: Progress | None = None,
) -> Design:
    """Design the spring device for a goal, as ``sitstand design`` does.

    Args:
        scenario: a spring scenario (default ``aided-spring``).
        goal: ``min-effort``, ``no-joint-higher`` or ``within-capacity`` (the least
            push that keeps every joint within the person's strength); default the
            scenario's ``[design] goal``.
        ground_points: tip positions in front of the ankle for the design's sweep, m
            (default for min-effort :data:`DEFAULT_GROUND_POINTS_M`, else none).
        stiffness_factors: multiples of the designed stiffness for that sweep.
        strength_sweep: ``(joint, strengths)``: down to which strength the person
            rises alone, with the device at its best and at the designed setting.

    The subject's arguments (``subject``, ``mass``, ``height``, ``sex``, ``age``,
    ``strength``) and ``starts`` are as in :func:`predict`.
    """
    from sitstand.scenarios.design import design_study

    given = design_inputs(scenario, goal, subject, mass=mass, height=height, sex=sex, age=age,
                          strength=strength, ground_points=ground_points,
                          stiffness_factors=stiffness_factors, strength_sweep=strength_sweep)
    without, with_device = _pair(given.unaided, given.aided, starts, progress)
    study = design_study(without, with_device, given.goal, list(given.ground_points_m),
                         list(given.stiffness_factors), strength_sweep=given.strength_sweep,
                         starts=starts, progress=progress)
    return Design(study)


__all__ = [
    "Comparison",
    "Design",
    "DesignInputs",
    "Rise",
    "Scenario",
    "Subject",
    "checked_scenario",
    "compare",
    "comparison_scenarios",
    "design",
    "design_inputs",
    "keyword_name",
    "load_scenario",
    "option_name",
    "predict",
    "solver_log",
    "with_duration",
    "with_subject",
]
