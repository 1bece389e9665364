# Two commands do all set-up and work on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO   := demo-out

.PHONY: demo test lint clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/orthorect simulate $(DEMO) --sensor zy3-nadir --seed 1
	$(BIN)/orthorect info $(DEMO)/truth.json
	$(BIN)/orthorect locate $(DEMO)/truth.json --to ground --corners --dem $(DEMO)/dem.tif

test: $(STAMP)
	$(BIN)/ruff check orthorect tests bench
	$(BIN)/pytest -q

lint: $(STAMP)
	$(BIN)/ruff check orthorect tests bench

clean:
	rm -rf $(VENV) $(DEMO) .pytest_cache
