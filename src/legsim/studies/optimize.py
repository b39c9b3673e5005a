"""Optimisation of configuration fields with Optuna, on the same executors as sweeps.

* ``--param PATH=LOW:HIGH``: a continuous search range per field (``PATH=a,b,c`` for a
  categorical choice).
* ``--objective "minimize NAME"`` (or ``maximize``), NAME a scalar of the run's
  summary (flattened as in sweeps, e.g. ``energy_per_distance_Jpm``, ``duty_factor_1``).
* ``--constraint "NAME OP VALUE"`` (OP one of ``== != < <= > >=``, VALUE TOML:
  ``fell == false``, ``max_penetration_m < 0.002``): a trial that breaks a constraint,
  fails to run, or has no finite objective is recorded as FAILED, so it never becomes
  the best and the samplers ignore it (hard constraints).

The study lives in an Optuna storage, SQLite in the output directory by default, so an
interrupted optimisation resumes where it stopped when run again; any Optuna RDB URL
(``postgresql://...``) is accepted. Trials are asked from the sampler in batches as
large as the number of workers and evaluated in parallel.
"""

from __future__ import annotations

import ast
import math
import operator
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from legsim.errors import ConfigError, LegsimError
from legsim.extras import require
from legsim.result import Status
from legsim.rundir import check_directory, study_lock

__all__ = [
    "Objective",
    "Constraint",
    "Scenario",
    "parse_objective",
    "parse_constraint",
    "parse_scenario",
    "run_scenarios",
    "metric_names",
    "optimize",
]

_OPS: dict[str, Callable[[Any, Any], Any]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<=": operator.le,
    ">=": operator.ge,
    "<": operator.lt,
    ">": operator.gt,
}


@dataclass(frozen=True)
class Objective:
    """What a study optimises: ``direction`` ("minimize" or "maximize") of ``name``, a metric or an
    arithmetic expression of metrics (``+ - * /``, numbers, ``abs``, ``min``, ``max``)."""

    direction: Literal["minimize", "maximize"]
    name: str

    def value(self, row: dict):
        """The objective for a run's summary row: a number, or None where a metric it uses is missing
        or not a number (the trial fails, naming the metric)."""
        return _evaluate(ast.parse(self.name, mode="eval").body, row)


_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
_CALLS: dict[str, Callable[..., float]] = {"abs": abs, "min": min, "max": max}


def _evaluate(node, row: dict):
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Name):
        v = row.get(node.id)
        return v if isinstance(v, (int, float)) and not isinstance(v, bool) else None
    if isinstance(node, ast.UnaryOp):
        v = _evaluate(node.operand, row)
        return None if v is None else -v
    if isinstance(node, ast.BinOp):
        a, b = _evaluate(node.left, row), _evaluate(node.right, row)
        if a is None or b is None:
            return None
        try:
            return _BINARY[type(node.op)](a, b)
        except ZeroDivisionError:
            return math.inf
    if isinstance(node, ast.Call):
        args = [_evaluate(a, row) for a in node.args]
        name = node.func.id if isinstance(node.func, ast.Name) else ""  # (parse_objective admits names alone)
        return None if any(a is None for a in args) else _CALLS[name](*args)
    raise TypeError(type(node).__name__)  # (parse_objective admits nothing else)


