# Two commands for a newcomer: `make run` and `make test`. Each creates .venv if missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
STAMP_TEST := $(VENV)/.installed-test
STAMP_CAMERA := $(VENV)/.installed-camera
STAMP_FRANKY := $(VENV)/.installed-franky
MEDIAPIPE := mediapipe==0.10.14

.PHONY: run test lint bench install camera sim clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(PY)
	$(PY) -m pip install -e '.[test,ray,franky]'
	touch $(STAMP) $(STAMP_FRANKY) $@

# The camera extra: MediaPipe Hands without its unneeded declared dependencies (see pyproject.toml).
$(STAMP_CAMERA): pyproject.toml | $(STAMP)
	$(PY) -m pip install -e '.[camera]'
	$(PY) -m pip install --no-deps $(MEDIAPIPE)
	touch $@

$(STAMP_FRANKY): pyproject.toml | $(STAMP)
	$(PY) -m pip install -e '.[franky]'
	touch $@

install: $(STAMP)

camera: $(STAMP_CAMERA)

run: $(STAMP)
	$(PY) app.py

test: $(STAMP_TEST) $(STAMP_CAMERA)
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q

# franky-sim, a simulated FR3 speaking the libfranka protocol on 127.0.0.1 (Ctrl+C stops it);
# then, in another terminal: .venv/bin/python app.py --robot franky://127.0.0.1
sim: $(STAMP_FRANKY)
	$(PY) -m hrc_viz.robot.franky_sim --host 127.0.0.1

# Format and lint (ruff, configured in pyproject.toml); make test runs the same checks.
lint: $(STAMP_TEST)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

bench: $(STAMP)
	$(PY) -m hrc_viz.bench

clean:
	rm -rf $(VENV)
