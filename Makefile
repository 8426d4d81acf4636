# The whole set-up on a fresh machine is one of the two commands below (README.md):
#   make bench  the main job: phri-bench, the quick benchmark (< 3 min on 2 cores), results
#               in out/bench (BENCH_ARGS="--full" or "--suite paper" to change it)
#   make test   the test suite (what .ci/run calls)
# Both create .venv and install everything on first use. Also: make docs (the site, strict,
# into out/site), make video (a GIF of the KR5 "paper" scenario), make demo.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

BENCH_ARGS ?=

.PHONY: bench demo test lint docs video install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# CPU build first: an unpinned torch would pull a multi-GB CUDA build.
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[all]"
	touch $(STAMP)

install: $(STAMP)

bench: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/phri-bench $(BENCH_ARGS)

demo: $(STAMP)
	MUJOCO_GL=egl $(PY) -m phri_envs.demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	MUJOCO_GL=egl $(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir out/site

video: $(STAMP)
	MUJOCO_GL=egl $(PY) -m baselines.render_video

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
