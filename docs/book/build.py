"""Build the course as a static HTML site (`make book`): Jupyter Book over the committed run.

The pages are the executed notebooks and the report of a published reproduction
(``docs/results/quick/``: ``notebooks/*.ipynb`` with their outputs, ``REPORT.md``, its
``figures/`` and ``tables/``), laid out by ``docs/book/_toc.yml``. Nothing is executed and
nothing is downloaded: MathJax comes from the ``jupyter-server-mathjax`` package.

    python docs/book/build.py [--results docs/results/quick] [--out build/book]

Sources are copied into ``OUT/src`` only when they changed, so a rebuild is incremental;
the site is ``OUT/_build/html`` (printed at the end).
"""

from __future__ import annotations

import argparse
import filecmp
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import yaml

BOOK = Path(__file__).resolve().parent
ROOT = BOOK.parent.parent
CONFIG_FILES = ("_config.yml", "_toc.yml", "intro.md")


class BookError(RuntimeError):
    """A missing or unexecuted source of the site, named with what to run."""


def toc_files(toc: Path) -> list[str]:
    """The document names of a jb-book table of contents (root, chapters, sections)."""
    spec = yaml.safe_load(toc.read_text())

    def walk(entries):
        for e in entries or []:
            if "file" in e:
                yield e["file"]
            yield from walk(e.get("sections"))
            for part in e.get("parts", []):
                yield from walk(part.get("chapters"))

    return [spec["root"], *walk(spec.get("chapters")), *walk(
        [c for p in spec.get("parts", []) for c in p.get("chapters", [])])]


def sources(results: Path) -> dict[str, Path]:
    """Site-relative name -> source file, after checking the run left what the toc needs."""
    if not (results / "notebooks").is_dir():
        raise BookError(f"{results / 'notebooks'} not found: the site is built from a published "
                        "run (`make reproduce PUBLISH=docs/results/quick` writes one)")
    files = {name: BOOK / name for name in CONFIG_FILES}
    if (results / "REPORT.md").exists():
        files["REPORT.md"] = results / "REPORT.md"
    for folder in ("figures", "tables"):
        for f in sorted(p for p in (results / folder).rglob("*") if p.is_file()):
            files[f"{folder}/{f.relative_to(results / folder).as_posix()}"] = f
    for nb in sorted((results / "notebooks").glob("*.ipynb")):
        files[nb.name] = nb
    for name in toc_files(BOOK / "_toc.yml"):
        found = [k for k in files if Path(k).with_suffix("").as_posix() == name]
        if not found:
            raise BookError(f"{BOOK / '_toc.yml'} lists '{name}', which is neither in {BOOK} nor "
                            f"in {results} (`make reproduce PUBLISH=docs/results/quick` publishes "
                            "a run's notebooks and report)")
        src = files[found[0]]
        if src.suffix == ".ipynb":
            nb = nbformat.read(src, as_version=4)
            if not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"):
                raise BookError(f"{src} has no outputs: the site shows executed notebooks "
                                "(`make reproduce PUBLISH=...` writes them)")
    return files


def sync(files: dict[str, Path], dest: Path) -> int:
    """Copy changed files into ``dest`` (mtimes kept: Sphinx rebuilds only what changed)."""
    copied = 0
    for name, src in files.items():
        target = dest / name
        if target.exists() and filecmp.cmp(src, target, shallow=False):
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)
        copied += 1
    for old in [p for p in dest.rglob("*") if p.is_file()]:
        rel = old.relative_to(dest).as_posix()
        if rel not in files and not rel.startswith(("_static/", "_build/")):
            old.unlink()
    return copied


def mathjax(dest: Path) -> None:
    """MathJax 2.7 from the jupyter-server-mathjax package into ``dest`` (once)."""
    import jupyter_server_mathjax

    static = Path(jupyter_server_mathjax.__file__).parent / "static"
    if not (static / "MathJax.js").exists():
        raise BookError(f"{static / 'MathJax.js'} missing: reinstall jupyter-server-mathjax")
    if not (dest / "MathJax.js").exists():
        shutil.copytree(static, dest, dirs_exist_ok=True)


def build(results: Path, out: Path) -> Path:
    src = out / "src"
    copied = sync(sources(results), src)
    print(f"book: {copied} changed source files from {results} and {BOOK}", flush=True)
    cmd = [str(Path(sys.executable).with_name("jupyter-book")), "build", str(src),
           "--path-output", str(out), "--builder", "html"]
    subprocess.run(cmd, check=True)
    html = out / "_build" / "html"
    if not (html / "index.html").exists():
        raise BookError(f"jupyter-book finished without {html / 'index.html'}")
    # after the build: Jupyter Book would link every .js of a source _static/ into each page
    mathjax(html / "_static" / "mathjax")
    return html


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=ROOT / "docs" / "results" / "quick",
                   help="a published run: notebooks/, REPORT.md, figures/, tables/")
    p.add_argument("--out", type=Path, default=ROOT / "build" / "book")
    a = p.parse_args(argv)
    try:
        html = build(a.results.resolve(), a.out.resolve())
    except BookError as e:
        print(f"book: {e}", file=sys.stderr)
        return 2
    except subprocess.CalledProcessError as e:
        print(f"book: jupyter-book failed (exit {e.returncode})", file=sys.stderr)
        return 1
    print(f"book: the site is {html}/index.html")
    return 0


if __name__ == "__main__":
    sys.exit(main())
