# Every target sets itself up: a fresh clone needs only Python 3.11 (with its headers), make, cmake,
# a C/C++ compiler and this file.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The installer: downloads in parallel and compiles no bytecode up front (a third of pip's time).
UV := uv==0.13.15
PACKAGES := ros2_ws/src/fivebfive_planner ros2_ws/src/fivebfive_sim_bridge
# Interface packages that PyPI has no wheel of (tf2_msgs): scripts/build-interfaces builds them.
INTERFACES := $(wildcard interfaces/*/package.xml interfaces/*/CMakeLists.txt \
	interfaces/*/msg/*.msg)
# Every process that may start an rclpy context stays on loopback in a private domain.
LOOPBACK := scripts/with-loopback

.PHONY: setup demo test test-fast lint reference bench container-test lock clean

setup: $(STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),$(p)/setup.py $(p)/package.xml) $(INTERFACES) \
		scripts/build-interfaces
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || \
		{ echo "need Python 3.11 (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet $(UV)
	$(VENV)/bin/uv pip install --quiet --python $(PY) -r requirements.txt
	scripts/build-interfaces $(VENV)
	$(VENV)/bin/uv pip install --quiet --python $(PY) --no-deps $(foreach p,$(PACKAGES),-e $(p))
	touch $@

# Arguments of the demo, e.g. DEMO_ARGS='--robot panda' (python -m fivebfive_sim_bridge.demo -h).
DEMO_ARGS ?=
demo: setup
	$(LOOPBACK) $(PY) -m fivebfive_sim_bridge.demo $(DEMO_ARGS)

# Tests spread over parallel pytest-xdist workers, each in DDS domains of its own (the fivebfive
# pytest plugin); the tests of a module with a module-scoped fixture stay on one worker
# (tests/conftest.py), so that its set-up runs once.
TEST_WORKERS ?= 2
PARALLEL := -n $(TEST_WORKERS) --dist loadgroup

test: lint
	scripts/host-tools
	$(LOOPBACK) $(PY) -m pytest $(PARALLEL)

# The in-process tiers only (core, conversions, nodes on executors): the quick loop while working.
# Hypothesis explores new examples here; with CI set (as in CI) it replays fixed ones.
test-fast: setup
	$(LOOPBACK) $(PY) -m pytest $(PARALLEL) -m 'not slow'

# ament's flake8 settings (99 columns) and pep257 docstrings, by ruff (pinned in requirements.txt).
lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Each package's config/*.yaml and the parameter and topic tables of docs/planner.md and
# docs/bridge.md, from the nodes' declarations (a test fails when they are stale).
reference: setup
	$(PY) scripts/generate_reference.py

# Every benchmark: the figures to bench_output/results.json, their page to docs/benchmarks.md.
bench: setup
	$(LOOPBACK) $(PY) bench/run_bench.py

# The demo with and without its rosbag2, alternating: wall times, their ratio, the bag's size.
bench-bag: setup
	$(LOOPBACK) $(PY) bench/bench_demo_bag.py

# Build docker/Dockerfile with podman (installed when missing) and run the planner, the bridge and a
# checking client in three containers, loopback and shared memory only (docker/test.sh).
container-test: setup
	docker/test.sh

# Re-pin requirements.txt from requirements.in in a scratch venv.
lock:
	rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	.lock-venv/bin/pip install --quiet -r requirements.in
	{ head -n 2 requirements.txt; .lock-venv/bin/python scripts/freeze.py; } > requirements.txt.new
	mv requirements.txt.new requirements.txt && rm -rf .lock-venv

clean:
	rm -rf $(VENV) build install log demo_output bench_output .pytest_cache
