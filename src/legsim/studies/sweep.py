"""Parameter sweeps: many runs of one configuration with some fields varied.

A sweep is a base configuration, a list of parameters and a sampling method:

* ``path=a,b,c``: a list of values (TOML each: ``100,1e3``, ``"grid","chain"``);
* ``path=lo:hi:n``: ``n`` evenly spaced values from ``lo`` to ``hi``;
* ``path=lo:hi``: bounds, sampled by ``random`` (uniform) or ``lhs`` (Latin hypercube),
  ``samples`` points with a ``seed`` (for an integer field, such as ``robot.body.n_blocks``,
  the whole numbers of the range, each equally likely). Lists and ranges are sampled uniformly among
  their values by those methods; ``grid`` takes the Cartesian product of lists and
  ranges (bounds need a sampling method).

Each point runs in a worker (:mod:`legsim.studies.executors`); its ``summary.json`` becomes a
row of the results table ``results.parquet`` and ``results.csv`` (lists flattened to
``name_1, name_2, ...``, per-joint dicts to ``name_hip_1, ...``). Each finished row is
appended at once to the journal ``rows.jsonl``, so a crash loses nothing already done;
the tables are rewritten from it at least every second and at the end. A failing point (invalid value,
divergence, exception) is a row with its ``status`` and ``error``; the sweep goes on.
Points are identified by a hash of their values: rerunning the same sweep into the
same directory skips the points already in the table.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import shutil
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from legsim.errors import ConfigError, LegsimError, OutputError
from legsim.result import Status
from legsim.rundir import atomic_path, check_directory, study_lock, write_atomic

if TYPE_CHECKING:
    from matplotlib.cm import ScalarMappable

#: the most points a study may have (each is a run and a row)
MAX_POINTS = 100_000

__all__ = [
    "Param",
    "parse_param",
    "check_path",
    "resolve_params",
    "sample_points",
    "point_id",
    "flatten_summary",
    "as_override",
    "run_point",
    "run_sweep",
    "load_results",
    "plot_sweep",
    "TIMING_COLUMNS",
]

#: columns that depend on the machine, not on the physics
TIMING_COLUMNS = ("wall_time_s", "real_time_factor", "task_time_s")


@dataclass(frozen=True)
class Param:
    """One swept field: either ``values`` (a list or range) or ``bounds`` (for sampling)."""

    path: str
    values: tuple | None = None
    bounds: tuple[float, float] | None = None
    text: str = ""
    integer: bool = False  # the field is an int: bounds give whole numbers (set by resolve_params)


def _toml_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def parse_param(text: str) -> Param:
    """Parse ``path=a,b,c``, ``path=lo:hi:n`` or ``path=lo:hi``.

    Raises:
        ConfigError: naming the text and the accepted forms.
    """
    forms = "use path=a,b,c (values), path=lo:hi:n (n points) or path=lo:hi (bounds for random/lhs)"
    if "=" not in text:
        raise ConfigError(f"--param {text!r}: no '='; {forms}")
    path, spec = (s.strip() for s in text.split("=", 1))
    if not path or not spec:
        raise ConfigError(f"--param {text!r}: empty field or value; {forms}")
    if ":" in spec and not spec.startswith(("[", '"', "'")):
        parts = spec.split(":")
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise ConfigError(f"--param {text!r}: {spec!r} is not numbers separated by ':'; {forms}") from None
        if len(parts) == 2:
            lo, hi = nums
            if not lo < hi:
                raise ConfigError(f"--param {text!r}: bounds must have low < high, got {lo} and {hi}")
            return Param(path, bounds=(lo, hi), text=text)
        if len(parts) == 3:
            lo, hi, n = nums
            if n > MAX_POINTS:
                raise ConfigError(
                    f"--param {text!r}: {n:g} values is more than a study may have ({MAX_POINTS}); "
                    "use fewer, or --method random / lhs with --samples N"
                )
            if n < 1 or n != int(n):
                raise ConfigError(f"--param {text!r}: the number of points must be a whole number >= 1, got {n}")
            return Param(path, values=tuple(float(v) for v in np.linspace(lo, hi, int(n))), text=text)
        raise ConfigError(f"--param {text!r}: too many ':'; {forms}")
    values = tuple(_toml_value(v) for v in _split_top(spec))
    return Param(path, values=values, text=text)


def _split_top(spec: str) -> list[str]:
    """Split on commas outside brackets and quotes (so [0.1, 0.2] stays one value)."""
    out, depth, quote, cur = [], 0, None, ""
    for ch in spec:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    out.append(cur)
    return [s.strip() for s in out if s.strip()]


def check_path(path: str):
    """The type annotation of the field ``path`` names.

    Raises:
        ConfigError: ``path`` names no configuration field (checked before any run starts).
    """
    import typing

    from pydantic import BaseModel

    from legsim.config import Config

    model: type[BaseModel] = Config
    keys = path.split(".")
    depth = 0
    while depth < len(keys):
        key = keys[depth]
        fields = model.model_fields
        if key not in fields:
            where = ".".join(keys[:depth]) or "the top level"
            hint = ""
            if depth == 0:
                for section in ("robot", "ground", "control", "gait", "simulation", "fall"):
                    try:
                        check_path(f"{section}.{path}")
                    except ConfigError:
                        continue
                    hint = f" (did you mean {section}.{path}?)"
                    break
            raise ConfigError(
                f"--param {path!r}: unknown field {key!r} in {where}{hint}; valid fields: {', '.join(fields)}"
            )
        ann = fields[key].annotation
        if typing.get_origin(ann) is dict:  # e.g. control.joints.<joint>.<gain>: skip the free key
            depth += 1
            ann = typing.get_args(ann)[1]
        if typing.get_origin(ann) is list:  # a whole list (e.g. gait.cpg.schedule) is one value
            return ann
        args = [ann, *typing.get_args(ann)]
        sub = next((a for a in args if isinstance(a, type) and issubclass(a, BaseModel)), None)
        if sub is None:
            if depth < len(keys) - 1:
                raise ConfigError(f"--param {path!r}: {'.'.join(keys[: depth + 1])} is a value, not a section")
            return ann
        if depth >= len(keys) - 1:
            raise ConfigError(f"--param {path!r} is a section; name one of its fields: {', '.join(sub.model_fields)}")
        model = sub
        depth += 1


def resolve_params(params: list[Param]) -> list[Param]:
    """Check every parameter's path and mark those that name integer fields (bounds give whole numbers)."""
    from dataclasses import replace

    paths = [p.path for p in params]
    twice = sorted({q for q in paths if paths.count(q) > 1})
    if twice:
        raise ConfigError(
            f"--param {twice[0]}: given {paths.count(twice[0])} times; give each field once, with all "
            "its values (a,b,c) or its range"
        )
    return [replace(p, integer=check_path(p.path) is int) for p in params]


