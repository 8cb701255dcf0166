"""The course in a real browser: headless Chromium (Debian's) driven by Playwright.

1. JupyterLab: notebook 02 runs top to bottom on the tiny profile, and moving the encoding
   explorer's frame slider redraws its image and rewrites its coverage numbers.
2. The static site of ``make book``: every page of the table of contents loads with its
   images and rendered equations, with every request outside localhost blocked.

Both skip, with one message, where no ``chromium`` is on the PATH (``.ci/run`` installs it).
"""

from __future__ import annotations

import base64
import functools
import http.server
import importlib.util
import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium")
if CHROMIUM is None:  # one line in the run's summary (-ra), for the whole module
    pytest.skip("chromium not found: apt-get install -y chromium to run the browser tests",
                allow_module_level=True)
pytestmark = pytest.mark.slow
RUN_ALL_TIMEOUT_S = 240  # notebook 02 on the tiny profile: about 10 s on 2 cores
HEADLESS_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--no-first-run", "--disable-background-networking"]
# JupyterLab without news or update checks, every cell in the DOM (no windowing), no autosave
LAB_SETTINGS = {
    "@jupyterlab/apputils-extension/notification": {"fetchNews": "false",
                                                    "checkForUpdates": False},
    "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none",
                                               "autoStartDefaultKernel": True},
    "@jupyterlab/docmanager-extension/plugin": {"autosave": False},
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=HEADLESS_ARGS)
        yield b
        b.close()


def local_only(context, origin: str) -> list[str]:
    """Abort every request that does not go to ``origin``; return the list they are added to."""
    blocked: list[str] = []

    def route(r):
        if r.request.url.startswith(origin):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    context.route("**/*", route)
    return blocked


# --- JupyterLab ----------------------------------------------------------------------------


@pytest.fixture
def lab(tmp_path, tiny_root):
    """A JupyterLab server on a free port over a copy of notebooks/ -> (base url, token)."""
    work = tmp_path / "notebooks"
    shutil.copytree(ROOT / "notebooks", work)
    settings = tmp_path / "lab-settings"
    for name, value in LAB_SETTINGS.items():
        f = settings / f"{name}.jupyterlab-settings"
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(json.dumps(value))
    port, token = free_port(), secrets.token_hex(16)
    env = {**os.environ, "PCO_PROFILE": "tiny", "PCO_STATIC_PLOTS": "1",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
           "JUPYTERLAB_SETTINGS_DIR": str(settings),
           "JUPYTERLAB_WORKSPACES_DIR": str(tmp_path / "lab-workspaces"),
           "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime")}
    log = (tmp_path / "lab.log").open("w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1",
         f"--port={port}", "--port-retries=0", f"--ServerApp.token={token}",
         f"--ServerApp.root_dir={work}", "--ServerApp.allow_root=True",
         "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"],
        cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while True:
            if proc.poll() is not None:
                pytest.fail(f"jupyter lab exited with {proc.returncode}:\n"
                            f"{(tmp_path / 'lab.log').read_text()[-3000:]}")
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
                break
            except OSError:
                if time.monotonic() > deadline:
                    pytest.fail(f"jupyter lab did not answer on {base} within 90 s:\n"
                                f"{(tmp_path / 'lab.log').read_text()[-3000:]}")
                time.sleep(0.5)
        yield base, token
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


# The explorer: the output holding the widget box whose slider is labelled "frame"
EXPLORER_STATE = """() => {
  const label = e => e.querySelector('.widget-label').innerText.trim();
  const box = [...document.querySelectorAll('.jp-OutputArea-output')].find(o =>
    [...o.querySelectorAll('.widget-slider')].some(s => label(s) === 'frame'));
  const img = box && box.querySelector('.widget-output img');
  const html = box && box.querySelector('.widget-html-content');
  const frame = box && [...box.querySelectorAll('.widget-slider')].find(s => label(s) === 'frame');
  return {src: img ? img.src : null, numbers: html ? html.innerText : null,
          frame: frame ? frame.querySelector('.widget-readout').innerText : null};
}"""


def notebook_finished(page) -> dict:
    return page.evaluate("""() => {
      const prompts = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]
        .map(p => p.innerText.trim());
      const errors = [...document.querySelectorAll(
        '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]')]
        .map(e => e.innerText).filter(t => /Traceback \\(most recent call last\\)/.test(t));
      const status = document.querySelector('.jp-Notebook-ExecutionIndicator');
      return {prompts, errors, status: status && status.getAttribute('data-status')};
    }""")


