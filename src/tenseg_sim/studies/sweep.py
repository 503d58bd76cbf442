"""Parameter sweeps: a spec expands to episodes, run on a process pool or a Dask cluster.

:class:`SweepSpec` (TOML: a ``[base]`` scenario or generator with ``obstacles`` and ``seeds``, and a
``[vary]`` table whose cartesian product gives the episodes: ``segments``, ``controller`` or any
key ``--set`` takes) is checked whole before anything runs (:meth:`SweepSpec.check`).
:func:`sweep` runs the episodes without video and appends one row per episode to ``results.csv``
as it finishes (every ``metrics.json`` field, the parameters, the seed, the git revision and the
package versions); an episode that raises becomes a failed row (:func:`failed`).
:func:`read_results` reads the rows back. Re-running the same sweep skips finished episodes, so
a killed sweep resumes losing nothing; the same spec gives the same rows apart from
:data:`TIMING_COLUMNS` (and :data:`NESTED_TIMING`).

More: the documentation's *Sweeps and studies* page (``docs/sweeps.md``).
"""

from __future__ import annotations

import csv
import itertools
import json
import tomllib
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tenseg_sim.config import overrides
from tenseg_sim.config.validation import check_number
from tenseg_sim.errors import ScenarioError, TensegSimError
from tenseg_sim.outputs.record import PACKAGES, provenance
from tenseg_sim.sim.recorder import METRICS as RUN_METRICS

#: Columns that measure time and so differ between identical runs.
TIMING_COLUMNS = ("wall_time", "plan_time", "motion_plan_time", "rollout_time", "control_time", "physics_time",
                  "record_time", "other_time", "control_step_us")
#: Keys of the nested columns (``strategy``, ``diagnosis``) that measure time likewise.
NESTED_TIMING = ("time_s", "planning_time")
#: Metrics columns of every row, every ``metrics.json`` field in its order (nested ones as JSON; missing ones
#: stay empty in failed rows). The metric ``scenario`` (the scenario's name) is the column ``scenario_name``:
#: ``scenario`` is the episode's base (a generator, a shipped name or a path); ``controller`` stays the varied
#: value where the controller is varied.
METRICS = tuple("scenario_name" if m.name == "scenario" else m.name for m in RUN_METRICS if m.name != "segments")


#: Varied keys whose values are integers.
INTEGER_KEYS = ("segments", "robot.segments")


def parse_range(value: Any, key: str, integer: bool = False) -> list:
    """``"A:B"`` (inclusive), a list or a scalar, as a list.

    Args:
        value: What the spec or the command line holds.
        key: Name for the message, e.g. ``vary.segments``.
        integer: Require integers; strings are parsed (``"3"``, ``"3,5,8"``).

    Raises:
        ScenarioError: A malformed or empty range, or a value that is not an integer.
    """
    if isinstance(value, str) and ":" in value:
        try:
            lo, hi = (int(v) for v in value.split(":"))
        except ValueError:
            raise ScenarioError(key, f"range must be 'A:B' with integers, got {value!r}") from None
        if hi < lo:
            raise ScenarioError(key, f"range {value!r} is empty (A must be <= B)")
        return list(range(lo, hi + 1))
    if integer and isinstance(value, str):
        value = value.split(",")
    values = list(value) if isinstance(value, (list, tuple)) else [value]
    return [_integer(v, key) for v in values] if integer else values


def _integer(value: Any, key: str) -> int:
    if isinstance(value, str):
        try:
            return int(value)
        except ValueError:
            raise ScenarioError(key, f"must be an integer, 'A:B' or a comma-separated list, got {value!r}") from None
    return check_number(value, key, integer=True)


