# wgpu-cars: `make demo` renders the built-in scene, `make test` runs the tests.
# Both create .venv and install the package (editable, with the dev and window extras) first, then check what
# they need from the system (tools/ensure-system.sh): a usable adapter, and for the tests Xvfb. On Debian as
# root they offer to install what is missing (lavapipe, Xvfb) and ask first; without a terminal they answer yes.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test validate bench lint mutate docs setup vulkan xvfb clean help

help:
	@echo "make demo      set up .venv and render the built-in scene to out/demo.png"
	@echo "make test      set up .venv and run the test suite"
	@echo "make validate  compile every shader and variant (WGSL and the GLSL ES reference set)"
	@echo "make bench     run the quick benchmark (wgpu-cars bench --quick)"
	@echo "make lint      ruff check"
	@echo "make mutate    mutation testing: plant one-line bugs one at a time, report how many the tests catch"
	@echo "make docs      regenerate docs/settings.md from the settings in the code (make test checks it)"

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV) || { echo "'$(PYTHON) -m venv' failed; on Debian/Ubuntu: apt-get install python3-venv"; exit 1; }
	$(PY) -m pip install --quiet --upgrade pip "setuptools>=77" wheel
	$(PY) -m pip install --quiet -e '.[dev,window]'
	@touch $(STAMP)

setup: $(STAMP)

# what the machine needs, offered as `make demo` / `make test` offer it
vulkan: $(STAMP)
	@sh tools/ensure-system.sh $(PY) vulkan

xvfb: $(STAMP)
	@sh tools/ensure-system.sh $(PY) xvfb

demo: $(STAMP)
	@sh tools/ensure-system.sh $(PY) vulkan
	$(PY) -m wgpu_cars render -o out/demo.png --stats out/demo-stats.json

# Without an adapter or Xvfb the tests that need them are skipped, and the summary says which groups were
# skipped and the command that enables each; with CI=true such a skip is a failure.
test: $(STAMP)
	@sh tools/ensure-system.sh $(PY) vulkan xvfb || echo "continuing: the tests that need what is missing will be skipped"
	@sh tools/ensure-system.sh $(PY) llvm || echo "continuing: the truth's tests run on Mitsuba's scalar variant (slow)"
	$(PY) -m pytest -q

validate: $(STAMP)
	@sh tools/ensure-system.sh $(PY) vulkan
	$(PY) -m wgpu_cars validate

bench: $(STAMP)
	@sh tools/ensure-system.sh $(PY) vulkan
	$(PY) -m wgpu_cars bench --quick

lint: $(STAMP)
	$(PY) -m ruff check wgpu_cars tests tools

# Mutation testing (tools/mutate.py): each mutant is a realistic one-line bug, run against the tests meant to
# catch it; fails below a 90% kill rate. Minutes, not seconds: not part of `make test` or CI.
# MUTATE_ARGS passes options, e.g. MUTATE_ARGS="--jobs 2 --markdown" or "--only ssao_kernel_scale --full".
mutate: $(STAMP)
	@sh tools/ensure-system.sh $(PY) vulkan
	$(PY) tools/mutate.py $(MUTATE_ARGS)

# docs/settings.md is generated from wgpu_cars/settings.py; tests/unit/test_settings_doc.py fails while they differ
docs: $(STAMP)
	$(PY) tools/gen_settings_doc.py

clean:
	rm -rf out build dist *.egg-info .pytest_cache tests/_failures
