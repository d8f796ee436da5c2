# Every target builds .venv from nothing if it is missing.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test bench leaderboard clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[all]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m swarmzoo.eval.demo --out demo_out

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	cd tests && ../$(BIN)/pytest -x -p no:cacheprovider

bench: $(STAMP)
	$(BIN)/swarmzoo-bench --json bench_out/bench.json

leaderboard: $(STAMP)
	$(BIN)/swarmzoo-leaderboard --out eval/results

clean:
	rm -rf $(VENV) demo_out bench_out build dist *.egg-info
