"""The house: imports run one way (no circle, function-level imports included; the folders
in the order of LAYERS), concept modules never import a command, and no module of
``pco`` outgrows one sitting."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pco"
ENV = {**os.environ, "PYTHONPATH": str(PACKAGE.parent)}
MAX_LINES = 450  # a module over this becomes a folder with a face (DESIGN.md)


def package_modules(root: Path = PACKAGE) -> dict[str, Path]:
    """Every module of the package at ``root``: dotted name -> file (a package by its
    ``__init__.py``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        parts = parts[:-1] if parts[-1] == "__init__" else parts
        out[".".join(parts)] = path
    return out


def concept_modules() -> dict[str, Path]:
    """Every module of pco outside the commands (pco.cli and pco.__main__)."""
    return {name: path for name, path in package_modules().items()
            if name.split(".")[:2] != ["pco", "cli"] and name != "pco.__main__"}


def imported_names(name: str, path: Path, top_level_only: bool = False) -> set[str]:
    """Absolute names of every module an ``import`` in ``path`` names (relative ones resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in (tree.body if top_level_only else ast.walk(tree)):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            out |= {base} | {f"{base}.{alias.name}" for alias in node.names}
    return out


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the modules of ``modules`` it imports, at the top or inside a function.

    ``from a.b import c`` names ``a.b`` and, when it is a module, ``a.b.c``. A module's own
    packages are left out: they are always imported before it (``from pco import viz``
    in ``pco.report`` leads to ``pco.viz``, not back to ``pco``)."""
    return {name: {n for n in imported_names(name, path)
                   if n in modules and n != name and not name.startswith(n + ".")}
            for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle as [a, b, ..., a], or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m):
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state and (cycle := visit(n)):
                return cycle
        state[m] = 2
        path.pop()
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)):
            return cycle
    return None


def test_imported_names_resolves_relative_imports(tmp_path):
    path = tmp_path / "x.py"
    path.write_text("from .cli import main\nfrom .. import cli\nimport pco.cli.train\n")
    assert {"pco.data.cli", "pco.cli", "pco.cli.train"} <= imported_names("pco.data.x", path)


def test_no_import_circle_function_level_imports_included():
    modules = package_modules()
    assert {"pco.evaluation.experiments", "pco.report.plan", "pco.report.pipeline",
            "pco.viz.explorer"} <= set(modules)
    graph = import_graph(modules)
    # a function-level import is an edge
    assert "pco.training.costs" in graph["pco.evaluation.experiments"]
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_circle_through_a_function_level_import(tmp_path):
    """A package whose ``a`` imports ``b`` at the top and ``b`` imports ``a`` in a function."""
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "a.py").write_text("from pkg.b import g\n")
    (root / "b.py").write_text("def g():\n    from pkg import sub\n")
    (root / "sub" / "__init__.py").write_text("from pkg.sub.c import h\n")
    (root / "sub" / "c.py").write_text("from pkg.sub.d import k\n\n\ndef h():\n"
                                       "    from pkg.a import x\n")
    (root / "sub" / "d.py").write_text("k = 1\n")
    graph = import_graph(package_modules(root))
    assert graph["pkg.sub.c"] == {"pkg.sub.d", "pkg.a"}  # no edge to its own package
    assert find_cycle(graph) == ["pkg.a", "pkg.b", "pkg.sub", "pkg.sub.c", "pkg.a"]
    (root / "sub" / "c.py").write_text("def h():\n    return 1\n")
    assert find_cycle(import_graph(package_modules(root))) is None


def test_no_module_of_pco_is_over_450_lines():
    sizes = {name: len(path.read_text().splitlines()) for name, path in package_modules().items()}
    too_long = {name: n for name, n in sizes.items() if n > MAX_LINES}
    assert not too_long, f"over {MAX_LINES} lines (make a folder with a face): {too_long}"
    assert len(sizes) > 50 and max(sizes.values()) > 300  # every module was measured


def test_no_concept_module_imports_a_command_or_parses_arguments():
    modules = concept_modules()
    assert {"pco.training.train", "pco.training.dataset", "pco.data.synthetic",
            "pco.report"} <= set(modules)
    for name, path in modules.items():
        names = imported_names(name, path)
        commands = sorted(n for n in names if n in ("pco.cli", "pco.__main__")
                          or n.startswith("pco.cli."))
        assert not commands, f"{path}: imports the command module(s) {commands}"
        assert "argparse" not in names, f"{path}: argument parsing belongs in pco/cli/"
    assert not (PACKAGE / "train_cli.py").exists() and not (PACKAGE / "evaluation_cli.py").exists()


@pytest.mark.slow
def test_every_concept_module_imports_first_in_a_fresh_interpreter():
    """Each module imported first, alone: a circle shows as an ImportError of a partial module."""
    names = sorted(concept_modules())
    pending = list(names)
    running: dict[str, subprocess.Popen] = {}
    failed = {}
    while pending or running:
        while pending and len(running) < (os.cpu_count() or 1):
            name = pending.pop()
            running[name] = subprocess.Popen([sys.executable, "-c", f"import {name}"], env=ENV,
                                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                             text=True)
        name = next(iter(running))
        proc = running.pop(name)
        _, err = proc.communicate(timeout=300)
        if proc.returncode:
            failed[name] = err.strip().splitlines()[-1:]
    assert not failed, failed
    assert len(names) > 40


