# Set-up on a fresh machine: `make demo` or `make test`; both create .venv first.
PYTHON ?= python3.11
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed
# every pip install of the project takes the exact versions of constraints.txt (`make constraints`)
export PIP_CONSTRAINT := $(CURDIR)/constraints.txt

.PHONY: demo test venv clean bench-mechanics help constraints

help:
	@echo "make demo   - create $(VENV), install, run the whole chain (LLTS -> vision -> twin -> bag) on the embedded default"
	@echo "make test   - create $(VENV), install, run the test suite"
	@echo "make clean  - remove $(VENV) and build outputs"
	@echo "make constraints - write the venv's exact versions to constraints.txt"

$(PY):
	@command -v $(PYTHON) >/dev/null 2>&1 || { \
	  echo "error: '$(PYTHON)' not found. This project needs Python 3.11, 3.12 or 3.13 (where the pinned ROS 2 Jazzy wheels exist)." >&2; \
	  echo "       Install one (e.g. pyenv install 3.11) or run: make PYTHON=/path/to/python3.12 ..." >&2; exit 2; }
	@$(PYTHON) -c 'import sys; sys.exit(0 if (3, 11) <= sys.version_info[:2] <= (3, 13) else 1)' || { \
	  echo "error: '$(PYTHON)' is Python $$($(PYTHON) -c 'import platform; print(platform.python_version())'), need 3.11, 3.12 or 3.13." >&2; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(STAMP): $(PY) pyproject.toml
	$(PY) -m pip install -q -e '.[test,ray]'
	@touch $(STAMP)

venv: $(STAMP)

$(STAMP): constraints.txt

# the exact versions of the working venv become the constraints (after a deliberate upgrade there)
constraints: $(STAMP)
	@{ echo "# exact versions that make demo / make test / CI install; made by make constraints"; \
	   $(PY) -m pip freeze --exclude-editable | grep -iv '^brush-cell'; } > constraints.txt
	@echo "wrote constraints.txt ($$(grep -vc '^#' constraints.txt) packages)"

test: $(STAMP)
	$(PY) -m pytest

demo: $(STAMP)
	$(VENV)/bin/brush-cell demo

clean:
	rm -rf $(VENV) build *.egg-info
