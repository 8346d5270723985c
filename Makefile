# assembly_line_nav: one-command set-up, build, test, demo and experiments on Debian 12.
#
#   make demo                  set up everything, then run the main job (the traverse experiment)
#   make test                  set up everything, then lint + unit tests + rostests; ends "N passed, N failed"
#   make experiment SCENARIO=traverse|traverse_fast|hold_on|hold_straddle|hold_straddle_across|
#                            traverse_sensed|hold_straddle_sensed|flow_vs_truth|localization|onboard
#   make onboard               the on-board loop (localization + optic flow, no ground truth in it),
#                              also with optic-flow sensors failing
#   make bench                 benchmarks (print numbers, assert nothing)
#   make calibrate             optic-flow calibration beside the running stack (drive on static
#                              floor; writes config/optic_calibration.yaml, or CALIBRATION=path)
#   make py38                  only the ROS-free unit tests under Python 3.8 (part of make test)
#
# Set-up is idempotent: apt packages are installed only when missing, the venv only when
# requirements change, and catkin_make is incremental.

SHELL := /bin/bash
.ONESHELL:
.SHELLFLAGS := -eo pipefail -c

ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
VENV := $(ROOT)/.venv
# The catkin workspace lives outside the checkout (a workspace inside it would make the package
# contain itself through the src/ symlink, which rospack and rosrun crawl).
WS ?= $(HOME)/.cache/assembly_line_nav/ws-$(shell echo '$(ROOT)' | md5sum | cut -c1-10)
PY := $(VENV)/bin/python
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
export ROS_PYTHON_VERSION := 3
export PYTHONDONTWRITEBYTECODE := 1
# numpy's small matrices: one BLAS thread per process (many nodes share 2 cores; threaded
# OpenBLAS spins and starves the scan matcher).
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1

# The Debian 12 packages come from package.xml through tools/debian_packages.txt (the rosdep key ->
# Debian package table; there is no rosdep here) plus the build and test tools: tools/apt_install.sh.

SCENARIO ?= traverse

# Run a command inside the built workspace with the venv's interpreter first on PATH.
WSRUN = source $(WS)/devel/setup.bash && export PATH=$(VENV)/bin:$$PATH &&

.PHONY: setup apt venv build lint urdf map test py38 demo experiment experiments localization onboard bench clean screenshot calibrate

HALL_MAP := maps/assembly_hall.yaml

setup: apt venv build

# Each set-up step prints one line with its time; its full output goes to $(STEP_LOGS)/<step>.log,
# whose tail is printed when the step fails (tools/make_step.bash).
STEP_LOGS ?= $(WS)/logs
export STEP_LOGS
STEP = source $(ROOT)/tools/make_step.bash && step

apt:
	@$(STEP) apt "Debian packages"
	STEP_NOTE=$$(bash tools/apt_install.sh)

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt requirements-dev.txt | apt
	@$(STEP) venv "pip packages in .venv"
	[ -x $(PY) ] || /usr/bin/python3 -m venv --system-site-packages $(VENV)
	$(PY) -m pip install --disable-pip-version-check -r requirements-dev.txt
	$(PY) -c "import mujoco, filterpy, rospy, tf2_ros, serial, numpy"
	STEP_NOTE="$$(grep -c '==' requirements.txt requirements-dev.txt | awk -F: '{n += $$2} END {print n}') pinned"
	touch $@

build: venv
	@$(STEP) build "catkin workspace (catkin_make)"
	mkdir -p $(WS)/src
	[ -L $(WS)/src/assembly_line_nav ] || ln -sfn $(ROOT) $(WS)/src/assembly_line_nav
	# catkin_python_setup() keeps PYTHONPATH in the env cache; the dist-packages dir must exist first
	mkdir -p $(WS)/devel/lib/python3/dist-packages
	cd $(WS) && catkin_make -DPYTHON_EXECUTABLE=$(PY) -DNOSETESTS="$(PY) -m nose" \
	  -DCATKIN_ENABLE_TESTING=ON -DCMAKE_BUILD_TYPE=Release

