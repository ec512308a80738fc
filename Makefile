# Every target creates the virtual environment on first use (Python 3.12, see README).
PYTHON ?= $(shell pyenv root 2>/dev/null)/versions/3.12.1/bin/python3.12
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv demo analytic soilbag test test-slow bench clean

$(STAMP): pyproject.toml
	@test -x "$(PYTHON)" || { echo "error: Python 3.12 not found at '$(PYTHON)'; set PYTHON=/path/to/python3.12" >&2; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

## Main job: the FE soilbag, frictionless interface, h = 1 cm, to u2 = 2.5 cm, through
## `soilbag run` (replacing an earlier demo run): the whole results folder, with report.md,
## in results/ch4_soilbag_frictionless/
demo: $(STAMP)
	NUMBA_NUM_THREADS=1 $(VENV)/bin/soilbag run scenes/ch4_soilbag_frictionless.toml --out results/ch4_soilbag_frictionless --replace
	$(VENV)/bin/soilbag report results/ch4_soilbag_frictionless

## The chapter-4 analytical soilbag models (figures + CSV in results/ch4_analytical/)
analytic: $(STAMP)
	$(PY) demos/ch4_analytical.py --out results/ch4_analytical

## FE soilbag, frictionless interface, h = 0.5 cm (results/ch4_soilbag_frictionless_h5mm/)
soilbag: $(STAMP)
	NUMBA_NUM_THREADS=1 $(PY) demos/ch4_soilbag_frictionless.py --h 0.005 --out results/ch4_soilbag_frictionless_h5mm

## Default test target (fast; < 20 min)
test: $(STAMP)
	NUMBA_NUM_THREADS=1 $(PY) -m pytest -q

## Slow tests only
test-slow: $(STAMP)
	NUMBA_NUM_THREADS=1 $(PY) -m pytest -q -m slow

bench: $(STAMP)
	NUMBA_NUM_THREADS=1 $(PY) benchmarks/kernel_throughput.py

clean:
	rm -rf $(VENV) results .pytest_cache
