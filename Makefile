# Both targets bootstrap .venv from pyproject.toml on a fresh machine.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-loaded lint unit sitl bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m companion.demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest -q

# `make test` with two CPU-burning processes beside it (a busy 2-core machine); the hogs
# are killed however the run ends (trap), and the status is make test's.
test-loaded: $(STAMP)
	@$(PY) -c 'while True: pass' & h1=$$!; \
	$(PY) -c 'while True: pass' & h2=$$!; \
	trap 'kill $$h1 $$h2 2>/dev/null' EXIT; \
	trap 'exit 130' INT TERM HUP; \
	echo "test-loaded: CPU hogs $$h1 $$h2; load average $$(cut -d' ' -f1-3 /proc/loadavg)"; \
	$(MAKE) --no-print-directory test; status=$$?; \
	echo "test-loaded: make test exited $$status; load average $$(cut -d' ' -f1-3 /proc/loadavg)"; \
	exit $$status

unit: $(STAMP)
	$(BIN)/python -m pytest -q -m "not sitl"

sitl: $(STAMP)
	$(BIN)/python -m pytest -q -m sitl

bench: $(STAMP)
	$(BIN)/python -m bench.tables

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache
