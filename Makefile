# Two commands: `make showreel` and `make test`. Both set everything up on first run
# (a .venv with the package, the EGL stack) and skip the setup when it is already done.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMPS := .stamps
SEQ := $(VENV)/bin/sequence

.PHONY: setup showreel test bench clips egl lint sheets goldens music

setup: $(STAMPS)/venv $(STAMPS)/egl

$(STAMPS)/venv: pyproject.toml
	@mkdir -p $(STAMPS)
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found: sequencer needs Python 3.11 (bpy pins it)"; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip setuptools wheel
	$(PY) -m pip install -q -e '.[test,blender]'
	@touch $@

$(STAMPS)/egl: scripts/ensure-egl.sh
	@mkdir -p $(STAMPS)
	./scripts/ensure-egl.sh
	@touch $@

egl: $(STAMPS)/egl

showreel: setup
	@mkdir -p renders
	$(SEQ) render scores/showreel.txt -o renders/showreel.mp4

# the showreel's track is committed (assets/music/README.md); this rebuilds it
music: $(STAMPS)/venv
	$(PY) -m sequencer.music.synth --showreel assets/music/showreel.ogg

# two pytest-xdist workers (the suite is CPU-bound in one process: a second core sat idle);
# loadgroup keeps each test file on one worker (tests/conftest.py groups them)
test: setup
	$(PY) -m pytest -q -n 2 --dist loadgroup

bench: setup
	$(PY) bench/run.py
	# the render farm: 2 workers vs 1 (pyrender, Cycles), the N-worker curve, the projection
	$(PY) bench/farm.py --workers 1,2,3,4 --repeat 2 --cycles --doc

clips: $(STAMPS)/venv
	$(PY) -m sequencer.authoring.build

lint: setup
	$(SEQ) lint

sheets: setup
	$(SEQ) moves --sheet docs/moves

goldens: setup
	$(PY) -m pytest -q tests/test_golden.py --update-goldens

# Long fuzz run (hypothesis, random seeds, 2000 examples per test) and 10 double-signal
# trials per (signal, format); `make test` runs the same tests seeded and small.
.PHONY: fuzz
fuzz: setup
	SEQUENCER_FUZZ=1 SEQUENCER_SIGNAL_TRIALS=10 $(PY) -m pytest -q tests/test_fuzz.py tests/test_interrupt.py