def _expression_names(text: str, what: str) -> list[str]:
    """The metric names an objective expression uses; ConfigError if it is not one."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        raise ConfigError(
            f'{what} {text!r}: not an expression of metrics; write e.g. "maximize distance_m" or '
            '"maximize distance_m - 5 * duty_factor_error"'
        ) from None
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            names.append(node.id)
        elif isinstance(node, ast.Call):
            if not (isinstance(node.func, ast.Name) and node.func.id in _CALLS and not node.keywords):
                raise ConfigError(f"{what} {text!r}: only abs(), min() and max() may be called")
        elif isinstance(node, ast.Constant):
            if not isinstance(node.value, (int, float)) or isinstance(node.value, bool):
                raise ConfigError(f"{what} {text!r}: {node.value!r} is not a number")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BINARY:
                raise ConfigError(f"{what} {text!r}: use + - * / only")
        elif isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, ast.USub):
                raise ConfigError(f"{what} {text!r}: use + - * / only")
        elif not isinstance(node, (ast.Expression, ast.Load, ast.operator, ast.unaryop)):
            raise ConfigError(f"{what} {text!r}: use metric names, numbers, + - * / and abs(), min(), max()")
    return [n for n in names if n not in _CALLS]


@dataclass(frozen=True)
class Constraint:
    """``name OP value``: ``name`` a metric, or an arithmetic expression of numeric metrics (as an
    objective's, e.g. ``abs(lateral_drift_m)``); a missing metric fails it."""

    name: str
    op: str
    value: object
    text: str

    def holds(self, row: dict) -> bool:
        if re.fullmatch(r"[\w.]+", self.name):
            v = row.get(self.name)
        else:
            v = _evaluate(ast.parse(self.name, mode="eval").body, row)
        if v is None:
            return False
        try:
            return bool(_OPS[self.op](v, self.value))
        except TypeError:
            return False


@dataclass(frozen=True)
class Scenario:
    """A variant every trial also runs: the point with ``overrides`` on top (e.g. another soil). Its
    metrics join the trial's row as ``NAME_metric`` (``coulomb_distance_m``) for the objective and
    the constraints."""

    name: str
    overrides: tuple[str, ...]
    text: str


def parse_scenario(text: str, config) -> Scenario:
    """``"NAME=path=value[;path=value ...]"``; the overrides are checked on ``config`` now."""
    from legsim.config import apply_overrides, config_from_dict, config_to_toml

    name, _, rest = text.partition("=")
    name = name.strip()
    if not re.fullmatch(r"[a-z][a-z0-9]*", name) or not rest.strip():
        raise ConfigError(
            f'--scenario {text!r}: write "NAME=path=value[;path=value ...]" with NAME lowercase '
            'letters and digits, e.g. "coulomb=ground.soil.friction=0.5"'
        )
    overrides = tuple(o.strip() for o in rest.split(";") if o.strip())
    config_from_dict(apply_overrides(tomllib.loads(config_to_toml(config)), list(overrides)), f"--scenario {name}")
    return Scenario(name, overrides, text)


def run_scenarios(bases: list[tuple[str, str]], point: dict) -> dict:
    """One trial in a worker: the point on the base (``bases[0]``, name "") and on each scenario's
    base TOML, the scenarios' rows merged in as ``NAME_key``. Never raises (rows, as run_point)."""
    from legsim.studies.sweep import run_point

    row = run_point(bases[0][1], point)
    for name, toml_text in bases[1:]:
        row.update({f"{name}_{k}": v for k, v in run_point(toml_text, point).items()})
    return row


def metric_names(config, scenarios=()) -> list[str]:
    """Every scalar a run's summary has for this configuration (objective / constraint names)."""
    from legsim.analysis.metrics import METRICS
    from legsim.result import CPG_SUMMARY, FALL_SUMMARY, SUMMARY

    n_legs = config.robot.legs.n_legs
    joints = [f"{j}_{i}" for i in range(1, n_legs + 1) for j in ("hip", "knee")]
    textual = {
        "name",
        "status",
        "error",
        "fall_direction",
        "mujoco_warnings",
        "legsim_version",
        "mujoco_version",
        "metrics_window_s",
    }
    base = (
        [k for k in SUMMARY if k not in textual]
        + list(FALL_SUMMARY)
        + ["stride_frequency_hz", *METRICS]
        + [k for k in CPG_SUMMARY if k not in ("commanded_phase_lag", "schedule_parts")]
    )
    per_leg = [
        f"{k}_{i}"
        for k in ("duty_factor", "phase_lag", "slip_m", "hip_trajectory_error_m")
        for i in range(1, n_legs + 1)
    ]
    per_joint = [
        f"{k}_{j}"
        for k in ("joint_peak_torque_Nm", "joint_rms_torque_Nm", "joint_peak_power_W", "joint_rms_power_W")
        for j in joints
    ]
    names = base + per_leg + per_joint + ["status"]
    return names + [f"{sc.name}_{n}" for sc in scenarios for n in names]


def _check_name(name: str, config, what: str, scenarios=()) -> None:
    valid = metric_names(config, scenarios)
    if name not in valid:
        raise ConfigError(f"{what}: unknown metric {name!r}; valid names: {', '.join(valid)}")


def parse_objective(text: str, config, scenarios=()) -> Objective:
    """``"minimize EXPR"`` or ``"maximize EXPR"``: EXPR a metric name, or an expression of them
    (``+ - * /``, numbers, ``abs``, ``min``, ``max``), e.g. ``maximize distance_m - 5 * duty_factor_error``."""
    parts = text.split(maxsplit=1)
    if len(parts) != 2 or parts[0] not in ("minimize", "maximize"):
        raise ConfigError(f'--objective {text!r}: write "minimize NAME" or "maximize NAME"')
    expression = parts[1].strip()
    for name in _expression_names(expression, "--objective"):
        _check_name(name, config, "--objective", scenarios)
        if name == "status" or name.endswith("_status") and name[: -len("_status")] in {sc.name for sc in scenarios}:
            raise ConfigError(
                f"--objective {text!r}: status is not a number; optimise a metric and constrain the "
                'status instead, e.g. --constraint "fell == false"'
            )
    return Objective("minimize" if parts[0] == "minimize" else "maximize", expression)


def parse_constraint(text: str, config, scenarios=()) -> Constraint:
    """``"NAME OP VALUE"`` with OP in == != < <= > >=; NAME a metric or an expression of numeric
    metrics (``+ - * /``, numbers, ``abs``, ``min``, ``max``), e.g. ``abs(lateral_drift_m) <= 1.0``."""
    m = re.fullmatch(r"\s*([^=!<>]+?)\s*(==|!=|<=|>=|<|>)\s*(.+?)\s*", text)
    if not m:
        raise ConfigError(f'--constraint {text!r}: write "NAME OP VALUE", e.g. "fell == false"')
    name, op, raw = m.groups()
    if re.fullmatch(r"[\w.]+", name):
        _check_name(name, config, "--constraint", scenarios)
    else:
        for used in _expression_names(name, "--constraint"):
            _check_name(used, config, "--constraint", scenarios)
            if used == "status" or used.endswith("_status"):
                raise ConfigError(
                    f'--constraint {text!r}: {used} is not a number; compare it alone, e.g. "status == ok"'
                )
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z_]\w*", raw):  # a bare word: a status, e.g. "status == ok"
            return Constraint(name, op, raw, text)
        raise ConfigError(
            f"--constraint {text!r}: {raw!r} is not a value; write a number, true/false or a "
            'quoted string, e.g. "fell == false" or "distance_m >= 1.0"'
        ) from None
    return Constraint(name, op, value, text)


