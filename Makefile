# Two commands do all set-up on a fresh machine (Python >= 3.11 with venv):
#   make demo   create .venv, install, build the FMUs, co-simulate the lane change
#   make test   create .venv, install, run the whole test suite (what CI runs)
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test quick-test fmus clean

KERNEL := fmu_src/bicycle/native/_kernel.so

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# the physics package's native kernel (the system C compiler)
$(KERNEL): $(STAMP) $(wildcard fmu_src/bicycle/native/*.c fmu_src/bicycle/native/*.h)
	$(PY) -m bicycle.native

demo: $(STAMP) $(KERNEL)
	$(PY) build_fmu.py
	$(PY) docs/scripts/stability_plot.py --out results/stability.png
	$(PY) -m cosim run lane-change --out results --animate

test: $(STAMP) $(KERNEL)
	$(PY) -m pytest -q

# a quicker local run without the slow tests (CI runs everything)
quick-test: $(STAMP) $(KERNEL)
	$(PY) -m pytest -q -m "not slow"

clean:
	rm -rf $(VENV) dist results .pytest_cache $(KERNEL)