def sample_points(params: list[Param], method: str = "grid", samples: int | None = None, seed: int = 0) -> list[dict]:
    """The sweep's points: dicts field path -> value, in a reproducible order.

    Raises:
        ConfigError: bounds with ``grid``, no ``samples`` for random/lhs, unknown method.
    """
    if method not in ("grid", "random", "lhs"):
        raise ConfigError(f"--method {method!r}: choose grid, random or lhs")
    if not params:
        raise ConfigError("a sweep needs at least one --param")
    if method == "grid":
        grid_values = [p.values for p in params if p.values is not None]
        if len(grid_values) < len(params):
            bad = next(p.text for p in params if p.values is None)
            raise ConfigError(
                f"--param {bad!r} gives bounds; use --method random or lhs with --samples N, "
                "or give values (a,b,c) or a range (lo:hi:n)"
            )
        size = math.prod(len(v) for v in grid_values)
        if size > MAX_POINTS:
            raise ConfigError(
                f"the grid has {size} points, more than a study may have ({MAX_POINTS}); "
                "use fewer values, or --method random / lhs with --samples N"
            )
        return [dict(zip((p.path for p in params), combo)) for combo in itertools.product(*grid_values)]
    if not samples or samples < 1:
        raise ConfigError(f"--method {method} needs --samples N (N >= 1)")
    if samples > MAX_POINTS:
        raise ConfigError(f"--samples {samples}: more than a study may have ({MAX_POINTS})")
    rng = np.random.default_rng(seed)
    if method == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(params), seed=rng).random(samples)
    else:
        u = rng.random((samples, len(params)))
    points = []
    for row in u:
        point: dict[str, object] = {}
        for p, x in zip(params, row):
            if p.bounds is not None and p.integer:
                lo, hi = int(p.bounds[0]), int(p.bounds[1])
                point[p.path] = min(lo + int(x * (hi - lo + 1)), hi)
            elif p.bounds is not None:
                point[p.path] = float(p.bounds[0] + x * (p.bounds[1] - p.bounds[0]))
            elif p.values is not None:
                point[p.path] = p.values[min(int(x * len(p.values)), len(p.values) - 1)]
        points.append(point)
    return points


