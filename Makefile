# Quick start: `make demo` then `make test`.  Both create .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test venv model clean

venv: $(STAMP)

# The package is byte-compiled once, here: where PYTHONDONTWRITEBYTECODE is set, every command
# would otherwise compile its sources again (0.09 s of each start-up on the development machine).
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip 'setuptools>=68'
	$(BIN)/python -m pip install --quiet -e '.[test,ompl,dask]'
	$(BIN)/python -m compileall -q planner modelgen
	touch $(STAMP)

model: venv
	$(BIN)/spacerrt modelgen params/robots/cbk_pan_planar_3dof.toml --if-stale

demo: venv
	$(BIN)/spacerrt demo

test: venv
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

clean:
	rm -rf generated/*/build results .pytest_cache
