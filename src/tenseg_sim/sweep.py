"""Parameter sweeps: a spec expands to episodes, run on a process pool or a Dask cluster.

A spec (TOML)::

    [base]
    scenario = "random"     # a generator (tenseg_sim.generators: random, dense), a shipped name, or a path
    obstacles = 5           # generators only (default: the generator's own)
    seeds = "0:9"           # generators only; "A:B" includes both ends, or a list
    [vary]                  # every combination is one episode (cartesian product)
    segments = "3:30"
    controller = ["paper", "osqp", "pinv"]
    "limits.obstacle_distance.margin" = [0.01, 0.02]   # any controller field (Controller.override)
    "robot.stiffness" = [2000.0]      # any robot field

Each episode runs without video; its row holds every ``metrics.json`` field
(nested ones as JSON), the parameters, the seed, the git revision and the
package versions. Rows are appended to ``results.csv`` as episodes finish;
an episode that raises becomes a failed row carrying the error. Re-running
the same sweep skips episodes already in ``results.csv``, so a sweep killed
mid-way resumes losing nothing. The same spec gives the same rows apart from
the timing columns (:data:`TIMING_COLUMNS`).
"""

from __future__ import annotations

import csv
import importlib.metadata
import itertools
import json
import subprocess
import tomllib
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tenseg_sim.errors import ScenarioError, TensegSimError

#: Columns that measure time and so differ between identical runs.
TIMING_COLUMNS = ("wall_time", "plan_time", "control_time", "physics_time", "control_step_us")
#: Metrics columns of every row (missing ones stay empty in failed rows).
METRICS = ("success", "reason", "contacts", "self_contacts", "min_clearance", "min_self_clearance",
           "min_reference_clearance", "final_error", "path_length",
           "planned_length", "joint_motion", "max_tracking_error", "max_ee_step_error", "steps", "step_status",
           "corrected_steps", "shortened_steps", "saturated_steps", "sim_time", "wall_time", "plan_time",
           "control_time", "physics_time", "control_step_us", "first_contact", "first_self_contact")
PACKAGES = ("tenseg-sim", "mujoco", "numpy", "scipy", "osqp", "daqp", "numba")