def point_id(point: dict) -> str:
    """A stable 12-character id of a point's values."""
    return hashlib.sha1(json.dumps(point, sort_keys=True).encode()).hexdigest()[:12]


def flatten_summary(summary: dict) -> dict:
    """Scalars only: lists become ``key_1, key_2, ...``, dicts ``key_<name>``."""
    out = {}
    for k, v in summary.items():
        if isinstance(v, (list, tuple)):
            for i, x in enumerate(v, start=1):
                out[f"{k}_{i}"] = x
        elif isinstance(v, dict):
            for name, x in v.items():
                out[f"{k}_{name}"] = x
        else:
            out[k] = v
    return out


def as_override(path: str, value) -> str:
    """The ``path=value`` override text of a value (TOML syntax)."""
    import tomli_w

    text = tomli_w.dumps({"v": value}).strip()
    return f"{path}={text[len('v = ') :]}"


def run_point(base_toml: str, point: dict, save_dir: str | None = None) -> dict:
    """Run one point of a study (in a worker). Never raises: failures are rows.

    Args:
        base_toml: the resolved base configuration as TOML text.
        point: field path -> value.
        save_dir: if given, the run's files go to ``save_dir`` (summary, config, result).

    Returns:
        The flattened summary plus ``status``, ``error`` and ``task_time_s``.
    """
    t0 = time.perf_counter()
    from legsim.config import apply_overrides, config_from_dict
    from legsim.physics.simulation import simulate

    try:
        data = apply_overrides(tomllib.loads(base_toml), [as_override(k, v) for k, v in point.items()])
        cfg = config_from_dict(data, "sweep point " + ", ".join(f"{k}={v!r}" for k, v in point.items()))
        cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"progress": False})})
        result = simulate(cfg, reused_model(cfg))
        row = flatten_summary(result.summary)
        if save_dir is not None:
            try:
                result.save(save_dir)
            except OSError as e:  # the disk's failure, not the point's: the study stops, the point reruns
                return {
                    "status": Status.ERROR.value,
                    "error": f"{save_dir}: {e.strerror or e}",
                    UNSAVED: True,
                    "task_time_s": time.perf_counter() - t0,
                }
    except LegsimError as e:
        row = {"status": (Status.INVALID if isinstance(e, ValueError) else Status.ERROR).value, "error": str(e)}
    except Exception as e:  # a bug or a MuJoCo failure: keep it as a row, the study goes on
        row = {"status": Status.ERROR.value, "error": f"{type(e).__name__}: {e}"}
    row["task_time_s"] = time.perf_counter() - t0
    return row


#: the key of a row whose run could not be written (a full disk, an unwritable place): never a row
#: of the table, it stops the study and its point runs again on resume
UNSAVED = "unsaved"

_MODELS: dict = {}  # model key -> RobotModel, this worker's last few
_KEEP_MODELS = 4


def reused_model(cfg):
    """The worker's built model for ``cfg`` (:func:`legsim.robots.model.model_key`): points that change
    only the gait, the soil or other values outside the model share one, built once."""
    from legsim.robots.model import build_model, model_key

    key = model_key(cfg)
    robot = _MODELS.get(key)
    if robot is None:
        robot = build_model(cfg)
        if len(_MODELS) >= _KEEP_MODELS:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = robot
    return robot