@dataclass(frozen=True)
class Episode:
    """One run of a sweep.

    Attributes:
        scenario: A generator name, a shipped name or a path.
        params: Varied values, e.g. ``{"segments": 10, "controller": "paper", "seed": 3}``.
        obstacles: Obstacle count of generated scenarios (``None``: the generator's own).
    """

    scenario: str
    params: tuple[tuple[str, Any], ...]
    obstacles: int | None = None

    @property
    def id(self) -> str:
        """Stable identity of the episode (used to resume)."""
        return json.dumps({"scenario": self.scenario, "obstacles": self.obstacles, **dict(self.params)},
                          sort_keys=True)


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes:
        scenario: A generator name (:data:`tenseg_sim.studies.generators.GENERATORS`), a shipped
            scenario name or a path.
        obstacles: Obstacles per generated scenario (``None``: the generator's own).
        seeds: Seeds of generated scenarios (ignored otherwise).
        vary: Field name -> values; ``segments``, ``controller``, ``robot.*``, or a controller
            field (``planner.*``, ``loop.*``, ``tracking.*``, ``tasks.<name>.*``,
            ``limits.<name>.*``; :meth:`tenseg_sim.control.controller.Controller.override`).
    """

    scenario: str = "random"
    obstacles: int | None = None
    seeds: tuple[int, ...] = (0,)
    vary: tuple[tuple[str, tuple], ...] = (("controller", ("global",)),)

    @classmethod
    def load(cls, path: str | Path) -> SweepSpec:
        """Read a spec file (see the module docstring)."""
        try:
            data = tomllib.loads(Path(path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ScenarioError("spec", f"cannot read {path}: {exc}") from None
        unknown = set(data) - {"base", "vary"}
        if unknown:
            raise ScenarioError(sorted(unknown)[0], "unknown table; allowed: base, vary", str(path))
        base = data.get("base", {})
        bad = set(base) - {"scenario", "obstacles", "seeds"}
        if bad:
            raise ScenarioError(f"base.{sorted(bad)[0]}", "unknown key; allowed: obstacles, scenario, seeds", str(path))
        vary = {k: tuple(parse_range(v, f"vary.{k}", k in INTEGER_KEYS)) for k, v in data.get("vary", {}).items()}
        return cls(base.get("scenario", "random"), base.get("obstacles"),
                   tuple(parse_range(base.get("seeds", 0), "base.seeds", True)), tuple(vary.items()))

    @property
    def generated(self) -> bool:
        """Whether the base scenario comes from a generator (and so varies with the seed)."""
        from tenseg_sim.studies.generators import GENERATORS

        return self.scenario in GENERATORS

    def episodes(self) -> list[Episode]:
        """The cartesian product of the varied values (and seeds, for random scenarios)."""
        axes = list(self.vary) + ([("seed", self.seeds)] if self.generated else [])
        names = [k for k, _ in axes]
        return [Episode(self.scenario, tuple(zip(names, combo, strict=True)), self.obstacles)
                for combo in itertools.product(*(v for _, v in axes))]

    def check(self) -> None:
        """Refuse the spec before anything runs: an unknown scenario, controller or key, or a value no row accepts.

        Every combination of the varied values is tried: the controller keys on its preset, the
        scenario keys on the base scenario (the first seed's, for generators; their robot fields are
        only checked by name). A value is refused where it fails on its own (on a varied preset and
        the base scenario) and in every combination it is part of; any other combination that
        fails runs as a failed row (``loop.slow_error`` 0.6 with ``loop.stop_error`` 0.5, where 0.7
        takes it; 0.45 with 0.4, each valid on its own).

        Raises:
            TensegSimError: The first value refused (the one its error names, where there is one),
                naming the key.
        """
        from tenseg_sim.control.controller import Controller

        vary = dict(self.vary)
        for key in vary:
            _check_vary_key(key)
        if self.obstacles is not None:
            check_number(self.obstacles, "base.obstacles", integer=True, minimum=0, strict=False)
        presets = {name: Controller.load(name) for name in vary.get("controller", ("global",))}
        base = _base_scenario(Episode(self.scenario, (), self.obstacles), {"seed": self.seeds[0]})
        failing: dict[tuple[str, str], ScenarioError] = {}
        passing: set[tuple[str, str]] = set()
        scenarios: dict[str, ScenarioError | None] = {}
        for combo in itertools.product(*vary.values()):
            values = dict(zip(vary, combo, strict=True))
            error = _combination_error(values, presets, base, self.generated, scenarios)
            for slot in ((key, repr(value)) for key, value in values.items()):
                if error is None:
                    passing.add(slot)
                else:
                    failing.setdefault(slot, error)
        refused = [(slot, exc) for slot, exc in failing.items() if slot not in passing
                   and _fails_alone(slot, vary, presets, base, self.generated, scenarios)]
        if refused:
            (key, value), exc = next((r for r in refused if r[1].key == r[0][0]), refused[0])
            raise exc if exc.key == key else ScenarioError(f"vary.{key} = {value}", str(exc)) from None


def _check_vary_key(key: str) -> None:
    if key == "seed":
        raise ScenarioError("vary.seed", "seeds are not varied: set [base] seeds (or --seeds)")
    if key != "controller":
        overrides.check_key(key)


def _fails_alone(slot: tuple[str, str], vary: dict, presets: dict, base, generated: bool,
                 scenarios: dict[str, ScenarioError | None]) -> bool:
    """Whether the varied value of ``slot`` (``(key, repr(value))``) fails on its own on some varied preset."""
    key, text = slot
    value = next(v for v in vary[key] if repr(v) == text)
    alone = [{key: value}] if key == "controller" else [{"controller": name, key: value} for name in presets]
    return any(_combination_error(values, presets, base, generated, scenarios) for values in alone)


def _combination_error(values: dict[str, Any], presets: dict, base, generated: bool,
                       scenarios: dict[str, ScenarioError | None]) -> ScenarioError | None:
    """Why one combination of varied values is invalid, or ``None``; ``scenarios`` caches the scenario checks."""
    try:
        for key in INTEGER_KEYS:
            if key in values:
                check_number(values[key], f"vary.{key}", integer=True, minimum=1, strict=False)
        controller = [(k, v) for k, v in values.items() if overrides.is_controller_key(k)]
        overrides.overridden_controller(presets[values.get("controller", "global")], controller)
    except ScenarioError as exc:
        return exc
    scenario = [(k, v) for k, v in values.items() if overrides.is_scenario_key(k)
                and not (generated and k.startswith(("robot.", "segments")))]
    if repr(scenario) not in scenarios:
        try:
            overrides.overridden_scenario(base, scenario).check_reachable()
            scenarios[repr(scenario)] = None
        except ScenarioError as exc:
            scenarios[repr(scenario)] = exc
    return scenarios[repr(scenario)]


def _base_scenario(ep: Episode, params: dict):
    """The episode's scenario before overrides; a generator consumes (pops) segments, robot.a and robot.b."""
    from tenseg_sim.config.loading import load_scenario
    from tenseg_sim.studies.generators import GENERATORS, generate

    if ep.scenario not in GENERATORS:
        return load_scenario(ep.scenario)
    segments = params.pop("segments", params.pop("robot.segments", None))
    return generate(ep.scenario, params.pop("seed", 0), segments, ep.obstacles, params.pop("robot.a", None),
                    params.pop("robot.b", None))


def setup(ep: Episode):
    """The scenario and controller of an episode, varied values applied.

    Returns:
        ``(scenario, controller)``.

    Raises:
        TensegSimError: A value that is invalid (alone or in this combination).
    """
    from tenseg_sim.sim.resolve import resolve

    params = dict(ep.params)
    preset = params.pop("controller", "global")
    sc = _base_scenario(ep, params)
    params.pop("seed", None)
    return resolve(sc, preset, params.items())


def run_episode(ep: Episode) -> dict[str, Any]:
    """Run one episode; never raises: an error becomes a failed row carrying it."""
    from tenseg_sim.sim import simulation

    row: dict[str, Any] = {"episode": ep.id, "scenario": ep.scenario, **dict(ep.params), "error": ""}
    try:
        metrics = simulation.run(*setup(ep)).metrics
        row.update({k: metrics["scenario" if k == "scenario_name" else k] for k in METRICS if k not in row})
        row["segments"] = metrics["segments"]
    except (TensegSimError, TypeError, ValueError) as exc:  # values valid alone but not together, a failed plan
        row.update({"success": False, "reason": f"error: {exc}", "error": f"{type(exc).__name__}: {exc}"})
    return row


def _columns(spec: SweepSpec) -> list[str]:
    varied = [k for k, _ in spec.vary] + (["seed"] if spec.generated else [])
    base = ["episode", "scenario"] + [k for k in varied if k != "segments"] + ["segments"]
    return base + [k for k in METRICS if k not in base] + ["error", "git_revision"] + [f"version_{p}" for p in PACKAGES]


def finished(results: Path) -> set[str]:
    """Episode ids already recorded in a results file."""
    if not results.exists():
        return set()
    with results.open(newline="") as f:
        return {row["episode"] for row in csv.DictReader(f)}


def _iterate(todo: list[Episode], workers: int, dask: str | None) -> Iterator[dict]:
    if dask:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed

        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True) if dask == "local" else None
        with Client(cluster if cluster is not None else dask) as client:
            futures = client.map(run_episode, todo, pure=False)
            for fut in dask_completed(futures):
                yield fut.result()
        if cluster is not None:
            cluster.close()
    elif workers <= 1:
        yield from map(run_episode, todo)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for fut in as_completed([pool.submit(run_episode, ep) for ep in todo]):
                yield fut.result()