def test_lab_runs_notebook_02_and_the_explorer_slider_redraws(browser, lab, tmp_path):
    base, token = lab
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    local_only(context, base)  # the lab needs nothing from outside
    page = context.new_page()
    page.set_default_timeout(60_000)
    page.goto(f"{base}/lab/tree/02-encodings.ipynb?token={token}")
    page.wait_for_selector(".jp-Notebook .jp-CodeCell", timeout=120_000)
    # the notebook's kernel started (autoStartDefaultKernel) and connected: the status bar says
    page.wait_for_function("() => /ipykernel\\) \\| Idle/.test(("
                           "document.querySelector('#jp-main-statusbar') || {}).innerText)",
                           timeout=120_000)

    page.get_by_role("menuitem", name="Run", exact=True).click()
    page.get_by_role("menuitem", name="Run All Cells", exact=True).click()
    started = time.monotonic()
    while True:  # every code cell numbered, or an error (Run All stops there)
        state = notebook_finished(page)
        done = state["prompts"] and all(p not in ("[ ]:", "[*]:") for p in state["prompts"])
        if state["errors"] or (done and state["status"] == "idle"):
            break
        if time.monotonic() - started > RUN_ALL_TIMEOUT_S:
            page.screenshot(path=str(tmp_path / "lab-timeout.png"))
            outputs = page.evaluate("() => [...document.querySelectorAll('.jp-CodeCell')]"
                                    ".map(c => c.querySelector('.jp-OutputArea').innerText)"
                                    ".filter(t => t.trim())")
            tails = "\n".join(o[-800:] for o in outputs)
            pytest.fail(f"notebook 02 did not finish within {RUN_ALL_TIMEOUT_S} s; prompts "
                        f"{state['prompts']}; outputs so far:\n{tails}")
        time.sleep(1)
    assert not state["errors"], "notebook 02 failed in JupyterLab:\n" + "\n".join(state["errors"])

    frame = page.locator(".widget-slider").filter(
        has=page.locator(".widget-label", has_text=re.compile(r"^\s*frame\s*$")))
    frame.wait_for(timeout=30_000)
    frame.scroll_into_view_if_needed()
    page.wait_for_function(f"() => ({EXPLORER_STATE})().src !== null")
    before = page.evaluate(EXPLORER_STATE)
    assert before["numbers"] and "pixels filled" in before["numbers"], before

    handle = frame.locator(".noUi-handle")
    handle.focus()
    handle.press("ArrowRight")
    try:
        page.wait_for_function(
            """([src, numbers]) => {
              const s = (%s)();
              return s.src !== null && s.src !== src && s.numbers !== numbers;
            }""" % EXPLORER_STATE, arg=[before["src"], before["numbers"]], timeout=60_000)
    except Exception:
        page.screenshot(path=str(tmp_path / "lab-slider.png"))
        after = page.evaluate(EXPLORER_STATE)
        pytest.fail(f"moving the frame slider {before['frame']} -> {after['frame']} did not "
                    f"redraw the explorer: numbers {before['numbers']!r} -> {after['numbers']!r}, "
                    f"image changed: {after['src'] != before['src']}")
    after = page.evaluate(EXPLORER_STATE)
    page.screenshot(path=str(tmp_path / "lab-explorer.png"))  # kept in pytest's tmp dir
    assert int(after["frame"]) == int(before["frame"]) + 1
    png = base64.b64decode(after["src"].split(",", 1)[1])
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 1000
    context.close()


# --- the static site -----------------------------------------------------------------------