def run_batch(base_toml: str, items: list[tuple[dict, str | None]], threads: int = 2) -> list[dict]:
    """Run several points in one worker task, ``threads`` at a time (never raises).

    legsim's engine steps with the GIL released (numba ``nogil``), so the simulations of
    a batch run side by side on the worker's threads; model building and summaries
    share the GIL. Each point is :func:`run_point`: a failure is that point's row, the
    others go on. Results are those of single runs, bit for bit (the same code).

    Args:
        base_toml: the resolved base configuration as TOML text.
        items: (point, save_dir or None) per run.
        threads: simulations at once.
    """
    from concurrent.futures import ThreadPoolExecutor

    if threads <= 1 or len(items) <= 1:
        return [run_point(base_toml, point, save) for point, save in items]
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(lambda item: run_point(base_toml, *item), items))


class _Table:
    """The results of a study directory.

    Every finished run is appended at once to ``rows.jsonl`` (the journal: a crash
    loses nothing already done, and a rerun resumes from it); ``results.parquet``
    and ``results.csv`` are rewritten from it atomically at most every
    ``interval`` seconds and when the study ends.
    """

    def __init__(self, directory: Path, param_names: list[str], interval: float = 1.0):
        self.dir = directory
        self.params = param_names
        self.interval = interval
        self.rows: dict[str, dict] = {}
        self._written = 0.0
        self.write_error = ""  # why the results tables could not be rewritten at the end, if so
        journal = directory / "rows.jsonl"
        if journal.exists():
            self._read_journal(journal)
        self._journal = journal.open("a")

    def _read_journal(self, journal: Path) -> None:
        """The finished rows; a torn line (a crash or a full disk mid-write) is dropped, so its point reruns."""
        text = journal.read_text(errors="replace")
        good, torn = [], 0
        for line in text.splitlines():
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                self.rows[rec["point_id"]] = rec
                good.append(line)
            except (json.JSONDecodeError, KeyError, TypeError):
                torn += 1
        if torn or (text and not text.endswith("\n")):
            tmp = journal.with_name(journal.name + ".tmp")
            tmp.write_text("".join(line + "\n" for line in good))
            tmp.replace(journal)  # the journal again ends with a whole line

    def add(self, row: dict) -> None:
        from legsim.result import json_ready

        line = json.dumps(json_ready(row)) + "\n"
        try:  # on disk before the next point is taken: a crash or a full disk loses no finished point
            self._journal.write(line)
            self._journal.flush()
            os.fsync(self._journal.fileno())
        except OSError as e:  # (a torn last line is dropped when the journal is read again)
            raise OutputError(
                f"{self.dir / 'rows.jsonl'}: {e.strerror or e}: the study stopped; {len(self.rows)} "
                "finished points are in the journal: free space (or give another --out) and rerun "
                "the same command to resume"
            ) from None
        self.rows[row["point_id"]] = row
        if time.perf_counter() - self._written >= self.interval:
            self.write()

    def frame(self):
        import pandas as pd

        df = pd.DataFrame(list(self.rows.values()))
        if df.empty:
            return df
        first = ["point_index", "point_id", *self.params, "status", "error"]
        cols = [c for c in first if c in df.columns] + [c for c in df.columns if c not in first]
        return df[cols].sort_values("point_index", kind="stable").reset_index(drop=True)

    def write(self) -> None:
        """Rewrite ``results.parquet`` and ``results.csv`` from the rows, each atomically; OutputError
        if the disk refuses (the journal has every row: the next run of the study writes them)."""
        df = self.frame()
        for name, writer in (
            ("results.parquet", lambda p: df.to_parquet(p, index=False)),
            ("results.csv", lambda p: df.to_csv(p, index=False)),
        ):
            try:
                with atomic_path(self.dir / name) as tmp:
                    writer(tmp)
            except OSError as e:
                raise OutputError(
                    f"{self.dir / name}: {e.strerror or e}: the results table was not rewritten; "
                    f"its {len(self.rows)} rows are in rows.jsonl: free space and rerun the same "
                    "command to resume (it writes the tables)"
                ) from None
        self._written = time.perf_counter()

    def close(self) -> None:
        """Write the tables (a failure is kept in :attr:`write_error`) and close the journal."""
        try:
            self.write()
        except OutputError as e:
            self.write_error = str(e)
        finally:
            self._journal.close()


