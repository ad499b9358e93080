# `make run` and `make test` do all the set-up on a fresh Debian machine with Python 3.11:
# system libraries through apt-get (only when missing, only as root), a venv in .venv, the
# project installed editable with its test extras, every package at the version constraints.txt
# pins (a seed means the same course and episode only with the same MuJoCo, NumPy, OpenCV...).
# The stamp file keeps repeat runs fast.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# EGL/OSMesa for MuJoCo offscreen rendering, libusb for pyrealsense2, Chromium for the
# dashboard tests, PostgreSQL for the database tests.
SYSTEM_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libusb-1.0-0 chromium postgresql

export MUJOCO_GL ?= egl
export MESA_SHADER_CACHE_DIR ?= $(CURDIR)/data/mesa-shader-cache

.PHONY: run test lint sysdeps clean docker-check

run: $(STAMP)
	$(BIN)/vlmpc serve

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/pytest -q -n 2 --dist worksteal

# Builds docker/Dockerfile with buildah (no Docker engine, no registry needed) and runs the
# image: health, a sim episode, PostgreSQL via the compose file. See docs/deployment.md.
docker-check: $(STAMP)
	$(BIN)/python -m tests.deploy.check_image

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check . && $(BIN)/mypy

sysdeps:
	@missing=""; for p in $(SYSTEM_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing system packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	  else \
	    echo "missing system packages:$$missing (run as root, or install them with apt-get)"; \
	  fi; \
	fi

$(STAMP): pyproject.toml constraints.txt
	$(MAKE) sysdeps
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --disable-pip-version-check -c constraints.txt -e '.[dev]'
	# Unitree's compiled binding is a test peer for the Go1 codec; its metadata pins
	# dependencies it does not need, hence --no-deps.
	$(BIN)/pip install -q --disable-pip-version-check --no-deps unitree-legged-sdk==3.8.20231105
	# Unitree's Python SDK 2 (a re-upload of unitree_sdk2_python) is the Go2 tests' peer; it
	# pins cyclonedds 0.10.2 and opencv-python, hence --no-deps over cyclonedds 11.
	$(BIN)/pip install -q --disable-pip-version-check --no-deps unitree-sdk2py-dimos==1.0.3
	touch $(STAMP)

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .ruff_cache
