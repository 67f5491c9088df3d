# tooluse: every target installs what it needs into .venv first.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
EXTRAS ?= dev,bench,perception,ray
comma := ,
STAMP := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))

.PHONY: install demo test fuzz lint bench clean lock

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade "pip>=24"
	$(PY) -m pip install -q -c constraints.txt -e ".[$(EXTRAS)]"
	touch $@

install: $(STAMP)

## The main job on defaults: the quick paper protocol (3 configurations per tool) on the simulated Baxter.
demo: install
	$(PY) examples/demo.py --quick

## The README's test command (CI runs exactly this).
test: install
	$(PY) -m pytest -q

## The fuzz suite with 10x the examples of CI (random, not derandomized; ~20,000 cases).
fuzz: install
	TOOLUSE_FUZZ=1 $(PY) -m pytest -q -p no:cacheprovider tests/fuzz

lint: install
	$(VENV)/bin/ruff check src tests benchmarks examples
	$(VENV)/bin/mypy

bench: install
	$(PY) benchmarks/run_all.py

## Re-pin every dependency from the current venv (review the diff before committing).
lock: install
	$(PY) -m pip freeze --exclude-editable | grep -v '^tooluse' > constraints.txt

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
