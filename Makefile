# erpf-sumo: every target sets up its own environment (.venv) first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SCENARIO ?= sumo_nets/highway3.sumocfg
OUT ?= results

.PHONY: help setup lock run test lint bench bench-risk sweep report paper nets figures clean

help:
	@echo "make setup      create .venv and install the locked dependencies and the package"
	@echo "make run        set up .venv, run the default scenario ($(SCENARIO)) and print its summary"
	@echo "make test       set up .venv and run the test suite"
	@echo "make lint       ruff over the code"
	@echo "make lock       re-resolve the dependencies into requirements.lock"
	@echo "make bench      benchmarks (risk model, controllers, road frame, import, sweep); writes results/bench.json"
	@echo "make bench-risk risk-model benchmark only"
	@echo "make sweep      Monte-Carlo sweep: paper scenarios x controllers x 20 seeds -> results/sweep"
	@echo "make report     figures and report.md from results/sweep"
	@echo "make paper      the paper's comparison table and figures from scratch"
	@echo "make figures    risk-model figures (ellipse grid, ERPF vs RPF heatmap) into docs/img"
	@echo "make nets       rebuild sumo_nets/*.net.xml from the plain node/edge files (netconvert)"
	@echo "make clean      remove .venv, results and the build files"

# The environment is installed from requirements.lock (exact versions, what CI tests), then
# the project itself in editable mode without resolving anything again.
$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --require-virtualenv -r requirements.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	$(PY) -m pip check
	@touch $(STAMP)

# Re-resolve pyproject.toml's dependencies (with the test extra) in a scratch environment
# and write their exact versions to requirements.lock.
lock:
	rm -rf .venv-lock
	$(PYTHON) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet --upgrade pip setuptools wheel
	.venv-lock/bin/python -m pip install --quiet '.[test]'
	{ sed -n '1,3p' requirements.lock; \
	  .venv-lock/bin/python -m pip freeze --all --exclude-editable | grep -v '^erpf-sumo=='; \
	} > requirements.lock.new
	mv requirements.lock.new requirements.lock
	rm -rf .venv-lock

setup: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/erpf-sumo run $(SCENARIO) --out $(OUT)/run

# The tests in one process per core (pytest-xdist); each SUMO run is its own process anyway.
test: $(STAMP)
	$(PY) -m pytest -q -n auto

lint: $(STAMP)
	$(VENV)/bin/ruff check erpf_sumo ngsim_import tests bench examples setup.py

bench-risk: $(STAMP)
	$(PY) bench/bench_risk.py

bench: $(STAMP)
	$(PY) bench/run_all.py --out $(OUT)/bench.json

sweep: $(STAMP)
	$(VENV)/bin/erpf-sumo sweep --out $(OUT)/sweep

report: $(STAMP)
	$(VENV)/bin/erpf-sumo report $(OUT)/sweep

# The comparison of docs/results.md: every controller with its tuned defaults on the held-out
# seeds 0-199 (-> $(OUT)/paper/eval/report.md), the stress suite (seeds 0-49,
# -> $(OUT)/paper/stress_table.md) and the erpf parameter study (seeds 0-19,
# -> $(OUT)/paper/study_*.png). About 1.5 h on 2 cores. Re-tuning (seeds 1000-1019) is separate:
# $(PY) bench/paper_run.py tune --out $(OUT)/paper_tune
paper: $(STAMP)
	$(PY) bench/paper_run.py all --out $(OUT)/paper --seeds 200 --study-seeds 20

figures: $(STAMP)
	$(VENV)/bin/erpf-sumo figures --out docs/img

nets: $(STAMP)
	$(PY) -m erpf_sumo.scenarios.build_nets

clean:
	rm -rf $(VENV) results build *.egg-info
