# wgpu-cars: `make demo` renders the built-in scene, `make test` runs the tests.
# Both create .venv and install the package (editable, with the dev and window extras) first.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test validate bench setup vulkan clean help

help:
	@echo "make demo      set up .venv and render the built-in scene to out/demo.png"
	@echo "make test      set up .venv and run the test suite"
	@echo "make validate  compile every shader and variant (WGSL and the GLSL ES reference set)"
	@echo "make bench     run the quick benchmark (wgpu-cars bench --quick)"

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip "setuptools>=68" wheel
	$(PY) -m pip install --quiet -e '.[dev,window]'
	@touch $(STAMP)

setup: $(STAMP)

# Offers lavapipe (software Vulkan) on Debian when no adapter is found; see tools/ensure-vulkan.sh.
vulkan: $(STAMP)
	@sh tools/ensure-vulkan.sh $(PY)

demo: vulkan
	$(PY) -m wgpu_cars render -o out/demo.png --stats out/demo-stats.json

# Tests that need a GPU skip cleanly without an adapter; the check only offers the install.
test: $(STAMP)
	@sh tools/ensure-vulkan.sh $(PY) || echo "continuing without a GPU adapter: GPU tests will be skipped"
	$(PY) -m pytest -q

validate: vulkan
	$(PY) -m wgpu_cars validate

bench: vulkan
	$(PY) -m wgpu_cars bench --quick

clean:
	rm -rf out build dist *.egg-info .pytest_cache tests/_failures
