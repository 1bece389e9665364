# Two commands do all set-up and work on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO   := demo-out

.PHONY: demo test lint clean mutation

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[dev]'
	touch $(STAMP)

# The main job on the built-in simulated scene: simulate a ZY-3 nadir scene, orthorectify it with
# the true model, compare the ortho with the reference texture, write the ortho and a report.
demo: $(STAMP)
	$(BIN)/orthorect simulate $(DEMO) --sensor zy3-nadir --seed 1 --lines 1024 --samples 1024
	$(BIN)/orthorect info $(DEMO)/truth.json
	$(BIN)/orthorect locate $(DEMO)/truth.json --to ground --corners --dem $(DEMO)/dem.tif
	$(BIN)/orthorect ortho $(DEMO)/image.tif --model $(DEMO)/truth.json --dem $(DEMO)/dem.tif \
		--out $(DEMO)/ortho.tif --report $(DEMO)/ortho-report.json --overwrite
	$(BIN)/orthorect compare $(DEMO)/ortho.tif $(DEMO)/texture.tif \
		--report $(DEMO)/accuracy-report.json --overwrite
	@echo "ortho: $(DEMO)/ortho.tif  reports: $(DEMO)/ortho-report.json $(DEMO)/accuracy-report.json"

test: $(STAMP)
	$(BIN)/ruff check orthorect tests bench
	$(BIN)/pytest -q

lint: $(STAMP)
	$(BIN)/ruff check orthorect tests bench

# Mutation score of model/, engine/, rpc/, refine/ and the grid planner (not part of `make test`:
# ~15-25 min on 2 cores): a sample of each package's mutants against its fast test selection,
# in a scratch copy; the table and the survivors' diffs in mutation-out/ (docs/mutation.md).
MUTATION_ARGS ?= --sample 30
mutation: $(STAMP)
	mkdir -p mutation-out
	nice -n 19 $(BIN)/python bench/mutation.py $(MUTATION_ARGS) --show \
		--out mutation-out/results.json | tee mutation-out/report.txt

clean:
	rm -rf $(VENV) $(DEMO) .pytest_cache