def _sampler(name: str, seed: int):
    optuna = require("optuna", "optimize", "legsim optimize")
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    if name == "cmaes":
        require("cmaes", "optimize", "--sampler cmaes")
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    raise ConfigError(f"--sampler {name!r}: choose tpe or cmaes")


def optimize(
    config,
    params,
    objective: Objective,
    constraints=(),
    trials: int = 50,
    out: str | Path = "out/opt",
    storage: str | None = None,
    study_name: str = "legsim",
    sampler: str = "tpe",
    seed: int = 0,
    executor=None,
    progress=None,
    scenarios=(),
):
    """Run (or resume) an Optuna study; write the best configuration and a history plot. The
    directory is locked while it runs: a second study into it is refused at once
    (:func:`legsim.rundir.study_lock`).

    Args:
        config: base configuration.
        params: :class:`legsim.studies.sweep.Param` list (bounds or values).
        objective, constraints: from :func:`parse_objective`, :func:`parse_constraint`.
        trials: total number of trials in the study (finished ones count when resuming).
        storage: Optuna storage URL; default ``sqlite:///OUT/study.db``.
        progress: optional callable(trial_number, row, reason) after each trial: ``reason`` why it
            does not count (a failed run, an unmet constraint), None for a feasible trial.
        scenarios: :class:`Scenario` list every trial also runs (:func:`parse_scenario`).

    Returns:
        The ``optuna.Study``.
    """
    out = Path(out)
    check_directory(out)
    with study_lock(out):
        return _optimize(
            config,
            params,
            objective,
            constraints,
            trials,
            out,
            storage,
            study_name,
            sampler,
            seed,
            executor,
            progress,
            scenarios,
        )


