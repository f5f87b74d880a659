# robolearn: every target builds the local virtual environment .venv first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= reproduce

.PHONY: help venv reproduce reproduce-quick gallery test lint bench docs notebooks clean

help:  ## list targets
	@grep -E '^[a-z-]+:.*##' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench,docs]'
	touch $(STAMP)

venv: $(STAMP)  ## create .venv and install robolearn with its test extras

reproduce: $(STAMP)  ## run every experiment of the exercise into $(OUT)/report.html
	$(BIN)/robolearn reproduce --out "$(OUT)"
	$(BIN)/python tools/check_report.py "$(OUT)"

reproduce-quick: $(STAMP)  ## the reduced version of reproduce (times: docs/reproduce.md)
	$(BIN)/robolearn reproduce --quick --out "$(OUT)"
	$(BIN)/python tools/check_report.py "$(OUT)"

gallery: $(STAMP)  ## full reproduce run, then refresh the README's thumbnails in docs/gallery
	$(BIN)/robolearn reproduce --out "$(OUT)"
	rm -rf docs/gallery && cp -r "$(OUT)/gallery" docs/gallery

lint: $(STAMP)  ## ruff check and mypy
	$(BIN)/ruff check .
	$(BIN)/mypy

test: $(STAMP)  ## ruff check, mypy (configured in pyproject.toml) and the default pytest run (slow tests excluded)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python -m pytest

bench: $(STAMP)  ## every benchmark, one table, benchmarks/results.json
	$(BIN)/python -m benchmarks

docs: $(STAMP)  ## regenerate docs/cli.md and docs/benchmarks.md, then build the API site into build/site (Sphinx, warnings are errors)
	$(BIN)/python -m tools.gendocs
	$(BIN)/sphinx-build -q -W --keep-going -b html -c docs/site docs build/site

$(VENV)/.notebooks: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[notebooks]'
	touch $@

notebooks: $(VENV)/.notebooks  ## execute every notebook into notebook_output/*.ipynb (figures inline; open with: jupyter lab)
	$(BIN)/python -m tools.run_notebooks --out "$(CURDIR)/notebook_output"

clean:  ## remove build outputs (keeps .venv)
	rm -rf build dist .pytest_cache .ruff_cache