# The localization map of the simulated hall, made from the world file with known poses.
map: $(HALL_MAP)
$(HALL_MAP): maps/generate_hall_map.py config/worlds/assembly_hall.yaml urdf/rob_work3.urdf | venv
	@$(STEP) map "localization map $@"
	$(PY) maps/generate_hall_map.py --world config/worlds/assembly_hall.yaml --out $@

urdf: venv
	@$(STEP) urdf "urdf/rob_work3.urdf from the xacro"
	$(VENV)/bin/xacro urdf/rob_work3.urdf.xacro -o urdf/rob_work3.urdf

lint: venv build
	@$(STEP) lint "ruff, catkin_lint, check_urdf" test
	$(VENV)/bin/ruff check src scripts test bench experiments maps tools
	$(VENV)/bin/catkin_lint -W2 --strict $(WS)/src/assembly_line_nav 2>&1 | grep -v rosdep
	check_urdf urdf/rob_work3.urdf > /dev/null && echo "check_urdf: ok"

# Noetic's Python (issue 11): the robot runs Ubuntu 20.04 + ROS Noetic, i.e. Python 3.8 with
# numpy 1.17.4 and scipy 1.3.3. `make test` runs test/unit a second time, with pytest, under a
# Python 3.8 interpreter in a venv of its own (requirements-py38.txt, no system site packages,
# src/ on PYTHONPATH and nothing of ROS): the test modules that need ROS or mujoco are skipped
# there, naming what they need (test/unit/conftest.py); everything else must pass. Its junit file
# goes into the results folder that tools/test_summary.py counts. PY38 is the interpreter (`make
# test PY38=/path/to/python3.8`); by default python3.8 on PATH, then pyenv's. With none, the step
# prints one line and counts nothing.
ifeq ($(origin PY38),undefined)
PY38_SEARCH := $$(command -v python3.8) /root/.pyenv/versions/3.8*/bin/python3.8 \
  $(HOME)/.pyenv/versions/3.8*/bin/python3.8
PY38 := $(shell for p in $(PY38_SEARCH); do [ -x "$$p" ] && "$$p" -c 'import sys; \
  assert sys.version_info[:2] == (3, 8); print(sys.executable)' 2>/dev/null && break; done)
endif
VENV38 := $(WS)/venv38
PY38_RESULTS := $(WS)/build/test_results/py38
PY38_VENV := $(if $(PY38),$(VENV38)/.installed)

$(VENV38)/.installed: requirements-py38.txt | apt
	@$(STEP) venv38 "pip packages in a Python 3.8 venv"
	[ -x $(VENV38)/bin/python ] || $(PY38) -m venv $(VENV38)
	$(VENV38)/bin/python -m pip install --disable-pip-version-check -r requirements-py38.txt
	STEP_NOTE="$$(grep -c '==' requirements-py38.txt) pinned"
	touch $@

# The step itself (used by test and py38). pytest's exit status 1 is failed tests, counted by the
# summary; a run that ends otherwise or without its junit file (pytest could not start, crashed,
# was interrupted) is written into the results as one failed case, so the summary cannot miss it.
define PY38_TESTS
if [ -z "$(PY38)" ]; then echo "py38: skipped (no Python 3.8 interpreter; see README)"; else
( $(STEP) py38 "ROS-free unit tests on Python 3.8 (pytest)" test
  rm -rf $(PY38_RESULTS) && mkdir -p $(PY38_RESULTS)
  xml=$(PY38_RESULTS)/pytest-py38-unit.xml rc=0
  cd $(ROOT) && env -u PYTHONHOME PYTHONPATH=$(ROOT)/src PYTHONNOUSERSITE=1 \
    PATH=$(VENV38)/bin:$$PATH $(VENV38)/bin/python -m pytest test/unit -p no:cacheprovider -rs \
    --continue-on-collection-errors --junitxml=$$xml -o junit_suite_name=py38 || rc=$$?
  if [ "$$rc" -gt 1 ] || [ ! -s "$$xml" ]; then
    printf '<testsuite name="py38" tests="1" errors="1" failures="0"><testcase classname="py38" name="pytest_run"><error message="pytest on Python 3.8 ended with exit status %s and no complete results; log: %s"/></testcase></testsuite>\n' \
      "$$rc" "$$STEP_LOGS/py38.log" > $(PY38_RESULTS)/py38-incomplete.xml
  fi
  STEP_NOTE="$$($(VENV38)/bin/python -c 'import platform, numpy, scipy; print("Python", \
    platform.python_version(), "numpy", numpy.__version__, "scipy", scipy.__version__)'): \
    $$($(PY) $(ROOT)/tools/test_summary.py --counts $(PY38_RESULTS))" )
