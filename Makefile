# Set-up is implicit: every target that needs the tool creates .venv and installs into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test fuzz bench lint samples clean blender-compat

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,dask]'
# The console script holds SIGINT/SIGTERM/SIGHUP from before Python starts until the CLI's handlers
# run (sketchimo_cli/entry.py): a Ctrl-C in the interpreter's own start-up (site.py, 5-20 ms)
# printed a traceback. Through env --block-signal (GNU coreutils 8.31+); where env lacks it
# or the interpreter line is not a plain path, the script starts Python directly.
	@line=$$(head -n 1 $(BIN)/sketchimo); env=$$(command -v env); \
	case "$$line" in *block-signal*|*" "*) ;; "#!/"*) \
	  if $$env --block-signal=INT,TERM,HUP true 2>/dev/null && [ $${#line} -lt 200 ]; then \
	    sed -i "1s|^#!|#!$$env -S --block-signal=INT,TERM,HUP |" $(BIN)/sketchimo; fi;; esac
# bytecode now, as pip does for an installed package: with PYTHONDONTWRITEBYTECODE set
# (common in containers) every run would compile the package from source (~80 ms)
	$(BIN)/python -m compileall -q sketchimo_cli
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

# The Blender add-on and the BVH checks in Blender 4.x: one venv per PyPI bpy module (Python
# 3.11; each wheel is a few hundred MB, so not part of `make test`), outside the repository,
# then the Blender tests with SKETCHIMO_BPY_PYTHONS naming them (and `blender` on PATH too).
BPY_VERSIONS ?= 4.2.23 4.3.0 4.4.0 4.5.17 5.0.1
BPY_ROOT ?= $(abspath ..)/bpyenv
BPY_PY ?= python3.11
BPY_PYTHONS := $(subst $(eval) ,:,$(foreach v,$(BPY_VERSIONS),$(BPY_ROOT)/$(v)/bin/python))
blender-compat: $(STAMP)
	for v in $(BPY_VERSIONS); do \
		test -f $(BPY_ROOT)/$$v/.bpy-installed && continue; \
		$(BPY_PY) -m venv $(BPY_ROOT)/$$v && \
		$(BPY_ROOT)/$$v/bin/python -m pip install --quiet "bpy==$$v" && \
		touch $(BPY_ROOT)/$$v/.bpy-installed || exit 1; \
	done
	SKETCHIMO_BPY_PYTHONS="$(BPY_PYTHONS)" $(BIN)/python -m pytest -q -rs \
		tests/test_capture_blender.py tests/test_blender_reference.py

bench: $(STAMP)
	$(BIN)/python bench/run.py

lint: $(STAMP)
	$(BIN)/ruff check .

samples: $(STAMP)
	$(BIN)/python sample_motions/generate.py

clean:
	rm -rf $(VENV) build *.egg-info