class _Progress:
    """Finished / failed / remaining counts and time left, on a terminal bar or as log lines."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.failed = total, 0, 0
        self.t0 = time.perf_counter()
        self.bar = None
        self.enabled = enabled
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="run", file=sys.stderr)

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += not Status(status).completed
        left = self.total - self.done
        if self.bar is not None:
            self.bar.set_postfix(finished=self.done, failed=self.failed, remaining=left)
            self.bar.update(1)
        elif self.enabled:
            rate = (time.perf_counter() - self.t0) / self.done
            print(
                f"[{self.done}/{self.total}] {status:8s} failed {self.failed}, remaining {left}, "
                f"about {left * rate:.0f} s left",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


#: how many times a point lost to a dead worker is tried before it is recorded as lost
WORKER_ATTEMPTS = 3
#: the files a sweep writes into its directory
SWEEP_FILES = ("rows.jsonl", "results.parquet", "results.csv", "sweep.json", "base_config.toml", "runs")


def study_hash(base_toml: str, definition: dict) -> str:
    """A study's identity: the hash of its resolved base configuration and its definition."""
    text = base_toml + "\n" + json.dumps(definition, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _claim(out: Path, base_toml: str, definition: dict, overwrite: bool) -> None:
    """Resume only the same study: a different one in ``out`` is refused (or, with overwrite, removed)."""
    old = out / "sweep.json"
    if not old.exists():
        return
    try:
        stored = json.loads(old.read_text())
    except (OSError, ValueError):
        stored = {}
    same = stored.get("study_hash") == study_hash(base_toml, definition)
    if same:
        return
    if overwrite:
        for name in SWEEP_FILES:
            target = out / name
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
        return
    differs = [k for k in ("params", "method", "samples", "seed") if stored.get(k) != definition[k]]
    old_base = (out / "base_config.toml").read_text() if (out / "base_config.toml").exists() else None
    if old_base != base_toml:
        differs.append("the base configuration (the config file or --set)")
    raise ConfigError(
        f"{out} holds another study (it differs in {', '.join(differs) or 'its definition'}); "
        "choose a new --out, or pass --overwrite to replace it"
    )


def run_sweep(
    config,
    params: list[Param],
    out: str | Path,
    method: str = "grid",
    samples: int | None = None,
    seed: int = 0,
    executor=None,
    save_runs: bool = False,
    progress: bool = True,
    batch: int = 1,
    threads: int = 2,
    overwrite: bool = False,
):
    """Run a sweep into ``out`` and return its results table (a pandas DataFrame).

    Args:
        config: the base :class:`legsim.config.Config`.
        params: from :func:`parse_param`.
        executor: from :func:`legsim.studies.executors.make_executor` (default: all local cores).
        save_runs: also write every run's files under ``out/runs/<point_id>/``.
        batch: points per worker task (:func:`run_batch`); 1 sends every point on its own.
        threads: simulations a worker runs at once within a batch.
        overwrite: replace a different study found in ``out`` (else it is refused; the
            same study resumes).

    Raises:
        OutputError: ``out`` cannot be written, or another study is running in it now.
    """
    out = Path(out)
    check_directory(out)
    with study_lock(out):  # a second sweep into the same directory is refused at once
        return _run_sweep(
            config, params, out, method, samples, seed, executor, save_runs, progress, batch, threads, overwrite
        )


def _run_sweep(config, params, out, method, samples, seed, executor, save_runs, progress, batch, threads, overwrite):
    """:func:`run_sweep` with its directory's lock held."""
    from legsim.config import config_to_toml
    from legsim.studies.executors import make_executor

    params = resolve_params(params)
    points = sample_points(params, method, samples, seed)
    base = config_to_toml(config)
    definition = {"params": [p.text for p in params], "method": method, "samples": samples, "seed": seed}
    _claim(out, base, definition, overwrite)
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "base_config.toml", lambda f: f.write(base))
        sweep_json = (
            json.dumps({**definition, "points": len(points), "study_hash": study_hash(base, definition)}, indent=2)
            + "\n"
        )
        write_atomic(out / "sweep.json", lambda f: f.write(sweep_json))
        names = [p.path for p in params]
        table = _Table(out, names)
    except OSError as e:  # (a full disk, a read-only place: nothing has run)
        raise OutputError(
            f"{out}: {e.strerror or e}: the study cannot start there; free space or give another --out"
        ) from None
    # points to run: new ones, and those a dead worker lost in an earlier session
    todo = [
        (i, p) for i, p in enumerate(points) if point_id(p) not in table.rows or table.rows[point_id(p)].get("lost")
    ]
    own = executor is None
    ex = make_executor() if own else executor
    bar = _Progress(len(todo), progress)
    unsaved = ""
    try:
        size = max(1, int(batch))
        for attempt in range(1, WORKER_ATTEMPTS + 1):
            lost, cause, unsaved = _run_groups(ex, base, todo, size, threads, out, save_runs, table, bar, attempt)
            if unsaved:  # the disk is full or unwritable: stop, keep what finished, rerun the rest later
                raise OutputError(
                    f"{unsaved}: the run's files could not be written, so the study stopped after "
                    f"{len(table.rows)} of {len(points)} points (every finished one is in "
                    f"{out / 'rows.jsonl'}; the unwritten point is not: it runs again); free space "
                    "(or give another --out) and rerun the same command to resume"
                )
            if not lost:
                break
            todo = lost  # lost to a dead worker, not failed: a fresh pool tries them again
            if attempt == WORKER_ATTEMPTS or not (hasattr(ex, "restart") and ex.restart()):
                break
        for i, p in lost:
            row = {
                "status": Status.ERROR.value,
                "lost": True,
                "point_index": i,
                "point_id": point_id(p),
                **p,
                "error": f"the worker running it died {WORKER_ATTEMPTS} times ({cause}); a rerun tries it again"
                + (
                    '; every point was lost: if the study runs from a script, is it under `if __name__ == "__main__":`?'
                    if len(lost) == len(points)
                    else ""
                ),
            }
            table.add(row)
            bar.update(row["status"])
    finally:
        table.close()
        bar.close()
        if own:
            ex.close()
    if table.write_error:
        raise OutputError(table.write_error)
    if not table.rows:
        return table.frame()
    return load_results(out)  # as stored: the same types whether resumed or not