def sweep(spec: SweepSpec, out: str | Path, workers: int = 1, dask: str | None = None,
          progress: bool = True) -> Path:
    """Run every episode of ``spec`` not yet in ``out/results.csv``; write summary plots.

    Args:
        spec: The sweep.
        out: Output folder.
        workers: Local processes (or Dask LocalCluster workers).
        dask: ``None`` for the local pool, ``"local"`` for a Dask LocalCluster, or a
            scheduler address such as ``tcp://host:8786``.
        progress: Show a progress bar with ETA.

    Returns:
        The results file.

    Raises:
        TensegSimError: The spec is invalid (:meth:`SweepSpec.check`; nothing runs), or ``out``
            holds a different sweep.
    """
    from tqdm import tqdm

    spec.check()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.csv"
    done = finished(results)
    todo = [ep for ep in spec.episodes() if ep.id not in done]
    columns = _columns(spec)
    if results.exists():
        with results.open(newline="") as f:
            header = next(csv.reader(f), [])
        if header != columns:
            raise TensegSimError(f"{results} holds a different sweep (other columns); pick another --out")
    prov = provenance()
    new = not results.exists()
    with results.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        if new:
            writer.writeheader()
        for row in tqdm(_iterate(todo, workers, dask), total=len(todo), desc="sweep", unit="episode",
                        disable=not progress, mininterval=1.0):
            row.update(prov)
            writer.writerow({k: json.dumps(v) if isinstance(v, (dict, list, tuple)) else v for k, v in row.items()})
            f.flush()
    from tenseg_sim.studies.sweep_plots import plot_sweep

    plot_sweep(read_results(results), out)
    return results


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results file, numbers parsed."""
    def parse(v: str) -> Any:
        if v in ("", "None"):
            return None
        if v in ("True", "False"):
            return v == "True"
        try:
            return json.loads(v)
        except ValueError:
            return v

    with Path(path).open(newline="") as f:
        return [{k: v if k == "episode" else parse(v) for k, v in row.items()} for row in csv.DictReader(f)]


def failed(rows: Iterable[dict]) -> list[dict]:
    """Rows of episodes that raised (their ``error`` column is set)."""
    return [r for r in rows if r.get("error")]


def comparable(rows: Iterable[dict]) -> list[dict]:
    """Rows without timing and provenance columns, nor nested timings, sorted by episode (for determinism checks)."""
    drop = set(TIMING_COLUMNS) | {"git_revision"} | {f"version_{p}" for p in PACKAGES}
    return sorted(({k: _untimed(v) for k, v in r.items() if k not in drop} for r in rows), key=lambda r: r["episode"])


def _untimed(value: Any) -> Any:
    """``value`` without the keys of :data:`NESTED_TIMING`, at any depth."""
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if k not in NESTED_TIMING}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


__all__ = ["Episode", "SweepSpec", "sweep", "run_episode", "read_results", "comparable", "failed", "parse_range",
           "provenance"]
