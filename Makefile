# The two commands of the README; each does all set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test docs fmus study bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[all,test,docs]'
	touch $(STAMP)

fmus: $(STAMP)
	$(BIN)/cvfmu build --cross-check results/cross-check
	$(BIN)/cvfmu build --fmi 3
	$(BIN)/cvfmu build models/*.py models/benchmarks/*.py --dest fmus
	@if command -v cmake >/dev/null && (command -v cc || command -v gcc) >/dev/null; then \
	  $(BIN)/cvfmu build --native models/fourbar.py --name FourBar --dest fmus/native && \
	  $(BIN)/cvfmu build --native --fmi 3 models/fourbar.py --name FourBar --dest fmus/native/fmi3 && \
	  $(BIN)/cvfmu build --native models/tricycle.py models/slider_crank.py \
	    models/rolling_disk.py models/benchmarks/pendulum.py models/benchmarks/andrews.py \
	    models/benchmarks/caraxis.py models/benchmarks/bricard.py models/benchmarks/nfourbar.py \
	    --dest fmus/native; \
	else echo "no C compiler or cmake here: the native FMUs (fmus/native/) are not built"; fi

demo: fmus
	$(BIN)/cvfmu run scenarios/paper/*.toml --results results
	$(BIN)/cvfmu run scenarios/models/*.toml --results results
	$(BIN)/cvfmu run scenarios/chains/*.ssp --engine all --results results
	$(BIN)/cvfmu study scenarios/study/*.toml --results results
	$(BIN)/cvfmu report --results results

study: fmus
	$(BIN)/cvfmu study scenarios/study/*.toml --results results

# the N four-bar at N = 40 (scenarios/benchmarks/nfourbar.toml) runs the native FMU (about a
# second; the Python FMU takes over a minute): without a C compiler and cmake `make fmus` does not
# build it and the scene is left out (`=`, not `:=`: looked at once `fmus` has been made)
BENCH_SCENES = $(filter-out $(if $(wildcard fmus/native/NFourBar.fmu),,scenarios/benchmarks/nfourbar.toml),$(wildcard scenarios/benchmarks/*.toml))

# every benchmark, run as a module from the root (benchmarks/timing.py is their shared helper);
# native_golden (dump and compare the native results) and fmi_fuzz (random FMI call sequences
# under the sanitizers) are checks run by hand around a change of the C runtime, with arguments
BENCHMARKS = $(filter-out __init__ timing native_golden fmi_fuzz,$(basename $(notdir $(wildcard benchmarks/*.py))))

# the scenes, the long originals of tests make test holds on a shorter run (pytest --long -m
# long), then the benchmark scripts
bench: fmus
	$(BIN)/cvfmu run $(BENCH_SCENES) --results results
	$(BIN)/cvfmu study scenarios/benchmarks/andrews.toml scenarios/benchmarks/caraxis.toml \
		scenarios/benchmarks/bricard.toml --results results
	$(BIN)/python -m pytest -q -n auto --long -m long
	for name in $(BENCHMARKS); do $(BIN)/python -m benchmarks.$$name || exit 1; done

# the tests spread over the cores, a test file's tests on one worker (--dist loadscope: its
# module fixtures run once); the FMUs are built once per run, whatever the workers
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadscope

# the user's guide as HTML; a warning fails the build (tests/test_docs.py builds it the same way)
docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs build/docs/html
	@echo "the guide: build/docs/html/index.html"

clean:
	rm -rf $(VENV) results fmus/*.fmu fmus/fmi3 fmus/native scenarios/chains/*.ssp
