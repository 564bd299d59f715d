# Every target builds .venv itself; a fresh machine needs only Python >= 3.11.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint fuzz mutation mutation-report readme clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,dask,train]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/harstream demo

# every core (pytest-xdist), and the 20 slowest tests listed at the end
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist worksteal --durations=20

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

# 500 seeded mutations of every input kind (make test runs 60); FUZZ_ARGS="--cases 5000 --seed 1"
FUZZ_ARGS ?= --cases 500
fuzz: $(STAMP)
	$(BIN)/python -m tests.fuzz $(FUZZ_ARGS)

# mutmut over clustering/, density/, preprocess/, presence/, perception/legs.py (about 50 minutes
# on 2 cores; MUTANTS="name ..." re-runs those mutants only), then the score and the unexplained
# survivors. mutmut mutates only covered lines: a source file changed since the last run is
# generated again from the coverage of the tests that run, so re-run it with no names.
MUTANTS ?=
mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet 'mutmut==3.10.0'
	rm -f mutants/mutmut-stats.json  # map the tests afresh: new tests are run against old mutants
	HARSTREAM_SHARED_DATA=$(abspath ../shared/data) $(BIN)/mutmut run --max-children 2 $(MUTANTS)
	$(BIN)/python -m tests.mutation_report

mutation-report: $(STAMP)
	$(BIN)/python -m tests.mutation_report

# run every README example and rewrite its block with what it prints now (make test checks them)
readme: $(STAMP)
	$(BIN)/python -m tests.readme_check --write

lint: $(STAMP)
	$(BIN)/ruff check harstream tests benchmarks
	$(BIN)/ruff format --check harstream tests benchmarks
	$(BIN)/mypy harstream

clean:
	rm -rf $(VENV) build *.egg-info
