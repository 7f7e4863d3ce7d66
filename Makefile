# Two commands do everything on a fresh machine (Python 3.11 + gcc):
#   make demo   set up, then run the main scenario end to end (results/cooperative_layup/)
#   make test   set up, then lint, check the package layers, type-check and run the tests
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: setup demo test bench clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test,links]"
	touch $@

demo: setup
	$(BIN)/cosim run scenarios/cooperative_layup.yaml
	$(BIN)/cosim plan cell results/cooperative_layup --gif

test: setup
	$(BIN)/ruff check afp_cell cosim controllers plant_exudyn fmus planning tests bench
	$(BIN)/lint-imports --no-cache
	$(BIN)/mypy
	$(BIN)/python -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

bench: setup
	for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf results out .fmu-cache
