"""Build the course as a static HTML site (`make book`): Jupyter Book over the committed run.

The pages are the executed notebooks and the report of a published reproduction
(``docs/results/quick/``: ``notebooks/*.ipynb`` with their outputs, ``REPORT.md``, its
``figures/`` and ``tables/``) and the detail pages ``docs/*.md``, laid out by
``docs/book/_toc.yml``. A link of a page or of a notebook (written from ``notebooks/``, as
``[notation](../docs/notation.md)``) points at the site's copy of its target. Nothing is
executed and nothing is downloaded: MathJax comes from the
``jupyter-server-mathjax`` package. Sphinx's warnings are errors, so a link the site cannot
resolve stops the build.

    python docs/book/build.py [--results docs/results/quick] [--out build/book]

Sources are copied into ``OUT/src`` only when they changed, so a rebuild is incremental;
the site is ``OUT/_build/html`` (printed at the end).
"""

from __future__ import annotations

import argparse
import filecmp
import posixpath
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import yaml

BOOK = Path(__file__).resolve().parent
ROOT = BOOK.parent.parent
DOCS = ROOT / "docs"
CONFIG_FILES = ("_config.yml", "_toc.yml", "intro.md")
#: a Markdown link or image: [text](target), ![alt](target); the text may hold [brackets]
LINK = re.compile(r"(?P<image>!?)\[(?P<text>(?:[^\[\]]|\[[^\]]*\])*)\]\((?P<target>[^)\s]+)\)")
#: fenced code blocks, and with code spans all code, where a link is only text
FENCED = re.compile(r"^```.*?^```[^\n]*$", re.MULTILINE | re.DOTALL)
CODE = re.compile(rf"{FENCED.pattern}|`[^`\n]+`", re.MULTILINE | re.DOTALL)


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


def links(text: str) -> list[re.Match]:
    """The Markdown links and images of ``text``, leaving out those inside code."""
    code = [m.span() for m in CODE.finditer(text)]
    return [m for m in LINK.finditer(text) if not any(a <= m.start() < b for a, b in code)]


