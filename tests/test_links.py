"""Every relative link and image of README.md and docs/*.md names a file of the repository, and
every ``#anchor`` names a heading of the Markdown page it points to, by the slug that GitHub and
the site (MyST's ``myst_heading_anchors``) both give a heading. Links are found as the site's
builder finds them (``docs/book/build.py``), so what is checked here is what the site rewrites."""

from __future__ import annotations

import importlib.util
import json
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
HEADING = re.compile(r"^(#{1,6})[ \t]+(.+?)[ \t]*#*[ \t]*$", re.MULTILINE)
#: links and images written as HTML inside the Markdown
HTML_LINK = re.compile(r"<(?:a|img)\s[^>]*?(?:href|src)=\"([^\"]+)\"")


def _book():
    spec = importlib.util.spec_from_file_location("book_build", ROOT / "docs" / "book" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


book = _book()


def slug(title: str) -> str:
    """A heading's anchor: its text without inline markup, lower case, spaces to hyphens,
    anything but word characters and hyphens dropped."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", title).replace("`", "").replace("*", "")
    return re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a Markdown page's headings (not of '#' lines inside code blocks); a
    repeated heading gets -1, -2, ..."""
    text = book.FENCED.sub("", page.read_text())
    seen: set[str] = set()
    for m in HEADING.finditer(text):
        base, n = slug(m[2]), 0
        name = base
        while name in seen:
            n += 1
            name = f"{base}-{n}"
        seen.add(name)
    return seen


def targets(text: str) -> list[str]:
    """Every link and image target of a Markdown text, outside code."""
    code = book.CODE.sub(lambda m: " " * len(m[0]), text)
    return [m["target"] for m in book.links(text)] + HTML_LINK.findall(code)


def broken(page: Path, root: Path = ROOT, text: str | None = None) -> list[str]:
    """'PAGE: TARGET: why' for each relative link of ``page`` (or of ``text``, written in
    ``page``: a notebook's Markdown) that does not resolve to a file of ``root``."""
    out = []
    for target in targets(page.read_text() if text is None else text):
        if not (target.startswith("#") or book.is_relative(target)):
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            out.append(f"{page.name}: {target}: no file {file}")
        elif not file.is_relative_to(root):
            out.append(f"{page.name}: {target}: outside the repository")
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            out.append(f"{page.name}: {target}: {file.name} has no heading '#{anchor}'")
    return out


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(ROOT).as_posix() for p in PAGES])
def test_every_relative_link_and_anchor_resolves(page):
    assert not broken(page)


NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def notebook_markdown(nb: dict) -> list[str]:
    """A notebook's Markdown: its Markdown cells and the Markdown its cells output."""
    texts = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown"]
    for c in nb["cells"]:
        for out in c.get("outputs", []):
            md = out.get("data", {}).get("text/markdown")
            texts += ["".join(md)] if md else []
    return texts


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_notebook_link_resolves(nb):
    """A notebook's links start at notebooks/ (as JupyterLab opens them): the notation page is
    ``[notation](../docs/notation.md)``."""
    texts = notebook_markdown(json.loads(nb.read_text()))
    assert not [b for text in texts for b in broken(nb, text=text)]
    # every notebook opens with a pointer to the course's one notation table
    first = json.loads(nb.read_text())["cells"][0]
    assert "](../docs/notation.md" in "".join(first["source"]), f"{nb.name}: no notation link"


def test_the_readme_links_every_docs_page():
    readme = (ROOT / "README.md").read_text()
    linked = {(ROOT / t.partition("#")[0]).resolve() for t in targets(readme)
              if book.is_relative(t)}
    assert len(PAGES) > 5
    assert [p.name for p in PAGES[1:] if p.resolve() not in linked] == []


def test_the_check_catches_a_missing_file_and_a_missing_heading(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "figure.png").write_bytes(b"png")
    other = tmp_path / "docs" / "other.md"
    other.write_text("# Other\n\n## Which `t_rel`?\n\n```bash\n# not a heading\n```\n\n"
                     "## Which `t_rel`?\n")
    page = tmp_path / "docs" / "page.md"
    page.write_text("# Page\n\n"
                    "[ok](other.md#which-t_rel) [again](other.md#which-t_rel-1)"
                    " ![img](../figure.png)"
                    " [self](#page) [web](https://example.org/x.md) `[code](nowhere.md)`\n"
                    "[gone](gone.md) [in code](other.md#not-a-heading) [bad self](#nope)"
                    " [out](../..) <img src=\"../lost.png\">\n")
    assert anchors(other) == {"other", "which-t_rel", "which-t_rel-1"}
    assert broken(page, tmp_path) == [
        f"page.md: gone.md: no file {tmp_path / 'docs' / 'gone.md'}",
        "page.md: other.md#not-a-heading: other.md has no heading '#not-a-heading'",
        "page.md: #nope: page.md has no heading '#nope'",
        "page.md: ../..: outside the repository",
        f"page.md: ../lost.png: no file {tmp_path / 'lost.png'}"]


