"""The package's layout: stages import only stages below them, no import cycles, few entries, small modules.

Stages, bottom to top (:data:`ORDER`): ``errors`` < ``robot`` < ``config`` < ``path`` < ``redundancy`` <
``control`` < ``motion`` < ``sim`` < ``outputs`` < ``studies`` < (``cli``, ``testing``). A stage is a direct
subpackage or module of ``tenseg_sim``; a module may import modules of its own stage and of stages below it,
nothing else. Every import counts, function-local ones included (a lazy import that dodges a cycle at import time
is still a dependency). The one exception: the package's own ``__init__`` imports
``tenseg_sim.outputs.render`` (``select_backend`` must run before anything imports mujoco). An import of the
package itself (``from tenseg_sim import __version__``: ``cli``, ``sim.model``) adds no edge: importing any
module runs the package's ``__init__`` first anyway (as ``shared/tools/layout_check.py`` counts it). Standard
library only (ast), no package import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "tenseg_sim"
ROOT = "tenseg_sim"
#: Stages bottom to top; names in one tuple share a rank (may not import each other).
ORDER = (("errors",), ("robot",), ("config",), ("path",), ("redundancy",), ("control",), ("motion",), ("sim",),
         ("outputs",), ("studies",), ("cli", "testing"))
RANK = {name: rank for rank, names in enumerate(ORDER) for name in names}
#: The root package's allowed imports (documented exception, see the module docstring).
ROOT_IMPORTS = {"tenseg_sim.outputs.render"}
MAX_ENTRIES = 12
MAX_LINES = 400


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted name -> file of every module of the package (a package is its ``__init__``)."""
    out = {}
    for p in sorted(package.rglob("*.py")):
        parts = list(p.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def imported(name: str, source: str, is_package: bool, known: set[str]) -> set[str]:
    """The package's modules that module ``name`` imports anywhere in ``source`` (the nearest known module)."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in known else module for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name and t.startswith(ROOT + "."):  # the root itself: no edge (module docstring)
                found.add(t)
    return found


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (function-local imports included)."""
    mods = modules(package)
    return {m: imported(m, p.read_text(), p.name == "__init__.py", set(mods)) for m, p in mods.items()}


def stage(module: str) -> str:
    """The stage of a module: ``tenseg_sim.robot.body`` -> ``robot``; the root package -> ``""``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def upward_edges(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Imports that break the stage order, as (importer, imported), sorted."""
    bad = []
    for u, vs in graph.items():
        for v in vs:
            su, sv = stage(u), stage(v)
            if su == "":  # the root package
                ok = v in ROOT_IMPORTS
            elif su not in RANK:
                ok = False  # a stage nobody placed in ORDER
            elif su == sv:
                ok = True
            else:
                ok = sv in RANK and RANK[sv] < RANK[su]
            if not ok:
                bad.append((u, v))
    return sorted(bad)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node, and self-loops (Tarjan, iterative)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1 or v in graph.get(v, ()):
                        out.append(sorted(comp))
    return sorted(out)


def stage_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Stage -> stages it imports (edges inside a stage dropped)."""
    out: dict[str, set[str]] = {}
    for u, vs in graph.items():
        out.setdefault(stage(u), set()).update(stage(v) for v in vs if stage(v) != stage(u))
    return out


# --- the checker itself, on synthetic graphs -------------------------------------------------------------------


def test_the_checker_finds_an_upward_edge_and_a_cycle():
    graph = {
        "tenseg_sim": {"tenseg_sim.outputs.render"},
        "tenseg_sim.robot.body": {"tenseg_sim.robot.geometry", "tenseg_sim.errors"},
        "tenseg_sim.robot.geometry": {"tenseg_sim.sim.simulation"},  # upward: robot -> sim
        "tenseg_sim.sim.simulation": {"tenseg_sim.robot.body", "tenseg_sim.config.scenario"},
        "tenseg_sim.config.scenario": {"tenseg_sim.outputs.render"},  # upward: config -> outputs
        "tenseg_sim.cli": {"tenseg_sim.studies.sweep", "tenseg_sim.testing.helpers"},  # testing shares cli's rank
        "tenseg_sim.studies.sweep": {"tenseg_sim.errors"},
        "tenseg_sim.testing.helpers": set(),
        "tenseg_sim.outputs.render": set(),
        "tenseg_sim.errors": set(),
    }
    assert upward_edges(graph) == [("tenseg_sim.cli", "tenseg_sim.testing.helpers"),
                                   ("tenseg_sim.config.scenario", "tenseg_sim.outputs.render"),
                                   ("tenseg_sim.robot.geometry", "tenseg_sim.sim.simulation")]
    assert cycles(graph) == [["tenseg_sim.robot.body", "tenseg_sim.robot.geometry", "tenseg_sim.sim.simulation"]]
    assert cycles(stage_graph(graph)) == [["robot", "sim"]]
    graph["tenseg_sim"].add("tenseg_sim.studies.sweep")  # the root's exception is one module, not a stage
    graph["tenseg_sim.newstage.x"] = {"tenseg_sim.errors"}  # a stage not in ORDER
    assert ("tenseg_sim", "tenseg_sim.studies.sweep") in upward_edges(graph)
    assert ("tenseg_sim.newstage.x", "tenseg_sim.errors") in upward_edges(graph)
    assert upward_edges({"tenseg_sim.sim.a": {"tenseg_sim.robot.b", "tenseg_sim.sim.c", "tenseg_sim.errors"}}) == []


def test_the_checker_reads_every_kind_of_import():
    known = {"tenseg_sim", "tenseg_sim.robot", "tenseg_sim.robot.body", "tenseg_sim.robot.geometry",
             "tenseg_sim.sim", "tenseg_sim.sim.simulation", "tenseg_sim.errors"}
    source = ("import numpy\n"
              "from tenseg_sim.robot import body\n"
              "from . import geometry\n"
              "from tenseg_sim import __version__\n"  # the root: no edge
              "def later():\n"
              "    from ..sim.simulation import run\n"  # function-local, relative
              "    import tenseg_sim.errors as e\n")
    assert imported("tenseg_sim.robot.kinematics", source, False, known) == {
        "tenseg_sim.robot.body", "tenseg_sim.robot.geometry", "tenseg_sim.sim.simulation", "tenseg_sim.errors"}
    assert imported("tenseg_sim.robot", "from .body import x\n", True, known) == {"tenseg_sim.robot.body"}


# --- the package ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_every_stage_is_placed_in_the_order():
    stages = {stage(m) for m in modules()} - {""}
    assert stages <= set(RANK), f"stages missing from ORDER: {sorted(stages - set(RANK))}"


def test_stages_import_only_stages_below_them(graph):
    assert upward_edges(graph) == []


def test_no_import_cycles(graph):
    assert cycles(graph) == [], "module cycles"
    assert cycles(stage_graph(graph)) == [], "stage cycles"


def test_few_top_level_entries():
    entries = sorted(e.name for e in PACKAGE.iterdir() if e.name not in ("__init__.py", "__pycache__")
                     and ((e.is_dir() and any(e.rglob("*.py"))) or e.suffix == ".py"))
    assert len(entries) <= MAX_ENTRIES, entries


@pytest.fixture(scope="module")
def sizes():
    return {m: len(p.read_text().splitlines()) for m, p in modules().items()}


def test_no_module_over_the_size_limit(sizes):
    over = {m: n for m, n in sizes.items() if n > MAX_LINES}
    assert over == {}
