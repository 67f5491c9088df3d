# tooluse: every target installs what it needs into .venv first.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
EXTRAS ?= dev,bench,perception,ray,viz
comma := ,
STAMP := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))

.PHONY: install demo test fuzz lint bench clean lock lerobot-venv test-lerobot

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

## LeRobot's own dataset reader in a venv of its own (torch CPU + lerobot-dataset, exactly the
## distributions pinned in constraints-lerobot.txt, ~1.4 GB); tests/io/test_lerobot.py runs it
## through TOOLUSE_LEROBOT_PYTHON and skips without it. Needs Python 3.11 (the pinned wheels).
LEROBOT_VENV ?= .venv-lerobot
$(LEROBOT_VENV)/.installed: constraints-lerobot.txt
	rm -rf $(LEROBOT_VENV)
	$(PYTHON) -m venv $(LEROBOT_VENV)
	$(LEROBOT_VENV)/bin/python -m pip install -q --no-deps -r constraints-lerobot.txt
	touch $@

lerobot-venv: $(LEROBOT_VENV)/.installed

test-lerobot: install lerobot-venv
	TOOLUSE_LEROBOT_PYTHON=$(abspath $(LEROBOT_VENV))/bin/python $(PY) -m pytest -q tests/io/test_lerobot.py -k lerobots_own_reader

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
	rm -rf $(VENV) $(LEROBOT_VENV) .pytest_cache .mypy_cache .ruff_cache