def test_the_code_map_follows_the_layers_and_names_every_module():
    notes = (PACKAGE.parent / "docs" / "development.md").read_text()
    code_map = notes[notes.index("## Code map"):].split("\n## ")[0]
    block = code_map[code_map.index("```"):code_map.rindex("```")]
    heads = [(i, line.split()[0]) for i, line in enumerate(block.splitlines())
             if line.startswith("pco/")]
    units = [head.split("/")[1].removesuffix(".py") for _, head in heads]
    rank = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}
    assert [rank[u] for u in units] == sorted(rank[u] for u in units), f"not in LAYERS: {units}"
    assert sorted(units) == sorted(rank), f"the code map's entries {units}, LAYERS {sorted(rank)}"
    lines = block.splitlines()
    entries = {unit: "\n".join(lines[i:j]) for (i, _), (j, _), unit
               in zip(heads, heads[1:] + [(len(lines), "")], units)}
    missing = sorted(f"pco/{unit}/{p.relative_to(PACKAGE / unit)}"
                     for unit in units if (PACKAGE / unit).is_dir()
                     for p in (PACKAGE / unit).rglob("*.py") if p.stem != "__init__"
                     and not re.search(rf"\b({p.stem}|{p.stem.replace('_', '-')})\b",
                                       entries[unit]))
    assert not missing, f"the code map of docs/development.md lacks {missing}"


# The folders (and top-level modules) of pco in their import order, top to bottom: each imports
# its own modules and those of the layers below it, never a layer above nor another folder of its
# own layer, function-level imports included. docs/development.md's code map follows this order.
LAYERS = (
    # python -m pco
    ("__main__",),
    # the front doors: the commands, the notebooks' setup cell and their exercises' checks
    ("cli", "notebook", "exercises"),
    # the reproduction, its plan and its report
    ("report",),
    # beyond the paper (07-09), choices on held-out drives, the verdicts in words
    ("studies",),
    # the figures
    ("viz",),
    # the paper's experiments: predictions, metrics, KISS-ICP
    ("evaluation",),
    # the trainer and what it is fed
    ("training",),
    # KITTI, the simulator, the scan corruptions
    ("data",),
    # the profile and its sections
    ("config",),
    # import nothing of pco's but themselves and the faces' helper
    ("models", "encodings", "results", "geometry"),
    # what every folder's face is made of: imports nothing of pco's
    ("faces",),
)
# the imports that run upwards, each function-level and for one reason
UPWARD = {
    ("pco.config.profile", "pco.data.corruptions"):
        "loading a profile parses its train.corruption_aug",
    ("pco.studies.curve.plan", "pco.report.plan"):
        "the learning curve's first screen takes the reproduction's limits and rates",
}


def unit_of(name: str) -> str | None:
    """The folder or top-level module a module belongs to: ``pco.training.train`` -> ``training``,
    ``pco.geometry`` -> ``geometry``; None for the package's own face."""
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


def upward_imports(graph: dict[str, set[str]], layers=LAYERS) -> tuple[set, set]:
    """(importer, imported) pairs that import a folder of the same or a higher layer, and the units
    that no layer names."""
    rank = {unit: i for i, layer in enumerate(layers) for unit in layer}
    upward, unplaced = set(), set()
    for name, targets in graph.items():
        here = unit_of(name)
        if here is None:
            continue
        for target in targets:
            there = unit_of(target)
            if there is None or there == here:
                continue
            if here not in rank or there not in rank:
                unplaced |= {u for u in (here, there) if u not in rank}
            elif rank[there] <= rank[here]:
                upward.add((name, target))
    return upward, unplaced


def test_the_folders_import_only_downwards():
    modules = package_modules()
    entries = {p.stem for p in PACKAGE.iterdir()
               if p.suffix == ".py" and p.stem != "__init__" or (p / "__init__.py").is_file()}
    assert entries == {unit for layer in LAYERS for unit in layer}, "LAYERS names every folder"
    graph = import_graph(modules)
    assert "pco.training.costs" in graph["pco.evaluation.experiments"]  # function-level counted
    upward, unplaced = upward_imports(graph)
    assert not unplaced, f"in no layer of LAYERS: {sorted(unplaced)}"
    assert upward <= set(UPWARD), "imports a layer above: " + ", ".join(
        f"{a} -> {b}" for a, b in sorted(upward - set(UPWARD)))
    assert upward == set(UPWARD), f"no longer imported, drop from UPWARD: {set(UPWARD) - upward}"
    for name, target in UPWARD:  # never at the top of the module
        assert target not in imported_names(name, modules[name], top_level_only=True), name


def test_the_layer_check_finds_an_import_upwards(tmp_path):
    """``low`` imports ``high`` inside a function, ``mid`` imports its neighbour ``side``."""
    root = tmp_path / "pkg"
    for folder in ("high", "mid", "side", "low"):
        (root / folder).mkdir(parents=True)
        (root / folder / "__init__.py").write_text("")
    (root / "__init__.py").write_text("")
    (root / "high" / "a.py").write_text("from pkg.low.c import k\nfrom pkg.mid import b\n")
    (root / "mid" / "b.py").write_text("from pkg.low import c\nfrom pkg.side import s\n")
    (root / "side" / "s.py").write_text("s = 1\n")
    (root / "low" / "c.py").write_text("k = 1\n\n\ndef f():\n    from pkg.high.a import x\n")
    layers = (("high",), ("mid", "side"), ("low",))
    graph = import_graph(package_modules(root))
    assert upward_imports(graph, layers) == ({("pkg.low.c", "pkg.high.a"),
                                              ("pkg.mid.b", "pkg.side"),
                                              ("pkg.mid.b", "pkg.side.s")}, set())
    assert upward_imports(graph, layers[:2])[1] == {"low"}
    (root / "low" / "c.py").write_text("k = 1\n")
    (root / "mid" / "b.py").write_text("from pkg.low import c\n")
    assert upward_imports(import_graph(package_modules(root)), layers) == (set(), set())