fi
endef

test: setup lint $(PY38_VENV)
	@( $(STEP) tests "unit tests and rostests (catkin_make run_tests)" test
	  rm -rf $(WS)/build/test_results
	  $(WSRUN) cd $(WS) && { catkin_make run_tests -j1 || true; } )
	$(PY38_TESTS)
	$(WSRUN) $(PY) $(ROOT)/tools/test_summary.py $(WS)/build/test_results

# Only the Python 3.8 step, with a summary of its own results.
py38: venv $(PY38_VENV)
	@$(PY38_TESTS)
	[ -z "$(PY38)" ] || $(PY) $(ROOT)/tools/test_summary.py $(PY38_RESULTS)

demo: setup
	@t0=$$(date +%s)
	$(WSRUN) $(PY) experiments/run_experiment.py --scenario traverse --summary
	echo "[run]   demo     traverse, both controllers   $$(( $$(date +%s) - t0 )) s"

experiment: setup $(HALL_MAP)
	@$(WSRUN) $(PY) experiments/run_experiment.py --scenario $(SCENARIO)

experiments: setup $(HALL_MAP)
	@$(WSRUN) for s in traverse traverse_fast hold_on hold_straddle hold_straddle_across; do $(PY) experiments/run_experiment.py --scenario $$s; done

# The localization experiment's four parts (a)-(d): a suite of three scenarios, each with its
# own controller and real-time factor (config/scenarios/localization*.yaml).
localization: setup $(HALL_MAP)
	@$(WSRUN) $(PY) experiments/run_experiment.py --scenario localization

# The paper's experiments with the whole on-board loop (config/scenarios/onboard.yaml): a suite of
# four real-time scenarios.
onboard: setup $(HALL_MAP)
	@$(WSRUN) $(PY) experiments/run_experiment.py --scenario onboard

# The in-process benchmarks (bench/bench_*.py) on one core; the scan matcher node's (roscore,
# rosbag play and the node, on a recorded run: bench/bench_scan_matcher_node.py) unpinned, as the
# robot runs it. bench/node_cpu.py (CPU per node over a run) and bench/replay_scan_matcher_node.py
# are tools, run by hand with their arguments.
bench: setup $(HALL_MAP)
	@$(WSRUN) for b in bench/bench_*.py; do [ $$b = bench/bench_scan_matcher_node.py ] && continue; echo "== $$b"; taskset -c 0 $(PY) $$b; done
	echo "== bench/bench_scan_matcher_node.py"; $(PY) bench/bench_scan_matcher_node.py --mode both

# Optic-flow calibration (issue 11 item 5) beside the running stack (bringup.launch: px4flow_node
# and the scan matcher): drive on static floor, forward, sideways and turning, for RECORD_S
# seconds; the node writes CALIBRATION (the file bringup loads) or refuses, saying what to drive.
# APPLIED is the calibration the px4flow_node has loaded meanwhile (by default the file being
# replaced, which bringup loads; APPLIED= if they run without one). In simulation:
# make experiment SCENARIO=optic_calibration.
CALIBRATION ?= $(ROOT)/config/optic_calibration.yaml
APPLIED ?= $(CALIBRATION)
RECORD_S ?= 40.0
calibrate: setup
	@$(WSRUN) roslaunch assembly_line_nav optic_calibration.launch required:=true \
	  output:=$(CALIBRATION) applied:=$(APPLIED) record_s:=$(RECORD_S)

screenshot: setup
	@( $(STEP) view "rviz and Xvfb (Debian packages)"
	  STEP_NOTE=$$(bash tools/apt_install.sh --group view) )
	$(WSRUN) bash tools/rviz_screenshot.sh

clean:
	rm -rf $(WS) $(VENV) results
