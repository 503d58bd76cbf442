# tenseg-sim: `make run` runs the default scenario, `make test` the test suite.
# Both create the virtual environment .venv on first use and fill numba's cache (tenseg-sim warmup).
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# numba's on-disk cache warmed (tenseg-sim warmup): after installing, and after a file with kernels changed.
WARM   := $(VENV)/.warm-stamp
KERNELS := $(shell grep -rl --include='*.py' 'numba.njit' src 2>/dev/null)
OUT    ?= runs/default
# Test workers (pytest-xdist): auto = one per core; `make test PYTEST_JOBS=0` runs serially.
PYTEST_JOBS ?= auto

.PHONY: run test lint bench models presets figures clean docs

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The tree's cache is cleared first: numba keys a cached kernel on its own file only, so a kernel calling one
# from a changed file would keep its stale copy.
$(WARM): $(STAMP) $(KERNELS)
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
	$(VENV)/bin/tenseg-sim warmup
	touch $(WARM)

run: $(WARM)
	$(VENV)/bin/tenseg-sim run default --out $(OUT)

test: $(WARM)
	$(PY) -m pytest -n $(PYTEST_JOBS) --dist loadgroup

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests scripts

bench: $(STAMP)
	$(PY) scripts/check_foundation.py
	$(PY) scripts/bench_planner.py
	$(PY) scripts/bench_qp.py
	$(PY) scripts/bench_run.py

models: $(STAMP)
	$(PY) scripts/generate_models.py

presets: $(STAMP)
	$(PY) scripts/generate_presets.py

figures: $(STAMP)
	$(PY) scripts/fig_narrow_gap.py

# The documentation site from docs/ and mkdocs.yml into site/ (strict: a broken link or reference fails).
docs: $(STAMP)
	$(PY) -c 'import mkdocs, material, mkdocstrings_handlers.python' 2>/dev/null || $(PY) -m pip install --quiet -e '.[docs]'
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet

clean:
	rm -rf $(VENV) runs .pytest_cache
