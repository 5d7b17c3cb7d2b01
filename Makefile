# Two commands do all set-up on a fresh machine (Python >= 3.11 with venv):
#   make demo   create .venv, install, build the FMUs, co-simulate the lane change
#   make test   create .venv, install, run the whole test suite (what CI runs)
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# what is installed, each once (again only when pyproject.toml changes): the demo needs the runtime
# dependencies only; the tests also the dev extras (sympy, ruff, libcosimpy, playwright, ...)
STAMP := $(VENV)/.installed-runtime
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: demo test quick-test fmus clean cross-check examples images browser

KERNEL := fmu_src/bicycle/native/_kernel.so
RIDER_KERNEL := fmu_src/rider/native/_rider_kernel.so
LOOP := cosim/engine/native/_loop.so

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $(STAMP)

$(DEV_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(DEV_STAMP)

# the native kernels of the physics package and of the rider's control law (the system C compiler)
$(KERNEL): $(STAMP) $(wildcard fmu_src/bicycle/native/*.c fmu_src/bicycle/native/*.h)
	$(PY) -m bicycle.native
$(RIDER_KERNEL): $(STAMP) $(wildcard fmu_src/rider/native/*.c fmu_src/rider/native/*.h)
	$(PY) -m rider.native
# the master's stepping loop (cosim.engine.native; without it the master steps in Python, saying so once)
$(LOOP): $(STAMP) cosim/engine/native/loop.c
	$(PY) -m cosim.engine.native

demo: $(STAMP) $(KERNEL) $(RIDER_KERNEL) $(LOOP)
	$(PY) build_fmu.py
	$(PY) docs/scripts/stability_plot.py --out results/stability.png
	$(PY) -m cosim run lane-change --out results --animate --html

# the pages' browser tests need a headless Chromium: Debian's, installed here when this runs as root and it
# is missing (quietly; where it cannot be, those tests skip and say why)
browser:
	@command -v chromium >/dev/null 2>&1 || [ "$$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1 || \
	  { (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
	    >/dev/null 2>&1 || echo "(chromium could not be installed: the browser tests will skip)"; }

# each test file on one of 2 processes (pytest-xdist): module fixtures are made once
test: $(DEV_STAMP) $(KERNEL) $(RIDER_KERNEL) $(LOOP) browser
	$(PY) -m pytest -q -n 2 --dist loadfile

# a quicker local run without the slow tests (CI runs everything)
quick-test: $(DEV_STAMP) $(KERNEL) $(RIDER_KERNEL) $(LOOP)
	$(PY) -m pytest -q -m "not slow"

# the FMUs as an FMI cross-check submission (modelica/fmi-cross-check layout) in cross-check/;
# FMUCHECK=/path/to/fmuCheck also runs the FMU Compliance Checker for the _cc files
cross-check: $(STAMP) $(KERNEL) $(RIDER_KERNEL)
	FMUCHECK="$(FMUCHECK)" $(PY) build_fmu.py --cross-check cross-check

# the examples of examples/, on the FMUs in dist/, their plots and results in results/examples
examples: $(STAMP) $(KERNEL) $(RIDER_KERNEL) $(LOOP)
	$(PY) build_fmu.py
	mkdir -p results/examples
	$(PY) examples/simulate_bicycle.py --out results/examples/bicycle_pulse.png
	$(PY) examples/cosim_by_hand.py --csv results/examples/lane_change_by_hand.csv
	$(PY) examples/run_system.py --out results/examples
	$(PY) examples/eigenvalues.py --out results/examples/eigenvalues.png

clean:
	rm -rf $(VENV) dist results .pytest_cache $(KERNEL) $(RIDER_KERNEL) $(LOOP)

# the README's pictures (docs/images/), drawn as make demo draws them; the run page's screenshots need
# Debian's chromium (make browser)
images: $(DEV_STAMP) $(KERNEL) $(RIDER_KERNEL) $(LOOP) browser
	$(PY) build_fmu.py
	$(PY) docs/scripts/readme_images.py --out docs/images
	$(PY) docs/scripts/ride_page_screenshots.py --out docs/images
