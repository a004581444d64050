# Set-up is implicit: every target that needs the tool creates .venv and installs into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test fuzz bench lint samples clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,dask]'
	touch $(STAMP)

DEMO := out/demo

demo: $(STAMP)
	mkdir -p $(DEMO)
	$(BIN)/sketchimo edit sample_motions/wave.bvh stroke_specs/examples/wave_hand_raise.yaml \
		-o $(DEMO)/wave_edited.bvh --report $(DEMO)/wave_report.json \
		--html $(DEMO)/wave_report.html --overwrite
	@echo "edited clip: $(DEMO)/wave_edited.bvh"
	@echo "report:      $(DEMO)/wave_report.json"
	@echo "open in a browser: $(abspath $(DEMO)/wave_report.html)"

test: $(STAMP)
	$(BIN)/python -m pytest -q

# The hypothesis properties of tests/test_fuzz.py with many more examples (make test runs 25).
FUZZ_EXAMPLES ?= 2000
fuzz: $(STAMP)
	SKETCHIMO_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest -q tests/test_fuzz.py

bench: $(STAMP)
	$(BIN)/python bench/run.py

lint: $(STAMP)
	$(BIN)/ruff check .

samples: $(STAMP)
	$(BIN)/python sample_motions/generate.py

clean:
	rm -rf $(VENV) build *.egg-info
