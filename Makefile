# One virtual environment, created on demand; every target goes through it.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CASE   ?= cases/riemann_r1.toml
RUNDIR ?= runs/riemann_r1
ARGS   ?=

.PHONY: env run test test-slow docs bench reproduce clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

env: $(STAMP)

run: $(STAMP)
	$(BIN)/sphale run $(CASE) --set output.directory=$(RUNDIR) --overwrite
	$(BIN)/sphale compare $(RUNDIR)
	@echo "results: $(RUNDIR) (open $(RUNDIR)/run.pvd in ParaView)"

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

docs: $(STAMP)
	$(BIN)/python -m sphale_cli.case.docgen > docs/case-reference.md

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_riemann_1d.py
	$(BIN)/python benchmarks/bench_blast_2d.py
	$(BIN)/python benchmarks/bench_viscous_2d.py
	$(BIN)/python benchmarks/bench_steady_acceleration.py
	$(BIN)/python benchmarks/bench_integrators.py

reproduce: $(STAMP)
	$(BIN)/python -m sphale_cli.reproduce $(ARGS)

clean:
	rm -rf $(VENV) runs .pytest_cache
