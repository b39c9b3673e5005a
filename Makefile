# legsim: `make demo` runs the paper's example, `make test` runs the test suite.
# Both create the virtual environment first; only Python 3.11+ and make are assumed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-fast lint bench validate clean

setup: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]' -c requirements.lock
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

test-fast: setup
	$(BIN)/python -m pytest -q -m "not slow"

lint: setup
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy

# every script in benchmarks/, each printing name=value lines (the timed ones first, on a quiet machine)
BENCHMARKS := step_cost contact_cost gym_throughput sweep_throughput video convergence resolution_sweep \
	contact_study integrators soil_presets terrain_examples imported_robots feedback walk_examples walk_terms walk_limits walk_robustness \
	trot_footfalls third_party_robots startup_floor contact_guess walk_heading landing_prediction

bench: setup
	@for b in $(BENCHMARKS); do echo "== benchmarks/$$b.py"; $(BIN)/python benchmarks/$$b.py || exit 1; done

validate: setup
	$(BIN)/legsim validate --out out/validation

clean:
	rm -rf $(VENV) out .pytest_cache