def load_book_module():
    spec = importlib.util.spec_from_file_location("book_build", ROOT / "docs" / "book" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def site():
    """``make book``'s site (built, or brought up to date incrementally) served on a free port."""
    book = load_book_module()
    html = book.build(ROOT / "docs" / "results" / "quick", ROOT / "build" / "book")
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", free_port()), functools.partial(QuietHandler, directory=str(html)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}", book
    server.shutdown()
    server.server_close()


# images loaded, MathJax (2.7, HTML-CSS output) done; each wait gives up after 30 s in the page
PAGE_STATE = """async () => {
  const within = (p, ms) => Promise.race([p, new Promise(r => setTimeout(() => r('timeout'), ms))]);
  const imgs = [...document.images];
  const loaded = await within(Promise.all(imgs.map(i => i.complete ? null : new Promise(r => {
    i.onload = i.onerror = r; }))), 30000);
  const sphinxMath = document.querySelectorAll('main .math.notranslate').length;
  let typeset = sphinxMath ? 'no MathJax' : 'no math';
  if (sphinxMath && window.MathJax && MathJax.Hub) {
    typeset = await within(new Promise(r => MathJax.Hub.Queue(() => r('done'))), 30000);
  }
  const text = [...document.querySelectorAll('main p, main li, main td, main .math.notranslate')]
    .map(e => e.innerText).join('\\n');
  return {
    h1: (document.querySelector('main h1') || {innerText: ''}).innerText,
    loaded: loaded === 'timeout' ? 'timeout' : 'done',
    broken: imgs.filter(i => i.naturalWidth === 0).map(i => i.src.slice(0, 120)),
    images: imgs.length,
    math: sphinxMath, typeset,
    tex: document.querySelectorAll('script[type^="math/tex"]').length,
    rendered: document.querySelectorAll('span.MathJax[id$="-Frame"]').length,
    errors: document.querySelectorAll('.merror, .MathJax_Error').length,
    raw: ['$$', '\\\\(', '\\\\[', '\\\\begin{'].filter(s => text.includes(s)),
    hidden: [...document.querySelectorAll('.cell.tag_hide-cell')].map(c => {
      const d = c.querySelector('details');
      return d ? d.open : 'no toggle';
    }),
  };
}"""

# the output of the cell that makes notebook 02's encoding explorer, and the hidden discussions
EXPLORER_PAGE = """() => {
  const cell = [...document.querySelectorAll('.cell')].find(c =>
    (c.querySelector('.cell_input') || {innerText: ''}).innerText.includes('encoding_explorer('));
  const out = cell && cell.querySelector('.cell_output');
  const imgs = out ? [...out.querySelectorAll('img')] : [];
  return {cell: !!cell, text: out ? out.innerText : '',
          images: imgs.map(i => [i.naturalWidth, i.naturalHeight]),
          page: document.querySelector('main').innerText};
}"""


def test_built_site_every_page_loads_with_images_and_equations_offline(browser, site):
    import nbformat

    base, book = site
    context = browser.new_context()
    blocked = local_only(context, base)
    page = context.new_page()
    page.set_default_timeout(60_000)
    pages = [f"{name}.html" for name in book.toc_files(book.BOOK / "_toc.yml")]
    seen, math_pages = {}, 0
    for name in pages:
        response = page.goto(f"{base}/{name}", wait_until="load")
        assert response is not None and response.status == 200, f"{name}: HTTP {response.status}"
        s = page.evaluate(PAGE_STATE)
        seen[name] = s
        assert page.title().strip() and s["h1"].strip(), f"{name}: no title or heading"
        assert s["loaded"] == "done", f"{name}: images still loading after 30 s"
        assert not s["broken"], f"{name}: images that did not load: {s['broken']}"
        assert not s["raw"], f"{name}: TeX left unrendered ({s['raw']})"
        if s["math"]:
            math_pages += 1
            assert (s["typeset"] == "done" and s["tex"] == s["math"] == s["rendered"]
                    and not s["errors"]), (
                f"{name}: {s['math']} equations, MathJax {s['typeset']}: {s['tex']} seen, "
                f"{s['rendered']} rendered, {s['errors']} errors")
        # hidden solutions: closed on arrival, open after a click on their toggle
        assert all(h is False for h in s["hidden"]), f"{name}: hide-cell toggles {s['hidden']}"
        for cell in page.locator(".cell.tag_hide-cell").all():
            assert not cell.locator(".cell_input").is_visible(), f"{name}: a solution is shown"
            cell.locator("details > summary").click()
            assert cell.locator(".cell_input").is_visible(), f"{name}: its toggle did not open"
    assert not blocked, f"the site asked for outside resources: {sorted(set(blocked))}"

    # every notebook of the run is a page, with as many hidden cells as it has hide-cell tags
    for nb_file in sorted((ROOT / "docs" / "results" / "quick" / "notebooks").glob("*.ipynb")):
        assert f"{nb_file.stem}.html" in seen, f"{nb_file.name} is not in docs/book/_toc.yml"
        nb = nbformat.read(nb_file, as_version=4)
        tagged = sum("hide-cell" in c.metadata.get("tags", []) for c in nb.cells)
        assert len(seen[f"{nb_file.stem}.html"]["hidden"]) == tagged, nb_file.name
    assert math_pages >= 3, f"equations rendered on {math_pages} pages only"

    assert sum(s["images"] for s in seen.values()) >= 20, {k: v["images"] for k, v in seen.items()}
    context.close()


def test_built_site_shows_the_explorer_picture_without_a_kernel(browser, site):
    base, _ = site
    context = browser.new_context()
    local_only(context, base)
    page = context.new_page()
    page.set_default_timeout(60_000)
    page.goto(f"{base}/02-encodings.html", wait_until="load")
    page.evaluate(PAGE_STATE)  # images loaded
    explorer = page.evaluate(EXPLORER_PAGE)
    assert explorer["cell"], "02-encodings.html: no cell calls viz.encoding_explorer("
    assert "VBox(" not in explorer["text"], (
        "02-encodings.html: the explorer shows the widget's text, not its picture "
        f"({explorer['text'][:80]!r})")
    assert any(w > 2 * h > 100 for w, h in explorer["images"]), (
        f"02-encodings.html: the explorer's output holds no loaded panorama: {explorer['images']}")
    assert "make lab" in explorer["page"], "02-encodings.html: not said where the explorer is live"
    context.close()


# a docs page's tables: header cells and body rows as the reader sees them
TABLES = """() => [...document.querySelectorAll('main table')].map(t => ({
  head: [...t.querySelectorAll('thead th')].map(c => c.innerText.trim()),
  rows: [...t.querySelectorAll('tbody tr')].map(r =>
    [...r.querySelectorAll('td')].map(c => c.innerText.trim())),
}))"""


def test_built_site_renders_a_docs_page_with_its_tables_and_links(browser, site):
    """docs/recipe.md in the site: its evidence tables as tables, the recipe check's marked
    numbers as the committed CSV gives them (the marks unseen), and its links to another docs
    page and to the report opening those pages."""
    from pco.results import quotes

    base, _ = site
    context = browser.new_context()
    blocked = local_only(context, base)
    page = context.new_page()
    page.set_default_timeout(60_000)
    assert page.goto(f"{base}/docs/recipe.html", wait_until="load").status == 200
    tables = page.evaluate(TABLES)
    source = (ROOT / "docs" / "recipe.md").read_text()
    assert len(tables) == source.count("\n|---"), [t["head"] for t in tables]
    assert all(t["rows"] and all(len(r) == len(t["head"]) for r in t["rows"]) for t in tables)
    check = next(t for t in tables if t["head"] == ["model", "t_rel (m)", "mean motion t_rel (m)",
                                                   "spread ratio"])
    csv = "../../recipe-check/recipe-check.csv"
    tables_dir = ROOT / "docs" / "results" / "quick" / "tables"
    assert check["rows"][0] == ["DeepPCO", *(quotes.value(tables_dir, csv, "deeppco", col, fmt)
                                             for col, fmt in (("t_rel (m)", ".4f"),
                                                              ("mean motion t_rel (m)", ".4f"),
                                                              ("spread ratio", ".3f")))]
    text = page.inner_text("main")
    assert "<!--" not in text and "number ../" not in text

    # a link to another docs page renders as a link and opens it
    title = (ROOT / "docs" / "learning-curve.md").read_text().splitlines()[0].lstrip("# ")
    link = page.locator("main a.reference.internal[href='learning-curve.html']").first
    assert link.inner_text().strip()
    link.click()
    page.wait_for_url(f"{base}/docs/learning-curve.html")
    assert title in page.inner_text("main h1")
    # and one to the report opens the site's copy of it
    page.go_back(wait_until="load")
    report = page.locator("main a.reference.internal[href^='../REPORT.html']").first
    href = report.get_attribute("href")
    assert page.goto(f"{base}/docs/{href}", wait_until="load").status == 200
    assert not blocked, f"the docs page asked for outside resources: {sorted(set(blocked))}"
    context.close()


# the site's navigation: each part's caption and the pages it lists, in order
NAVIGATION = """() => [...document.querySelectorAll('nav.bd-links p.caption')].map(p => ({
  caption: p.innerText.trim(),
  pages: [...p.nextElementSibling.querySelectorAll(':scope > li > a')].map(a =>
    a.getAttribute('href')),
}))"""


def test_built_site_opens_with_the_notation_and_closes_with_the_recap(browser, site):
    """The course's first chapter is the notation page, its tables and its numbered Eqs. (5)
    and (6) rendered; its last is the recap, as the navigation lists them."""
    base, _ = site
    context = browser.new_context()
    blocked = local_only(context, base)
    page = context.new_page()
    page.set_default_timeout(60_000)
    assert page.goto(f"{base}/docs/notation.html", wait_until="load").status == 200
    s = page.evaluate(PAGE_STATE)
    assert s["h1"].startswith("Notation") and s["typeset"] == "done" and not s["errors"], s
    source = (ROOT / "docs" / "notation.md").read_text()
    tables = page.evaluate(TABLES)
    assert len(tables) == source.count("\n|---") and all(t["rows"] for t in tables)
    labels = page.locator("main .math.notranslate").all_inner_texts()
    assert any("(5)" in t for t in labels) and any("(6)" in t for t in labels), labels
    # the navigation, as any page outside the course shows it: notation first, recap last
    page.goto(f"{base}/REPORT.html", wait_until="load")
    parts = page.evaluate(NAVIGATION)
    course = next(p["pages"] for p in parts if p["caption"] == "The course")
    assert course[0] == "docs/notation.html" and course[-1] == "docs/recap.html", course
    page.locator("nav.bd-links a[href='docs/recap.html']").first.click()
    page.wait_for_url(f"{base}/docs/recap.html")
    assert page.inner_text("main h1").startswith("Recap")
    text = page.inner_text("main")
    assert "<!--" not in text and "number table" not in text  # the quote marks unseen
    assert not blocked, f"the pages asked for outside resources: {sorted(set(blocked))}"
    context.close()
