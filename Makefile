# The two commands of the README (`make reproduce`, `make test`) plus `make lab` and `make book`.
# Each bootstraps .venv from environment/requirements.txt when it is missing or stale.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
PROFILE ?= quick
export VTK_DEFAULT_OPENGL_WINDOW ?= vtkEGLRenderWindow

.PHONY: setup test reproduce dry-run curve lab book bench mutate clean

setup: $(STAMP)

$(STAMP): environment/requirements.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet --no-compile -r environment/requirements.txt
	$(PY) -m pip install --quiet --no-deps -e .
	@# the bytecode pip would write one file at a time, on every core: 88 s -> 64-69 s on 2 cores;
	@# a file for a newer Python (one of torch's tests) does not compile, as under pip: ignored
	$(PY) -m compileall -q -j 0 $(VENV)/lib >/dev/null 2>&1 || true
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

# pytest (unit tests) + nbval (every notebook) on the tiny profile.
test: $(STAMP)
	PCO_PROFILE=tiny PCO_STATIC_PLOTS=1 $(PY) -m pytest

# The main job on the embedded default (synthetic KITTI) unless PCO_KITTI_ROOT is set.
# YES=1: do not ask before a run over an hour or 5 GB (scripts, CI); PUBLISH=docs/results/quick:
# also copy the report, tables and figures there and rewrite the README's results block;
# FLOWNET=PATH: pretrained FlowNetS for every FlowNet sub-network (the paper starts from it)
reproduce: $(STAMP)
	$(PY) -m pco reproduce --profile $(PROFILE) $(if $(YES),--yes) $(if $(PUBLISH),--publish $(PUBLISH)) $(if $(FLOWNET),--flownet-weights $(FLOWNET))

# the plan (trainings, time, disk, device) and nothing else
dry-run: $(STAMP)
	$(PY) -m pco reproduce --profile $(PROFILE) --dry-run $(if $(FLOWNET),--flownet-weights $(FLOWNET))

# DeepPCO's learning curve on held-out drives (notebook 09): docs/results/curve/ on quick
curve: $(STAMP)
	$(PY) -m pco curve --profile $(PROFILE) $(if $(YES),--yes)

lab: $(STAMP)
	PCO_PROFILE=$(PROFILE) $(VENV)/bin/jupyter lab notebooks/

# the course as a static site from the committed quick run (executed notebooks + report);
# executes nothing, needs no network; the last line names the site
book: $(STAMP)
	$(PY) docs/book/build.py --results docs/results/quick --out build/book

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

# mutation testing (not part of `make test`): mutmut mutates each module of MUTATE one line at a
# time and runs the fast tests of [tool.mutmut] in pyproject.toml on each mutant; prints every
# module's score (killed / mutants) and the surviving mutants (`.venv/bin/mutmut show NAME`)
MUTATE ?= pco.data.corruptions pco.training.augment pco.report.plan pco.studies.learned_prior pco.studies.robustness pco.config.profile \
          pco.report.tables pco.report.beyond pco.report.publishing pco.results.tables \
          pco.report.document pco.results.claims pco.studies.crossval pco.studies.held_out \
          pco.studies.curve pco.studies.recipe_check pco.training.sampling pco.data.pruned
mutate: $(STAMP)
	$(PY) -m pip install --quiet -r environment/requirements-dev.txt
	for m in $(MUTATE); do PCO_PROFILE=tiny PCO_STATIC_PLOTS=1 $(VENV)/bin/mutmut run "$$m.*" \
	  >/dev/null || exit 1; done
	$(VENV)/bin/mutmut results --all true | awk -v modules="$(MUTATE)" -f environment/mutation_score.awk

clean:
	rm -rf $(VENV) .pytest_cache
