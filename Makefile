# The two commands of the README; each does all set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test fmus study clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[all,test]'
	touch $(STAMP)

fmus: $(STAMP)
	$(BIN)/cvfmu build --cross-check results/cross-check
	$(BIN)/cvfmu build --fmi 3
	$(BIN)/cvfmu build models/*.py --dest fmus

demo: fmus
	$(BIN)/cvfmu run scenarios/paper/*.toml --results results
	$(BIN)/cvfmu run scenarios/models/*.toml --results results
	$(BIN)/cvfmu run scenarios/chains/*.ssp --engine all --results results
	$(BIN)/cvfmu study scenarios/study/*.toml --results results
	$(BIN)/cvfmu report --results results

study: fmus
	$(BIN)/cvfmu study scenarios/study/*.toml --results results

test: $(STAMP)
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) results fmus/*.fmu fmus/fmi3 scenarios/chains/*.ssp
