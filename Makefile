# sb3-safe: `make test` and `make run` work from a fresh clone with nothing installed.
PYTHON ?= python3
VENV ?= .venv
# torch is pinned so that pip takes the CPU wheel on this machine's disk (a plain `torch`
# requirement may pull a multi-GB CUDA build). Override: make test TORCH_SPEC="torch==2.9.1"
TORCH_SPEC ?= torch==2.13.0
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
PYTEST_ARGS ?= -n 2 --durations=15

.PHONY: install test run lint format check-codestyle docs bench clean

# the venv with torch, shared by both installs below
$(VENV)/.created: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "$(TORCH_SPEC)"
	touch $@

# make test / lint / docs: the package with the test extra (pytest, ruff, pybullet, rl-zoo3, sphinx, ...)
$(VENV)/.installed: $(VENV)/.created
	$(PIP) install --quiet -e ".[test]"
	touch $@

# make run needs only the package and PyBullet (its task is SafeBallCircle-v1): a fresh clone starts training sooner
$(VENV)/.installed-run: $(VENV)/.created
	$(PIP) install --quiet -e ".[bullet]"
	touch $@

install: $(VENV)/.installed

# ruff, then mypy (configured in pyproject.toml: sb3_safe/), then the suite: a lint or type error fails fast
test: install
	$(VENV)/bin/ruff check sb3_safe tests benchmarks
	$(PY) -m mypy
	$(PY) -m pytest $(PYTEST_ARGS) tests

# the main job: P2BPO and an unconstrained reference on SafeBallCircle-v1, about 3 minutes (sb3-safe run -h)
run: $(VENV)/.installed-run
	$(PY) -m sb3_safe.cli run

lint: install
	$(VENV)/bin/ruff check sb3_safe tests benchmarks
	$(PY) -m mypy

format: install
	$(VENV)/bin/ruff format sb3_safe tests benchmarks
	$(VENV)/bin/ruff check --fix sb3_safe tests benchmarks

# the user's manual (Sphinx); warnings are errors
docs: install
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html

check-codestyle: install
	$(VENV)/bin/ruff format --check sb3_safe tests benchmarks

clean:
	rm -rf $(VENV) build dist *.egg-info docs/_build
