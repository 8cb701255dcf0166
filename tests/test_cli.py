"""The commands: one front door (``pco.cli``), lazy imports, and concept modules that never
import a command."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from pco.cli import COMMANDS, main

PACKAGE = Path(__file__).resolve().parents[1] / "pco"
ENV = {**os.environ, "PYTHONPATH": str(PACKAGE.parent)}


def run(*args):
    return subprocess.run([sys.executable, "-m", "pco", *args], capture_output=True, text=True,
                          env=ENV, check=False)


def test_help_lists_every_command():
    out = run("--help")
    assert out.returncode == 0
    for name in ("simulate", "convert", "train", "evaluate", "reproduce"):
        assert name in out.stdout


def test_unknown_command_is_refused():
    out = run("fly")
    assert out.returncode == 2 and "unknown command 'fly'" in out.stderr


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_command_has_its_module_and_its_options(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([name, "--help"])
    assert exit_.value.code == 0
    assert f"usage: python -m pco {name}" in capsys.readouterr().out


def test_the_pco_script_is_the_same_front_door():
    pyproject = (PACKAGE.parent / "pyproject.toml").read_text()
    script = re.search(r'^\[project\.scripts\]\n(?:.*\n)*?pco = "([^"]+)"', pyproject, re.MULTILINE)
    assert script and script.group(1) == "pco.cli:main"
    # what `python -m pco` runs is that very function
    assert "from pco.cli import main" in (PACKAGE / "__main__.py").read_text()


def test_simulate_runs_without_torch(tmp_path):
    code = ("import sys; from pco.cli import main; "
            f"rc = main(['simulate', '--profile', 'tiny', '--root', {str(tmp_path)!r}, "
            "'--sequences', '04', '--frames', '3', '--quiet', '--workers', '1']); "
            "print('torch imported' if 'torch' in sys.modules else 'no torch'); sys.exit(rc)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("no torch")
    row = next(line.split() for line in out.stdout.splitlines() if line.split()[:1] == ["04"])
    assert int(row[1]) == 3 and len(list((tmp_path / "sequences/04/velodyne").glob("*.bin"))) == 3


def test_a_bad_option_value_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["simulate", "--profile", "tiny", "--root", str(tmp_path),
                 "--sequences", "4-2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pco simulate: ") and "4-2" in err and "Traceback" not in err


def concept_modules() -> dict[str, Path]:
    """Every module of pco outside the commands (pco.cli and pco.__main__)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        parts = parts[:-1] if parts[-1] == "__init__" else parts
        if parts[:2] != ("pco", "cli") and parts != ("pco", "__main__"):
            out[".".join(parts)] = path
    return out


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


def test_imported_names_resolves_relative_imports(tmp_path):
    path = tmp_path / "x.py"
    path.write_text("from .cli import main\nfrom .. import cli\nimport pco.cli.train\n")
    assert {"pco.data.cli", "pco.cli", "pco.cli.train"} <= imported_names("pco.data.x", path)


def test_no_concept_module_imports_a_command_or_parses_arguments():
    modules = concept_modules()
    assert {"pco.train", "pco.dataset", "pco.data.synthetic", "pco.report"} <= set(modules)
    for name, path in modules.items():
        names = imported_names(name, path)
        commands = sorted(n for n in names if n in ("pco.cli", "pco.__main__")
                          or n.startswith("pco.cli."))
        assert not commands, f"{path}: imports the command module(s) {commands}"
        assert "argparse" not in names, f"{path}: argument parsing belongs in pco/cli/"
    assert not (PACKAGE / "train_cli.py").exists() and not (PACKAGE / "evaluation_cli.py").exists()


def test_no_import_circle_at_module_level():
    modules = concept_modules()
    graph = {m: {n for n in imported_names(m, p, top_level_only=True) if n in modules and n != m}
             for m, p in modules.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m, path):
        state[m] = 1
        for n in sorted(graph[m]):
            assert state.get(n) != 1, "import circle: " + " -> ".join(path[path.index(n):] + [n])
            if n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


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
