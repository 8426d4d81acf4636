# The whole set-up on a fresh machine is one of the two commands below (README.md):
#   make bench  the main job: phri-bench, the quick benchmark (< 3 min on 2 cores), results
#               in out/bench (BENCH_ARGS="--full" or "--suite paper" to change it), then
#               compared with the reference results in baselines/results
#   make test   the test suite (what .ci/run calls)
# Both create .venv and install everything on first use, with the exact versions of
# constraints.txt (the ones the reference results are made with). Also:
#   make docs        the site, strict, into out/site (open out/site/index.html as a file)
#   make docs-serve  the site at http://127.0.0.1:8000, rebuilt on every edit
#   make pictures    the front page's scene pictures (docs/images/), committed
#   make reference   regenerate the reference results (baselines/results/), committed
#   make lock        write constraints.txt from the current .venv (after a dependency change)
#   make video       a GIF of the KR5 "paper" scenario (out/video/); make demo
# To move to the newest versions the ranges of pyproject.toml allow (then commit
# constraints.txt and baselines/results together):
#   make clean && make install lock reference CONSTRAINTS=

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
CONSTRAINTS ?= constraints.txt
PIN    := $(if $(CONSTRAINTS),-c $(CONSTRAINTS))

BENCH_ARGS ?=
# OpenBLAS's matrix kernels, fixed for every target: the CPU's own choice (AVX2 or AVX-512
# kernels) rounds products differently and moves the contact figures of the reference
# results (phri_envs/bench/provenance.py); Haswell's run on every x86-64 CPU with AVX2
# (without AVX2 the CPU's own are kept, and the reference check says it cannot compare).
ifneq ($(shell grep -qw avx2 /proc/cpuinfo 2>/dev/null && echo yes),)
export OPENBLAS_CORETYPE ?= Haswell
endif
# pytest-xdist workers of make test (one per core: the suite is CPU-bound).
TEST_WORKERS ?= auto

.PHONY: bench demo test lint docs docs-serve video pictures reference lock install clean

$(STAMP): pyproject.toml $(wildcard $(CONSTRAINTS))
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# CPU build first: an unpinned torch would pull a multi-GB CUDA build.
	$(PY) -m pip install --quiet $(PIN) torch==2.13.0
	$(PY) -m pip install --quiet $(PIN) -e ".[all]"
	touch $(STAMP)

install: $(STAMP)

# Every installed distribution but this package, exactly; torch without its local build
# label (+cpu), so that the pin matches the build the step above installs.
lock: $(STAMP)
	{ echo "# Exact versions of every dependency (make install uses them; the reference"; \
	  echo "# results in baselines/results are made with them). Written by 'make lock'"; \
	  echo "# from .venv: $$($(PY) -c 'import platform; print("Python", platform.python_version(), platform.machine())')."; \
	  $(PY) -m pip freeze --exclude-editable | sed -E 's/^(torch==[^+]+)\+.*/\1/'; \
	} > constraints.txt
	touch $(STAMP)

bench: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/phri-bench $(BENCH_ARGS)
	$(PY) -m phri_envs.bench.reference out/bench

demo: $(STAMP)
	MUJOCO_GL=egl $(PY) -m phri_envs.demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	MUJOCO_GL=egl $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

lint: $(STAMP)
	$(VENV)/bin/ruff check .

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir out/site

docs-serve: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs serve --strict

video: $(STAMP)
	MUJOCO_GL=egl $(PY) -m baselines.render_video

pictures: $(STAMP)
	MUJOCO_GL=egl $(PY) -m baselines.render_pictures --out docs/images

reference: $(STAMP)
	MUJOCO_GL=egl $(VENV)/bin/phri-bench --out baselines/results
	MUJOCO_GL=egl $(PY) -m baselines.render_video --start-s 21.5 --duration-s 10 --fps 6 \
	    --width 320 --height 240 --out baselines/results/video/kr5_paper.gif

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
