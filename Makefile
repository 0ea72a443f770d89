# drawbot: `make run` sets up and runs the main job, `make test` sets up and runs the tests,
# `make lint` sets up and runs ruff and mypy (CI runs test and lint: .ci/run).
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
# Debian packages: libusb for Open3D's wheel, graphviz for SVG tree snapshots,
# EGL/Mesa for PyBullet's hardware-free EGL renderer (the camera), Chromium and
# DejaVu fonts to check report.html headless (tests/report).
DEB_PACKAGES := libusb-1.0-0 graphviz libegl1 libegl-mesa0 libgl1-mesa-dri chromium fonts-dejavu-core
TREE ?= trees/multi_pen.yaml

.PHONY: run test lint deps venv clean check-trees

run: venv
	$(VENV)/bin/drawbot-exec $(TREE)

test: venv
	$(VENV)/bin/pytest -n 2 -q

lint: venv
	$(VENV)/bin/ruff check drawbot sim skills tests
	$(VENV)/bin/mypy drawbot sim skills

deps:
	@missing=""; for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ]; then \
	    echo "installing Debian packages:$$missing"; \
	    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $$missing; \
	  else \
	    echo "drawbot needs Debian packages that are missing. Run as root:" >&2; \
	    echo "  apt-get update && apt-get install -y$$missing" >&2; \
	    exit 1; \
	  fi; \
	fi

$(VENV)/.stamp-install: pyproject.toml | deps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@

venv: deps $(VENV)/.stamp-install

check-trees: venv
	@for f in trees/*.yaml; do $(VENV)/bin/drawbot-exec --check $$f || exit 1; done

clean:
	rm -rf $(VENV) runs build *.egg-info
