# Thin wrappers: every target builds what it needs from nothing.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
COSIM   = $(VENV)/bin/cosim
STAMP   = $(VENV)/.installed

.PHONY: all venv fmus check test lint demo bench robustness campaign campaign-seabed hil clean

all: fmus

$(STAMP): pyproject.toml setup.py cosim/native/*.c
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[mission,campaign,dev]'
	$(PY) tools/peers.py $(VENV)/peers
	touch $(STAMP)

venv: $(STAMP)

# Build every fmus_src/<name>/ into build/fmus/<name>.fmu and pack scenarios/<name>.ssp.
fmus: $(STAMP)
	$(COSIM) build

# the tests run on every core (pytest-xdist); the tests that share a module's fixture (a
# scenario run) share a worker, so that run happens once (tests/conftest.py)
PYTEST = $(PY) -m pytest -q -n auto --dist loadgroup

lint: $(STAMP)
	$(VENV)/bin/ruff check cosim components fmus_src tests tools scenarios
	$(VENV)/bin/mypy

# the fast loop: lint, types and the unit tests (no scenario of the mission, nothing slow)
check: lint fmus
	$(PYTEST) -m "not mission and not slow"

# everything, from nothing: lint, types, every scenario's contracts, every test
test: lint fmus
	for s in scenarios/*.ssp; do $(COSIM) validate --strict "$$s" || exit 1; done
	$(PYTEST)

demo: fmus
	$(PY) tools/demo.py

bench: fmus
	$(PY) tools/bench/engine.py
	$(PY) tools/bench/vehicle.py
	$(PY) tools/bench/sensors.py
	$(PY) tools/bench/arm.py
	$(PY) tools/bench/camera.py
	$(PY) tools/bench/mission.py
	$(PY) tools/bench/foxglove.py
	$(PY) tools/bench/campaign.py
	$(PY) tools/bench/checkpoint.py
	$(PY) tools/bench/algorithms.py
	$(PY) tools/bench/robustness.py --seeds $(SEEDS)

# The grasp scenario in real time with the thrusters on the emulated board (UDP), ~3 min.
hil: fmus
	$(PY) tools/hil_grasp.py

# The recovery as shipped over seeds, as a campaign (scenarios/campaigns/robustness.toml):
# the rate with its Wilson interval, the failures by phase and code. SEEDS: a count, a range
# or a list (SEEDS=101-200); 20 seeds take about 7 minutes on 2 cores, 100 about half an hour.
SEEDS ?= 20
robustness: fmus
	$(PY) tools/bench/robustness.py --seeds $(SEEDS)

# the shipped reliability study (about 11 minutes on 2 cores); --resume: a stopped run goes
# on where it stopped (delete runs/campaigns/recovery_conditions to start afresh)
campaign: fmus
	$(PY) -m cosim campaign scenarios/campaigns/recovery_conditions.toml \
		--out runs/campaigns/recovery_conditions --resume

# the seabed phase of the recovery, branched from each seed's descent (48 cases from 2 trunks,
# about 5 minutes on 2 cores); --resume goes on where a stopped run stopped
campaign-seabed: fmus
	$(PY) -m cosim campaign scenarios/campaigns/recovery_seabed.toml \
		--out runs/campaigns/recovery_seabed --resume

clean:
	rm -rf build runs scenarios/*.ssp .pytest_cache .mypy_cache .ruff_cache