def test_the_site_lists_every_docs_page_and_links_to_its_own_copies():
    """The pages of docs/ as ``make book`` copies them: in the navigation, each relative link
    to a page or file of the site, images copied beside them, other files named by path."""
    files = book.sources(ROOT / "docs" / "results" / "quick")
    toc = book.toc_files(book.BOOK / "_toc.yml")
    assert [p.name for p in PAGES[1:] if f"docs/{p.stem}" not in toc] == []
    for name in (f"docs/{p.name}" for p in PAGES[1:]):
        for m in book.links(files[name]):
            if book.is_relative(m["target"]):
                site_path = Path(name).parent / m["target"].partition("#")[0]
                assert os.path.normpath(site_path) in files, (name, m["target"])
    # the executed notebooks as the site shows them: every relative link to a page of the site
    for name in (n for n in files if n.endswith(".ipynb")):
        src = files[name]
        nb = json.loads(src if isinstance(src, str) else src.read_text())
        for text in notebook_markdown(nb):
            for m in book.links(text):
                if book.is_relative(m["target"]):
                    assert os.path.normpath(m["target"].partition("#")[0]) in files, \
                        (name, m["target"])
    recipe = files["docs/recipe.md"]
    assert "](../REPORT.md)" in recipe and "](results/quick/REPORT.md)" not in recipe
    assert "(`docs/results/quick-choices/README.md`)" in recipe  # no copy in the site
    assert "`benchmarks/bench_translation.py`" in recipe and "](../benchmarks/" not in recipe
    curve = ROOT / "docs" / "results" / "curve" / "curve.png"
    assert files["docs/results/curve/curve.png"] == curve  # an image: copied into the site


def test_the_site_rewrites_a_notebooks_links_to_its_own_copies(tmp_path):
    """A notebook links the notation page, another notebook, a figure and a source file as
    notebooks/ sees them; the site's copy, at the site's top, links the site's copies, shows
    the source's path and carries the figure."""
    import nbformat
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

    figure = ROOT / "docs" / "results" / "quick" / "figures" / "trajectory_10.png"
    rel = figure.relative_to(ROOT).as_posix()
    nb = new_notebook(cells=[
        new_markdown_cell("The symbols: [notation](../docs/notation.md#frames-and-poses); "
                          "Table I in [05](05-evaluation.ipynb); code: "
                          f"[geometry](../pco/geometry.py); ![drive 10](../{rel}); "
                          "`[code](../nowhere.md)`"),
        new_code_cell("Markdown(...)", outputs=[new_output(
            "display_data", data={"text/markdown": "see [notation](../docs/notation.md)",
                                  "text/plain": "<Markdown>"})])])
    path = tmp_path / "01-x.ipynb"
    nbformat.write(nb, path)
    site = {(ROOT / "docs" / "notation.md").resolve(): "docs/notation.md",
            (ROOT / "notebooks" / "05-evaluation.ipynb").resolve(): "05-evaluation.ipynb"}
    text, images = book.site_notebook(path, "01-x.ipynb", site)
    assert text is not None, "the site's copy must be rewritten"
    out = nbformat.reads(text, as_version=4)
    assert out.cells[0].source == (
        "The symbols: [notation](docs/notation.md#frames-and-poses); Table I in "
        "[05](05-evaluation.ipynb); code: geometry (`pco/geometry.py`); "
        f"![drive 10]({rel}); `[code](../nowhere.md)`")
    assert out.cells[1].outputs[0]["data"]["text/markdown"] == "see [notation](docs/notation.md)"
    assert images == {rel: figure}
    # a notebook with no relative link is the published file itself
    plain = tmp_path / "02-y.ipynb"
    nbformat.write(new_notebook(cells=[new_markdown_cell("[web](https://example.org)")]), plain)
    assert book.site_notebook(plain, "02-y.ipynb", site) == (None, {})
    # and the notation page is the course's first chapter, the recap its last
    course = yaml_parts()[0]
    assert course["caption"] == "The course"
    assert [c["file"] for c in course["chapters"]][::len(course["chapters"]) - 1] == \
        ["docs/notation", "docs/recap"]


def yaml_parts() -> list[dict]:
    import yaml

    return yaml.safe_load((book.BOOK / "_toc.yml").read_text())["parts"]