def _run_groups(ex, base, todo, size, threads, out, save_runs, table, bar, attempt):
    """Submit ``todo`` in groups of ``size`` and record every finished row; return the points
    a dead worker lost (the run did not fail: its worker did), why, and the first run whose files
    could not be written ("" if none: the study stops at it, its point unrecorded)."""
    handles = {}
    lost, cause = [], ""
    for start in range(0, len(todo), size):
        group = todo[start : start + size]
        items = [(p, str(out / "runs" / point_id(p)) if save_runs else None) for _, p in group]
        try:
            if size == 1:
                handles[ex.submit(run_point, base, *items[0])] = group
            else:
                handles[ex.submit(run_batch, base, items, threads)] = group
        except Exception as e:  # the pool broke (a worker died) before it took these points
            lost += todo[start:]
            cause = f"{type(e).__name__}: {e}"
            break
    for h in ex.as_completed(list(handles)):
        group = handles[h]
        try:
            rows = ex.result(h)
        except Exception as e:  # run_point never raises: the worker process itself died
            lost += group
            cause = f"{type(e).__name__}: {e}"
            continue
        rows = [rows] if isinstance(rows, dict) else rows
        unsaved = next((row["error"] for row in rows if row.get(UNSAVED)), "")
        for (i, p), row in zip(group, rows):
            if row.get(UNSAVED):
                continue
            row.update({"point_index": i, "point_id": point_id(p), **p})
            if attempt > 1:
                row["attempts"] = attempt
            table.add(row)
            bar.update(row["status"])
        if unsaved:
            return lost, cause, unsaved
    return lost, cause, ""


def load_results(directory: str | Path):
    """The results table of a study directory (pandas DataFrame)."""
    import pandas as pd

    path = Path(directory) / "results.parquet"
    if not path.exists():
        raise LegsimError(f"{directory}: no results.parquet; run `legsim sweep ... --out {directory}` first")
    return pd.read_parquet(path)