def is_relative(target: str) -> bool:
    """A link to a file of the repository (not a web address, a mail or the page itself)."""
    return not (re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"))


def site_text(text: str, base: Path, name: str, site: dict[Path, str],
              where: str = "") -> tuple[str, dict[str, Path]]:
    """A Markdown text whose relative links start at the repository folder ``base``, as the
    site's page ``name`` shows it, and the repository's images it needs beside it.

    ``site`` maps a repository file to its name in the site. A link to one of them (the report,
    a notebook, a figure, another page) points at the site's copy; an image anywhere else in
    the repository is copied into the site at its repository path; a link to any other file
    shows that path, since the site holds no source."""
    images: dict[str, Path] = {}

    def one(m: re.Match) -> str:
        if not is_relative(m["target"]):
            return m[0]
        path, _, anchor = m["target"].partition("#")
        src = (base / path).resolve()
        if not src.is_relative_to(ROOT):
            raise BookError(f"{where or name}: the link {m['target']} leads out of the repository")
        rel = src.relative_to(ROOT).as_posix()
        if src in site:
            new = site[src]
        elif m["image"] and src.is_file():
            new = rel
            images[new] = src
        else:
            return m["text"] if rel in m["text"] else f"{m['text']} (`{rel}`)"
        href = posixpath.relpath(new, posixpath.dirname(name) or ".")
        return f"{m['image']}[{m['text']}]({href}{f'#{anchor}' if anchor else ''})"

    out, end = [], 0
    for m in links(text):
        out += [text[end:m.start()], one(m)]
        end = m.end()
    return "".join(out) + text[end:], images


def site_page(page: Path, name: str, site: dict[Path, str]) -> tuple[str, dict[str, Path]]:
    """A docs page as the site shows it, and the images it needs beside it (``site_text``)."""
    return site_text(page.read_text(), page.parent, name, site, where=str(page))


def site_notebook(nb_file: Path, name: str, site: dict[Path, str],
                  base: Path = ROOT / "notebooks") -> tuple[str | None, dict[str, Path]]:
    """An executed notebook as the site shows it: the links of its Markdown cells and of its
    Markdown outputs rewritten as ``site_text`` does, read from ``base`` (the folder of the
    course's notebooks, where a link such as ``../docs/notation.md`` was written), since the
    published copy lies elsewhere. None for the text when no link changed (the copy is the
    file itself), and the images it needs."""
    nb = nbformat.read(nb_file, as_version=4)
    images: dict[str, Path] = {}
    changed = False

    def rewrite(text: str) -> str:
        nonlocal changed
        new, found = site_text(text, base, name, site, where=str(nb_file))
        images.update(found)
        changed |= new != text
        return new

    for cell in nb.cells:
        if cell.cell_type == "markdown":
            cell.source = rewrite(cell.source)
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if isinstance(data.get("text/markdown"), str):
                data["text/markdown"] = rewrite(data["text/markdown"])
    text = nbformat.writes(nb)
    return (text if text.endswith("\n") else text + "\n") if changed else None, images


def sources(results: Path) -> dict[str, Path | str]:
    """Site-relative name -> source file (or, for a docs page, its text as the site shows it),
    after checking the run left what the toc needs and the toc lists every docs page."""
    if not (results / "notebooks").is_dir():
        raise BookError(f"{results / 'notebooks'} not found: the site is built from a published "
                        "run (`make reproduce PUBLISH=docs/results/quick` writes one)")
    files: dict[str, Path | str] = {name: BOOK / name for name in CONFIG_FILES}
    if (results / "REPORT.md").exists():
        files["REPORT.md"] = results / "REPORT.md"
    for folder in ("figures", "tables"):
        for f in sorted(p for p in (results / folder).rglob("*") if p.is_file()):
            files[f"{folder}/{f.relative_to(results / folder).as_posix()}"] = f
    notebooks = {nb.name: nb for nb in sorted((results / "notebooks").glob("*.ipynb"))}
    files.update(notebooks)
    pages = {f"docs/{p.name}": p for p in sorted(DOCS.glob("*.md"))}
    site = {src.resolve(): name for name, src in {**files, **pages}.items()}
    # a link to a course notebook (notebooks/NN-*.ipynb) opens its executed copy
    site.update({(ROOT / "notebooks" / name).resolve(): name for name in notebooks})
    for name, page in pages.items():
        files[name], images = site_page(page, name, site)
        files.update(images)
    for name, nb in notebooks.items():
        text, images = site_notebook(nb, name, site)
        if text is not None:
            files[name] = text
        files.update(images)
    toc = toc_files(BOOK / "_toc.yml")
    missing = [name for name in pages if name.removesuffix(".md") not in toc]
    if missing:
        raise BookError(f"{BOOK / '_toc.yml'} leaves out {', '.join(missing)}: every page of "
                        f"{DOCS} belongs in the site's navigation")
    for name in toc:
        found = [k for k in files if Path(k).with_suffix("").as_posix() == name]
        if not found:
            raise BookError(f"{BOOK / '_toc.yml'} lists '{name}', which is neither in {BOOK} nor "
                            f"in {results} (`make reproduce PUBLISH=docs/results/quick` publishes "
                            "a run's notebooks and report)")
        if found[0].endswith(".ipynb"):
            nb = nbformat.read(notebooks[found[0]], as_version=4)
            if not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"):
                raise BookError(f"{notebooks[found[0]]} has no outputs: the site shows executed "
                                "notebooks (`make reproduce PUBLISH=...` writes them)")
    return files


def sync(files: dict[str, Path | str], dest: Path) -> int:
    """Copy changed files (or write changed texts) into ``dest`` (mtimes kept: Sphinx rebuilds
    only what changed)."""
    copied = 0
    for name, src in files.items():
        target = dest / name
        text = isinstance(src, str)
        if target.exists() and (target.read_text() == src if text
                                else filecmp.cmp(src, target, shallow=False)):
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        if text:
            target.write_text(src)
        else:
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
    # every page's navigation comes from the toc and the config: when either changed, Sphinx
    # would keep the old one on the pages it does not rebuild
    full = any(not (src / n).exists() or not filecmp.cmp(BOOK / n, src / n, shallow=False)
               for n in ("_config.yml", "_toc.yml"))
    copied = sync(sources(results), src)
    print(f"book: {copied} changed source files from {results} and {BOOK}"
          f"{'; the toc or the config changed: every page rebuilt' if full else ''}", flush=True)
    cmd = [str(Path(sys.executable).with_name("jupyter-book")), "build", str(src),
           "--path-output", str(out), "--builder", "html", "-W", "--keep-going",
           *(["--all"] if full else [])]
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