def parse_range(value: Any, key: str) -> list:
    """``"A:B"`` (inclusive) or a list or a scalar, as a list."""
    if isinstance(value, str) and ":" in value:
        try:
            lo, hi = (int(v) for v in value.split(":"))
        except ValueError:
            raise ScenarioError(key, f"range must be 'A:B' with integers, got {value!r}") from None
        if hi < lo:
            raise ScenarioError(key, f"range {value!r} is empty (A must be <= B)")
        return list(range(lo, hi + 1))
    return list(value) if isinstance(value, list) else [value]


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
        scenario: A generator name (:data:`tenseg_sim.generators.GENERATORS`), a shipped
            scenario name or a path.
        obstacles: Obstacles per generated scenario (``None``: the generator's own).
        seeds: Seeds of generated scenarios (ignored otherwise).
        vary: Field name -> values; ``segments``, ``controller``, ``robot.*``, or a controller
            field (``planner.*``, ``loop.*``, ``tracking.*``, ``tasks.<name>.*``,
            ``limits.<name>.*``; :meth:`tenseg_sim.controller.Controller.override`).
    """

    scenario: str = "random"
    obstacles: int | None = None
    seeds: tuple[int, ...] = (0,)
    vary: tuple[tuple[str, tuple], ...] = (("controller", ("daqp",)),)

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
        vary = {k: tuple(parse_range(v, f"vary.{k}")) for k, v in data.get("vary", {}).items()}
        return cls(base.get("scenario", "random"), base.get("obstacles"),
                   tuple(parse_range(base.get("seeds", 0), "base.seeds")), tuple(vary.items()))

    @property
    def generated(self) -> bool:
        """Whether the base scenario comes from a generator (and so varies with the seed)."""
        from tenseg_sim.generators import GENERATORS

        return self.scenario in GENERATORS

    def episodes(self) -> list[Episode]:
        """The cartesian product of the varied values (and seeds, for random scenarios)."""
        axes = list(self.vary) + ([("seed", self.seeds)] if self.generated else [])
        names = [k for k, _ in axes]
        return [Episode(self.scenario, tuple(zip(names, combo, strict=True)), self.obstacles)
                for combo in itertools.product(*(v for _, v in axes))]


#: Prefixes of the controller fields a sweep can vary.
CONTROLLER_FIELDS = ("planner.", "loop.", "tracking.", "tasks.", "limits.")


def _controller(params: dict):
    from tenseg_sim.controller import Controller

    ctl = Controller.load(params.get("controller", "daqp"))
    for key, value in params.items():
        if key.startswith(CONTROLLER_FIELDS):
            ctl = ctl.override(key, value)
    return ctl


def _scenario(ep: Episode, params: dict):
    from tenseg_sim.generators import GENERATORS, generate
    from tenseg_sim.scenario import Scenario

    robot = {k.split(".", 1)[1]: v for k, v in params.items() if k.startswith("robot.")}
    if "segments" in params:
        robot["segments"] = params["segments"]
    if ep.scenario in GENERATORS:
        sc = generate(ep.scenario, params.get("seed", 0), robot.pop("segments", None), ep.obstacles,
                      robot.pop("a", None), robot.pop("b", None))
    else:
        sc = Scenario.load(ep.scenario)
    return sc.with_robot(**robot) if robot else sc


def run_episode(ep: Episode) -> dict[str, Any]:
    """Run one episode; never raises: an error becomes a failed row carrying it."""
    from tenseg_sim import simulation

    params = dict(ep.params)
    row: dict[str, Any] = {"episode": ep.id, "scenario": ep.scenario, **params, "error": ""}
    try:
        unknown = [k for k in params if k not in ("segments", "controller", "seed")
                   and not k.startswith(("robot.", *CONTROLLER_FIELDS))]
        if unknown:
            raise ScenarioError(f"vary.{unknown[0]}", "unknown field; vary segments, controller, robot.*, "
                                                      "planner.*, loop.*, tracking.*, tasks.* or limits.*")
        result = simulation.run(_scenario(ep, params), _controller(params))
        row.update({k: result.metrics.get(k) for k in METRICS})
        row["segments"] = result.metrics["segments"]
    except (TensegSimError, TypeError, ValueError) as exc:  # TypeError: a field that does not exist
        row.update({"success": False, "reason": f"error: {exc}", "error": f"{type(exc).__name__}: {exc}"})
    return row


def provenance() -> dict[str, str]:
    """Git revision of the source tree and versions of the key packages."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        rev = "unknown"
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[f"version_{pkg}"] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            versions[f"version_{pkg}"] = ""
    return {"git_revision": rev, **versions}


def _columns(spec: SweepSpec) -> list[str]:
    varied = [k for k, _ in spec.vary] + (["seed"] if spec.generated else [])
    base = ["episode", "scenario"] + [k for k in varied if k != "segments"] + ["segments"]
    return base + list(METRICS) + ["error", "git_revision"] + [f"version_{p}" for p in PACKAGES]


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
    """
    from tqdm import tqdm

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
    from tenseg_sim.plots import plot_sweep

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


def comparable(rows: Iterable[dict]) -> list[dict]:
    """Rows without timing and provenance columns, sorted by episode (for determinism checks)."""
    drop = set(TIMING_COLUMNS) | {"git_revision"} | {f"version_{p}" for p in PACKAGES}
    return sorted(({k: v for k, v in r.items() if k not in drop} for r in rows), key=lambda r: r["episode"])


__all__ = ["Episode", "SweepSpec", "sweep", "run_episode", "read_results", "comparable", "parse_range"]
