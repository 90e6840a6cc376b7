# The two commands a newcomer needs: `make demo` and `make test`. Both set up .venv first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench fuzz lint setup clean test-property-long docs

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP) tcc
	$(BIN)/sitstand demo --out out/demo --overwrite  # replaces only a folder sitstand wrote

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/mypy src

# The test files side by side, one per core (pytest-xdist; a file's tests stay together,
# so its module fixtures are made once): 10.3 -> 7.7 min on 2 cores, without coverage.
# TEST_WORKERS=0 runs them in this process, one after the other.
TEST_WORKERS ?= auto
test: lint chromium tcc docs
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile --cov=sitstand --cov-report=term \
	  --durations=25

# The documentation site (mkdocs.yml): the docs/ pages and the API reference from the
# docstrings, into build/docs; --strict makes every warning an error (about 6 s).
docs: $(STAMP)
	$(BIN)/mkdocs build --strict  # not --quiet: it would silence the warnings

# the report's browser test needs Debian's chromium (tests/test_report_browser.py)
.PHONY: chromium
chromium:
	command -v chromium >/dev/null || (apt-get update && apt-get install -y chromium)

# A quick C compiler for first builds (src/sitstand/optimize/jit.py): with an empty
# compiled-C cache, `sitstand strategies` took 7 s with it against 10.5-11.8 s with gcc alone.
# Optional: without it (no apt-get, no root) sitstand compiles with gcc alone.
.PHONY: tcc
tcc:
	@command -v tcc >/dev/null || apt-get install -y -q tcc >/dev/null 2>&1 \
	  || (apt-get update -q >/dev/null 2>&1 && apt-get install -y -q tcc >/dev/null 2>&1) \
	  || echo "note: tcc is not installed; first builds compile with gcc alone (slower)"

# the validity audit's property test with 2000 random scenarios (not in `make test`)
test-property-long: $(STAMP)
	SITSTAND_PROPERTY_EXAMPLES=2000 $(BIN)/python -m pytest tests/test_validity_property.py

bench: $(STAMP) tcc
	$(BIN)/python benchmarks/run.py

# The input fuzz at length: 5000 malformed inputs (make test runs 640, under a minute).
fuzz: $(STAMP)
	seed=$${SITSTAND_FUZZ_SEED:-$$(date +%s)}; echo "fuzz seed $$seed (SITSTAND_FUZZ_SEED)"; \
	SITSTAND_FUZZ_CASES=5000 SITSTAND_FUZZ_SEED=$$seed $(BIN)/python -m pytest -q tests/test_fuzz_inputs.py

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
