# legsim: `make demo` runs the paper's example, `make test` runs the test suite.
# Both create the virtual environment first; only Python 3.11+ and make are assumed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@echo "compiling legsim's kernels (once, one to two minutes)"
	$(BIN)/legsim warmup
	touch $(STAMP)

demo: setup
	$(BIN)/legsim run examples/paper_quadruped.toml --out out/paper_quadruped
	$(BIN)/legsim run examples/paper_quadruped_looptune.toml --out out/paper_quadruped_looptune
	$(BIN)/legsim plot out/paper_quadruped
	$(BIN)/legsim report out/paper_quadruped
	$(BIN)/legsim plot out/paper_quadruped_looptune
	$(BIN)/legsim run examples/cpg_walk_trot.toml --out out/cpg_walk_trot
	$(BIN)/legsim plot out/cpg_walk_trot
	$(BIN)/legsim run examples/mjcf_quadruped.toml --out out/mjcf_quadruped
	$(BIN)/legsim plot out/mjcf_quadruped

test: setup
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/python benchmarks/step_cost.py
	$(BIN)/python benchmarks/sweep_throughput.py
	$(BIN)/python benchmarks/convergence.py
	$(BIN)/python benchmarks/contact_study.py
	$(BIN)/python benchmarks/integrators.py
	$(BIN)/python benchmarks/video.py
	$(BIN)/python benchmarks/soil_presets.py
	$(BIN)/python benchmarks/terrain_examples.py
	$(BIN)/python benchmarks/imported_robots.py
	$(BIN)/python benchmarks/gym_throughput.py
	$(BIN)/python benchmarks/feedback.py
	$(BIN)/python benchmarks/walk_examples.py
	$(BIN)/python benchmarks/walk_limits.py

clean:
	rm -rf $(VENV) out .pytest_cache