def plot_sweep(directory: str | Path, metric: str, x: str | None = None, y: str | None = None):
    """A metric against one swept parameter (line) or two (heatmap). Returns the Figure.

    Raises:
        LegsimError: unknown metric or parameter (the message lists the valid ones).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    directory = Path(directory)
    df = load_results(directory)
    swept = [p.split("=", 1)[0].strip() for p in json.loads((directory / "sweep.json").read_text())["params"]]
    numeric = [
        c
        for c in df.columns
        if c not in swept and c != "point_index" and df[c].dtype.kind in "fiub" and c not in TIMING_COLUMNS
    ]
    if metric not in df.columns:
        raise LegsimError(f"unknown metric {metric!r}; metrics in this sweep: {', '.join(numeric)}")
    axes = [a for a in (x, y) if a] or swept[:2]
    for a in axes:
        if a not in swept:
            raise LegsimError(f"{a!r} is not a swept parameter; swept: {', '.join(swept)}")
    walked = df["status"] == Status.OK.value
    fell = df["status"] == Status.FELL.value
    failed = ~(walked | fell)
    raw = df[metric].astype(float)
    values = raw.where(walked)  # the colour / line scale holds the runs that walked their duration
    fig, ax = plt.subplots(figsize=(7, 5))
    if len(axes) == 1:
        a = axes[0]
        others = [s for s in swept if s != a]
        groups = df.groupby(others, sort=True) if others else [((), df)]
        for key, part in groups:  # one line per value of the other swept parameters (no zig-zag)
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{o} = {v:.4g}" if isinstance(v, float) else f"{o} = {v}" for o, v in zip(others, key))
            order = np.argsort(part[a].to_numpy(dtype=float))
            ax.plot(
                part[a].to_numpy(dtype=float)[order], values[part.index].to_numpy()[order], "o-", label=label or metric
            )
        if fell.any():
            ax.plot(df.loc[fell, a].astype(float), raw[fell], "rx", ms=9, label="fell (not on the lines)")
        for xv in df.loc[failed, a].astype(float):
            ax.axvline(xv, color="0.7", ls=":", lw=1)
        ax.set_xlabel(a)
        ax.set_ylabel(metric)
        ax.legend(fontsize="small")
    else:
        a, b = axes[:2]
        xs, ys = np.unique(df[a].astype(float)), np.unique(df[b].astype(float))
        if xs.size * ys.size == len(df):  # a grid: heatmap
            grid = np.full((ys.size, xs.size), np.nan)
            for xv, yv, v in zip(df[a].astype(float), df[b].astype(float), values):
                grid[np.searchsorted(ys, yv), np.searchsorted(xs, xv)] = v
            im: ScalarMappable = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", extent=None)
            ax.set_xticks(range(xs.size), [f"{v:.3g}" for v in xs])
            ax.set_yticks(range(ys.size), [f"{v:.3g}" for v in ys])
            cell = lambda rows: (
                np.searchsorted(xs, df.loc[rows, a].astype(float)),
                np.searchsorted(ys, df.loc[rows, b].astype(float)),
            )
        else:
            im = ax.scatter(df[a].astype(float), df[b].astype(float), c=values, cmap="viridis")
            cell = lambda rows: (df.loc[rows, a].astype(float), df.loc[rows, b].astype(float))
        if fell.any():  # fallen and failed runs are marked, never painted in the scale's colours
            ax.plot(*cell(fell), "rx", ms=12, mew=2, label="fell")
        if failed.any():
            ax.plot(*cell(failed), "ks", mfc="none", ms=12, label="failed")
        if fell.any() or failed.any():
            ax.legend(fontsize="small", loc="upper right")
        fig.colorbar(im, ax=ax, label=metric + " (runs that walked)")
        ax.set_xlabel(a)
        ax.set_ylabel(b)
    parts = [f"{int(fell.sum())} fell" if fell.any() else "", f"{int(failed.sum())} failed" if failed.any() else ""]
    counts = ", ".join(c for c in parts if c)
    ax.set_title(f"{metric} over the sweep" + (f" ({counts}: marked, not in the scale)" if counts else ""))
    fig.tight_layout()
    return fig
