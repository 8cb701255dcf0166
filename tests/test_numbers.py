"""No hand-typed run numbers: the README, the pages of docs/ and the notebooks' Markdown quote a
run's numbers only through marks that name their table (``pco.results.quotes``) or in the blocks the
reproduction writes, and the committed report shows no path of the machine that ran it. A mark's
table is relative to the committed report's tables/ wherever the mark stands."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from pco.results import quotes
from pco.studies import verdicts

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "docs" / "results" / "quick"
TABLES = QUICK / "tables"
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
BLOCK = ("<!-- results: written by `python -m pco reproduce --publish` -->",
         "<!-- results: end -->")
#: where a machine's own folders start: a committed output must print project-relative paths
ABSOLUTE = re.compile(r"(?<![\w.~-])/(?:work|root|home|Users|tmp|mnt|scratch)/[\w.-]+")


def prose() -> dict[str, str]:
    """Every text a reader reads as written: the README outside its generated block, the pages
    of docs/ and the Markdown of every notebook."""
    text = README.read_text()
    start, end = text.find(BLOCK[0]), text.find(BLOCK[1])
    assert 0 <= start < end, "README.md: no results block"
    texts = {"README.md": text[:start] + text[end:]}
    for page in DOCS:
        texts[f"docs/{page.name}"] = page.read_text()
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        texts[f"notebooks/{nb.name}"] = quotes.notebook_markdown(nb)
    return texts


def test_marked_numbers_are_the_committed_reports():
    texts = prose()
    bad = {name: quotes.mismatches(text, TABLES) for name, text in texts.items()}
    assert not any(bad.values()), {k: v for k, v in bad.items() if v}
    # the pages that quote the recipe check and the learning curve are among those read
    marked = {name for name, text in texts.items() if quotes.MARK.search(text)}
    assert {"docs/recipe.md", "docs/learning-curve.md"} <= marked, marked


def test_no_unmarked_run_number_in_the_prose():
    bad = {name: quotes.unmarked(text, TABLES) for name, text in prose().items()}
    assert not any(bad.values()), {k: v for k, v in bad.items() if v}


def test_the_checks_catch_a_wrong_number(tmp_path):
    (tmp_path / "t.csv").write_text("model,04: t_rel (m)\nPointGrid,0.12052\nDeepPCO,0.3650\n")
    right = ("PointGrid: <!-- number t.csv; PointGrid; 04: t_rel (m); .4f -->0.1205"
             "<!-- /number --> m")
    wrong = right.replace("-->0.1205<", "-->0.13<")
    assert quotes.mismatches(right, tmp_path) == []
    assert quotes.mismatches(wrong, tmp_path) == [
        "quoted 0.13, t.csv says 0.1205 (row 'PointGrid', column '04: t_rel (m)')"]
    assert quotes.rewrite(wrong, tmp_path) == right             # what publishing does
    # typed by hand, the same number is caught unless marked; three digits are too common to tell
    assert len(quotes.unmarked("DeepPCO's t_rel is 0.3650 m", tmp_path)) == 1
    assert quotes.unmarked(right, tmp_path) == [] and quotes.unmarked("0.365 m", tmp_path) == []
    with pytest.raises(quotes.QuoteError, match="no row 'PointNet'"):
        quotes.mismatches(right.replace("PointGrid;", "PointNet;"), tmp_path)


def test_readme_results_block_is_the_committed_reports():
    from pco.report import readme_results

    text = README.read_text()
    block = text[text.find(BLOCK[0]):text.find(BLOCK[1]) + len(BLOCK[1])]
    assert block == readme_results(QUICK), "README.md's results block: rewrite it with publish"


def test_verdicts_in_readme_and_report_are_built_from_the_tables():
    lines = verdicts.summary(QUICK)
    # one a topic: test drives, held-out drives, unseen styles, why, Eq. 5, 07, 08, what not
    assert 3 <= len(lines) <= 8, lines
    report = (QUICK / "REPORT.md").read_text()
    readme = README.read_text()
    for line in lines:
        assert f"- {line}" in readme, f"README.md lacks the verdict: {line}"
        assert f"- {line}" in report.split("\n## ")[0], f"REPORT.md's top lacks: {line}"


def test_committed_report_shows_no_machine_path():
    found = []
    for path in sorted(QUICK.rglob("*")):
        if path.suffix == ".ipynb":
            nb = json.loads(path.read_text())
            texts = [json.dumps(o) for c in nb["cells"] for o in c.get("outputs", [])]
        elif path.suffix in (".md", ".csv", ".yaml"):
            texts = [path.read_text()]
        else:
            continue
        found += [f"{path.relative_to(ROOT)}: {m.group(0)}" for t in texts
                  for m in ABSOLUTE.finditer(t)]
    assert not found, found[:20]


def test_publish_rewrites_the_block_and_every_marked_number(tmp_path):
    import shutil

    from pco.report import publish, readme_results

    out = tmp_path / "results"
    out.mkdir()
    for name in ("REPORT.md", "config.yaml"):
        shutil.copy2(QUICK / name, out / name)
    for sub in ("tables", "figures"):
        shutil.copytree(QUICK / sub, out / sub)
    mark = "<!-- number table_i.csv; DeepPCO; 04: t_rel (m); .3f -->{}<!-- /number -->"
    readme = tmp_path / "README.md"
    readme.write_text(f"DeepPCO: {mark.format('9.999')} m\n\n{BLOCK[0]}\nstale block\n{BLOCK[1]}\n")
    (tmp_path / "notebooks").mkdir()
    nb = {"cells": [{"cell_type": "markdown", "id": "a", "metadata": {},
                     "source": [f"t_rel {mark.format('1.0')} m"]}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    (tmp_path / "notebooks" / "x.ipynb").write_text(json.dumps(nb))
    (tmp_path / "docs").mkdir()
    page, plain = tmp_path / "docs" / "page.md", tmp_path / "docs" / "plain.md"
    page.write_text("# Page\n\n| model | t_rel (m) |\n|---|---|\n"
                    f"| DeepPCO | {mark.format('2.5')} |\n")
    plain.write_text("# Plain\n\nno marks\n")
    stamp = (plain.stat().st_ino, plain.stat().st_mtime_ns)  # a rewrite replaces the file
    folder = publish(out, tmp_path / "published", readme=readme)
    want = format(float(quotes.read_table(folder / "tables" / "table_i.csv")["DeepPCO"]
                        ["04: t_rel (m)"]), ".3f")
    text = readme.read_text()
    assert text.startswith(f"DeepPCO: {mark.format(want)} m") and "stale block" not in text
    assert readme_results(folder) in text
    marked = quotes.notebook_markdown(tmp_path / "notebooks" / "x.ipynb")
    assert marked == f"t_rel {mark.format(want)} m"
    # the docs pages beside the README too; a page without marks is left as it was
    assert page.read_text().endswith(f"| DeepPCO | {mark.format(want)} |\n")
    assert (plain.stat().st_ino, plain.stat().st_mtime_ns) == stamp


NOTEBOOK_05 = ROOT / "notebooks" / "05-evaluation.ipynb"


def standing_as_notebook_05_builds_it(folder: Path) -> list[str]:
    """``verdicts.standing`` on a report's committed tables in the shapes notebook 05 hands it:
    the tables indexed as ``pco.report.tables`` builds them (the drives as two-digit strings),
    the unseen-style and speed-bias tables then reset, its validation drives from the config."""
    import pandas as pd
    import yaml

    def read(name):
        first = pd.read_csv(folder / "tables" / f"{name}.csv", nrows=0).columns[0]
        return pd.read_csv(folder / "tables" / f"{name}.csv", dtype={first: str}, index_col=0)

    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    unseen = read("table_i_unseen_styles")
    return verdicts.standing(read("table_i"), cfg["data"]["test"], read("table_i_validation"),
                             list(read("held_out_drives").columns), cfg["data"]["val"],
                             unseen.reset_index(), read("speed_bias").reset_index())


def notebook_05_code() -> str:
    return "\n".join("".join(c["source"]) for c in json.loads(NOTEBOOK_05.read_text())["cells"]
                     if c["cell_type"] == "code")


def test_notebook_05s_verdicts_are_the_reports_first_lines():
    # the same function on the same rows gives the report's sentences, word for word
    lines = standing_as_notebook_05_builds_it(QUICK)
    assert len(lines) == 3, lines  # the test drives, the held-out drives, the unseen styles
    assert lines == verdicts.summary(QUICK)[:3]
    top = (QUICK / "REPORT.md").read_text().split("\n## ")[0]
    for line in lines:
        assert f"- {line}" in top, f"REPORT.md's top lacks: {line}"


def test_notebook_05_builds_its_verdicts_with_the_reports_functions_and_rows():
    code = notebook_05_code()
    # the rows: the report's Table I (each network's run, DeepPCO's seeds' mean, the floor) ...
    for piece in ('NAMES = {**paper.DISPLAY, "mean motion": paper.DISPLAY["mean_motion"]}',
                  'SEEDS_LABEL = f"DeepPCO, mean of {len(deeppco_seeds)} seeds"',
                  "mean_results({\"deeppco\": deeppco_seeds}, TEST, every)",
                  # ... and its tables of the held-out drives, built by the report's functions
                  "validation_table(validation, SEEDS_LABEL)",
                  "held_out_drives_table(validation, SEEDS_LABEL)",
                  "unseen_styles_table(cfg, validation)",
                  'speed_bias_table(cfg, validation or {"mean_motion": [{}]}, deeppco_seeds)',
                  # the verdicts: the report's function
                  "verdicts.standing(table, TEST, table_val,"):
        assert piece in code, f"notebook 05 no longer has: {piece}"
    import pandas as pd

    rows = pd.read_csv(TABLES / "table_i.csv")["model"].tolist()
    assert "DeepPCO, mean of 3 seeds" in rows and "Mean motion (training mean)" in rows


def test_the_executed_quick_notebook_05_says_the_reports_first_lines():
    executed = json.loads((QUICK / "notebooks" / NOTEBOOK_05.name).read_text())
    verdict = [c for c in executed["cells"] if c["cell_type"] == "code"
               and "verdicts.standing(" in "".join(c["source"])]
    if not verdict:
        pytest.skip("the executed quick notebook 05 predates its verdict cell: a reproduction "
                    "rewrites it")
    shown = "".join("".join(o.get("data", {}).get("text/markdown", ""))
                    for o in verdict[0].get("outputs", []))
    for line in standing_as_notebook_05_builds_it(QUICK):
        assert f"- {line}" in shown, f"executed notebook 05 lacks the report's line: {line}"


def test_the_reports_table_ii_names_the_drives_each_epoch_is_chosen_on():
    from pco.config.profile import load_config
    from pco.report import document

    quick = load_config("quick")
    text = " ".join(document.table_ii_text(quick))
    assert f"validation loss (held-out drives {' and '.join(quick.data.val)})" in text, text
    assert document.validation_name(quick) not in text  # the nine scored drives pick nothing
    tails = load_config("tiny", {"data.held_out": [], "data.val": [], "data.unseen": []})
    assert "validation loss (validation tails)" in " ".join(document.table_ii_text(tails))