def _optimize(
    config,
    params,
    objective,
    constraints,
    trials,
    out,
    storage,
    study_name,
    sampler,
    seed,
    executor,
    progress,
    scenarios,
):
    """:func:`optimize` with its directory's lock held."""
    optuna = require("optuna", "optimize", "legsim optimize")
    from optuna.trial import TrialState

    from legsim.config import apply_overrides, config_from_dict, config_to_toml
    from legsim.studies.executors import make_executor
    from legsim.studies.sweep import WORKER_ATTEMPTS, as_override, resolve_params, run_point, study_hash

    params = resolve_params(params)
    out.mkdir(parents=True, exist_ok=True)
    storage = storage or f"sqlite:///{(out / 'study.db').resolve()}"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    base = config_to_toml(config)
    definition = {
        "params": [p.text for p in params],
        "objective": f"{objective.direction} {objective.name}",
        "constraints": [c.text for c in constraints],
        "sampler": sampler,
        "seed": seed,
    }
    if scenarios:
        definition["scenarios"] = [sc.text for sc in scenarios]
    bases = [("", base)] + [
        (
            sc.name,
            config_to_toml(
                config_from_dict(apply_overrides(tomllib.loads(base), list(sc.overrides)), f"--scenario {sc.name}")
            ),
        )
        for sc in scenarios
    ]
    identity = study_hash(base, definition)
    try:
        study = optuna.create_study(
            study_name=study_name,
            storage=storage,
            direction=objective.direction,
            sampler=_sampler(sampler, seed),
            load_if_exists=True,
        )
    except ValueError:
        raise  # (a direction clash and the like: Optuna's message names it)
    except Exception as e:  # an unreachable or malformed storage: SQLAlchemy's errors
        raise ConfigError(
            f"--storage {storage}: cannot open the study there ({type(e).__name__}: {e}); give an "
            "Optuna RDB URL such as sqlite:///study.db or postgresql://user@host/db"
        ) from None
    stored = study.user_attrs.get("legsim_study")
    if stored is None and not study.trials:
        study.set_user_attr("legsim_study", identity)
        study.set_user_attr("legsim_definition", definition)
        (out / "base_config.toml").write_text(base)
    elif stored != identity:
        old = study.user_attrs.get("legsim_definition", {})
        differs = [k for k in definition if old.get(k) != definition[k]]
        old_base = out / "base_config.toml"
        if not old_base.exists() or old_base.read_text() != base:
            differs.append("the base configuration (the config file or --set)")
        raise ConfigError(
            f"study {study_name!r} in {storage} is another optimisation (it differs in "
            f"{', '.join(differs) or 'its definition'}); choose a new --out or --study"
        )
    elif study.trials:
        # a resumed or extended study: the sampler continues from the stored history, with
        # a seed of its own so that its random draws do not repeat the first session's
        study = optuna.load_study(
            study_name=study_name, storage=storage, sampler=_sampler(sampler, seed + 7919 * len(study.trials))
        )
    for t in study.trials:  # trials cut off by an interruption: failed, and their points queued again
        if t.state == TrialState.RUNNING:
            study.tell(t.number, state=TrialState.FAIL)
            study.enqueue_trial(t.params, user_attrs={"requeued_from": t.number})
            trials += 1

    def distributions():
        d = {}
        for p in params:
            if p.bounds is not None and p.integer:
                d[p.path] = optuna.distributions.IntDistribution(int(p.bounds[0]), int(p.bounds[1]))
            elif p.bounds is not None:
                d[p.path] = optuna.distributions.FloatDistribution(*p.bounds)
            else:
                d[p.path] = optuna.distributions.CategoricalDistribution(list(p.values))
        return d

    dist = distributions()
    done = sum(t.state in (TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED) for t in study.trials)
    remaining = max(0, trials - done)
    own = executor is None
    ex = make_executor() if own else executor
    try:
        pending: dict = {}
        asked = 0
        broken = False  # a worker died: collect what the pool held, then renew it
        stalls = 0  # pools renewed since a trial last came back from a worker
        lost_cause = ""
        while asked < remaining or pending:
            if broken and not pending:
                stalls += 1
                if stalls > WORKER_ATTEMPTS or not (hasattr(ex, "restart") and ex.restart()):
                    raise LegsimError(
                        f"the workers died {stalls} times in a row before any trial finished ({lost_cause}); "
                        "the study is kept (rerun to resume). If it runs from a script, is the code under "
                        '`if __name__ == "__main__":`?'
                    )
                broken = False
            while not broken and asked < remaining and len(pending) < max(1, ex.workers):
                trial = study.ask(dist)
                point = {k: trial.params[k] for k in dist}
                asked += 1
                try:
                    pending[
                        ex.submit(run_scenarios, bases, point) if scenarios else ex.submit(run_point, base, point, None)
                    ] = trial
                except Exception as e:  # the pool broke (a worker died) before it took this trial
                    lost_cause = f"{type(e).__name__}: {e}"
                    lost = trial.user_attrs.get("worker_lost", 0) + 1
                    trial.set_user_attr("failed_because", f"worker died: {lost_cause}")
                    study.tell(trial, state=TrialState.FAIL)
                    if lost < WORKER_ATTEMPTS:
                        study.enqueue_trial(trial.params, user_attrs={"worker_lost": lost})
                        remaining += 1
                    broken = True
            if not pending:
                continue
            h = next(iter(ex.as_completed(list(pending))))
            trial = pending.pop(h)
            try:
                row = ex.result(h)
            except Exception as e:  # run_point never raises: the worker process died
                lost_cause = f"{type(e).__name__}: {e}"
                lost = trial.user_attrs.get("worker_lost", 0) + 1
                trial.set_user_attr("failed_because", f"worker died: {lost_cause}")
                study.tell(trial, state=TrialState.FAIL)
                broken = True
                if lost < WORKER_ATTEMPTS:  # the point itself did not fail: try it again
                    study.enqueue_trial(trial.params, user_attrs={"worker_lost": lost})
                    remaining += 1
                continue
            stalls = 0
            value = objective.value(row)
            unmet = [c.text for c in constraints if not c.holds(row)]
            for key in ("status", "error", "distance_m", "fell"):
                if row.get(key) is not None:
                    trial.set_user_attr(key, row[key])
            failed = [
                prefix
                for prefix in [""] + [f"{sc.name}_" for sc in scenarios]
                if row.get(f"{prefix}status") in (Status.INVALID, Status.ERROR, Status.DIVERGED, Status.UNRESOLVED)
            ]
            reason = None
            if failed or unmet or not _finite(value):
                reason = (
                    (row.get(f"{failed[0]}error") or f"{failed[0] or 'the'} run failed")
                    if failed
                    else f"constraint {unmet[0]!r} not met"
                    if unmet
                    else f"{objective.name} = {value!r} is not a finite number"
                )
                trial.set_user_attr("failed_because", reason)
                study.tell(trial, state=TrialState.FAIL)
            else:
                study.tell(trial, float(value))
            if progress is not None:
                progress(trial.number, row, reason)
    finally:
        if own:
            ex.close()
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE]
    if complete:
        best = study.best_trial
        data = apply_overrides(tomllib.loads(base), [as_override(k, v) for k, v in best.params.items()])
        data["name"] = f"{config.name} (optimised: {objective.direction} {objective.name})"
        best_cfg = config_from_dict(data, "best trial")
        (out / "best.toml").write_text(
            f"# best of {len(complete)} feasible trials: {objective.name} = {best.value!r}\n" + config_to_toml(best_cfg)
        )
    study.trials_dataframe().to_csv(out / "trials.csv", index=False)
    _history_plot(study, objective, out / "history.png")
    return study


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _history_plot(study, objective: Objective, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from optuna.trial import TrialState

    fig, ax = plt.subplots(figsize=(7, 4))
    ok = [t for t in study.trials if t.state == TrialState.COMPLETE]
    failed = [t for t in study.trials if t.state == TrialState.FAIL]
    if ok:
        xs = [t.number for t in ok]
        ys = [t.value for t in ok]
        ax.plot(xs, ys, "o", ms=4, label="feasible trial")
        pick = min if objective.direction == "minimize" else max
        best, run = [], None
        for y in ys:
            run = y if run is None else pick(run, y)
            best.append(run)
        ax.step(xs, best, where="post", color="C3", label="best so far")
    for t in failed:
        ax.axvline(t.number, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("trial")
    ax.set_ylabel(objective.name)
    ax.set_title(
        f"Optimisation history: {objective.direction} {objective.name}"
        + (f" ({len(failed)} failed or infeasible, grey)" if failed else "")
    )
    if ok:
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
