# Two commands on a fresh machine: `make demo` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# torch is pinned here, where setup and CI install it: 2.13.0 is a CPU build on this
# machine's disk; a looser requirement makes pip fetch a multi-GB CUDA build.
TORCH := torch==2.13.0

.PHONY: setup demo test test-slow lint docs docs-serve check-example clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "$(TORCH)"
	$(PY) -m pip install --quiet -e ".[dev]" "$(TORCH)"
	touch $@

demo: $(STAMP)
	MUJOCO_GL=egl $(PY) benchmarks/nav2d_demo.py --episodes 50 --out outputs/demo

lint: $(STAMP)
	$(PY) -m ruff check .

test: lint
	MUJOCO_GL=egl $(PY) -m pytest --durations=15

test-slow: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -m slow

$(VENV)/.docs: $(STAMP) docs-requirements.txt
	$(PY) -m pip install --quiet -r docs-requirements.txt
	touch $@

docs: $(VENV)/.docs
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

docs-serve: $(VENV)/.docs
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs serve --dev-addr 127.0.0.1:8000

# Every page of the built site in headless Chromium at 1280 and 800 px: fails, naming page,
# element and px, when a table or code block is wider than the page (needs chromium).
.PHONY: check-site
check-site: docs
	$(PY) tools/check_overflow.py site --width 1280 --width 800

# ioda as a dependency: sdist and wheel built, the wheel installed into a fresh venv with
# the pinned torch, the README's example and both example packages run against it from
# outside the checkout (tools/check_wheel.sh).
.PHONY: check-wheel check-code-blocks
check-wheel: $(STAMP)
	BUILD_PY=$(abspath $(PY)) MUJOCO_GL=egl bash tools/check_wheel.sh

# The README's and the docs' Python blocks that claim to run, run as written.
check-code-blocks: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -q -p no:cacheprovider -m slow tests/test_readme.py

# The plugin tutorial's example package, installed into a fresh environment.
check-example:
	bash examples/check_example.sh

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache .ruff_cache
