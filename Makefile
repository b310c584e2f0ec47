# ship-gnc: `make demo` sets everything up and runs the demo, `make test` runs the suite
# (`make test-pure` all but the multi-process graph tests, `make test-quick` also without the
# slow pure ones, `make test-package PKG=ship_mpc` one package's tests through colcon),
# `make bench` the benchmarks.  Everything runs inside .venv, created on first use; each
# target installs only what it needs (requirements.txt, -dev.txt, -bench.txt).
#
# Every process that touches DDS stays on loopback and on its own domain: the harness gives
# each graph a fresh ROS_DOMAIN_ID; the variables below are the default for anything else.
# `make demo` runs on the user's ROS_DOMAIN_ID when one is set (environment or command
# line), so `ros2 topic echo` in another terminal on that domain watches the demo.

PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.ship-gnc-installed
# what colcon installs (the packages' tests in src/<pkg>/test/ are not installed: editing one rebuilds nothing)
SOURCES := $(shell find src -path '*/test' -prune -o \( -name '*.py' -o -name 'package.xml' -o -name 'setup.cfg' \) -print) \
	$(shell find config -type f)

export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
USER_AMENT_PREFIX_PATH := $(AMENT_PREFIX_PATH)  # as the caller had it (a sourced ROS install), for interop
DEMO_DOMAIN := $(if $(filter environment command%,$(origin ROS_DOMAIN_ID)),--domain-id $(ROS_DOMAIN_ID))
export ROS_DOMAIN_ID ?= 42
export AMENT_PREFIX_PATH := $(CURDIR)/$(VENV)
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: setup demo test test-pure test-quick test-package bench lint clean step-experiment experiments study interop

setup: $(STAMP) $(VENV)/bin/ship-gnc

# what the packages need to run (make demo): requirements.txt only
$(VENV)/.deps-installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==23.2.1
	$(PY) -m pip install --quiet -r requirements.txt
	touch $@

# the test and lint tools and the sweeps' Dask cluster support (make test, make lint, make interop)
$(VENV)/.dev-installed: requirements-dev.txt $(VENV)/.deps-installed
	$(PY) -m pip install --quiet -r requirements-dev.txt
	touch $@

# the benchmarks' baselines (cvxpy, do-mpc with casadi): make bench only
$(VENV)/.bench-installed: requirements-bench.txt $(VENV)/.dev-installed
	$(PY) -m pip install --quiet -r requirements-bench.txt
	touch $@

# colcon installs the ament_python packages into the venv itself (merged layout):
# modules into site-packages, executables into .venv/lib/<pkg>/ and the ament index into
# .venv/share, exactly where `ros2 run` looks with AMENT_PREFIX_PATH=.venv.
$(STAMP): $(VENV)/.deps-installed $(SOURCES)
	$(VENV)/bin/colcon --log-base $(VENV)/colcon-log build --base-paths src \
		--build-base $(VENV)/colcon-build --install-base $(VENV) --merge-install
	# numba's kernels (plant RK4, corridor cuts) compiled into their on-disk cache now: the cache
	# follows the installed source, and a first run's plant compiled at start-up (78 s on the
	# loaded 2-core machine, past the 60 s the harness gives the graph to connect)
	$(PY) -c "import ship_gnc_sim.sweep_worker"
	touch $@

# `ship-gnc` on PATH in the activated venv: the console script colcon installs where
# `ros2 run ship_gnc_bringup ship-gnc` finds it (lib/ship_gnc_bringup/), linked into bin/
$(VENV)/bin/ship-gnc: $(STAMP)
	ln -sf ../lib/ship_gnc_bringup/ship-gnc $@

demo: setup
	$(VENV)/bin/ship-gnc run south_harbour $(DEMO_DOMAIN) --out runs/demo_south_harbour_$$(date +%Y%m%d_%H%M%S)

step-experiment: $(STAMP)
	$(VENV)/lib/ship_plant/step_experiment --vessel ropax_ferry --out runs/step_experiment

experiments: $(STAMP)
	$(VENV)/lib/ship_gnc_sim/mpc_experiments --json runs/mpc_experiments.json

study: $(STAMP)
	$(VENV)/lib/ship_gnc_bringup/ship-gnc sweep south_harbour_envelope --out runs/study

# every package's tests (src/<pkg>/test/) and the tools' (tools/test/): pyproject's testpaths,
# one worker per core (pytest-xdist), each test file whole on one worker (its module fixtures
# run once); TEST_WORKERS=0 runs them in this process
TEST_WORKERS ?= auto
test: setup $(VENV)/.dev-installed
	$(VENV)/bin/pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=25

# the same without the tests marked `graph` (node processes, ship-gnc commands, DDS)
test-pure: setup $(VENV)/.dev-installed
	$(VENV)/bin/pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not graph"

# and without those marked `slow` (whole dockings, corpora, dask clusters): about a minute on 2 cores
test-quick: setup $(VENV)/.dev-installed
	$(VENV)/bin/pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not graph and not slow"

# one package's tests as a ROS user runs them: colcon test on the workspace installed in .venv
PKG ?= ship_mpc
test-package: setup $(VENV)/.dev-installed
	$(VENV)/bin/colcon --log-base $(VENV)/colcon-log test --base-paths src --packages-select $(PKG) \
		--build-base $(VENV)/colcon-build --install-base $(VENV) --merge-install \
		--test-result-base $(VENV)/colcon-test-results --return-code-on-test-failure --event-handlers console_direct+
	$(VENV)/bin/colcon --log-base $(VENV)/colcon-log test-result --test-result-base $(VENV)/colcon-test-results

# against the real ROS 2 tools: whatever `ros2` is on PATH (a ROS 2 Jazzy install with ros2cli,
# launch and rosbag2 (mcap), see docs/ros.md); fails when there is none
interop: setup $(VENV)/.dev-installed
	AMENT_PREFIX_PATH=$(CURDIR)/$(VENV)$(if $(strip $(USER_AMENT_PREFIX_PATH)),:$(strip $(USER_AMENT_PREFIX_PATH))) \
		$(VENV)/bin/pytest -q -p no:cacheprovider interop

# every benchmark, each on a few cases (quick, under an hour on the shared 2-core machine);
# BENCH_SIZE=full runs each with its own defaults, the sizes of docs/performance.md (hours)
BENCH_SIZE ?= quick
bench: $(STAMP) $(VENV)/.bench-installed
	$(PY) bench/run_all.py --size $(BENCH_SIZE)

lint: $(STAMP) $(VENV)/.dev-installed
	$(VENV)/bin/ruff check src tools bench interop conftest.py

clean:
	rm -rf $(VENV) runs
