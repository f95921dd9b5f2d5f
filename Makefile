# rrrvib: `make pipeline` runs everything on the default config, `make test` runs the tests.
# Both create the virtualenv .venv and install the package first if needed.

PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
CONFIG  ?= configs/default.toml
RUN     ?= runs/$(basename $(notdir $(CONFIG)))
RRRVIB  := $(BIN)/rrrvib
INSTALLED := $(VENV)/.installed
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

.PHONY: install pipeline quick test bench golden clean help
# A stage that fails (e.g. validate finding a requirement not met) leaves no target behind,
# so the next `make pipeline` runs it again instead of reporting success.
.DELETE_ON_ERROR:

help:
	@echo "make pipeline  install and run excite -> identify -> synth -> validate on $(CONFIG) into $(RUN)/"
	@echo "make quick     the same on configs/quick.toml (short records)"
	@echo "make test      install and run the test suite"
	@echo "make bench     time every stage and LMI vs Riccati H-infinity; writes bench/results.json"
	@echo "make golden    regenerate the golden results in data/ from the stored dataset"

$(INSTALLED): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@# byte-compile the editable source once (environments with PYTHONDONTWRITEBYTECODE
	@# would otherwise compile it on every command)
	$(BIN)/python -m compileall -q rrrvib
	@touch $@

install: $(INSTALLED)

# Per-stage config stamps: rewritten only when the sections a stage reads change.
ifneq ($(filter pipeline quick $(RUN)/%,$(MAKECMDGOALS)),)
_stamps := $(shell $(PY) -m rrrvib.pipeline stamps $(CONFIG) $(RUN))
endif

pipeline: $(RUN)/validate.h5

quick:
	$(MAKE) pipeline CONFIG=configs/quick.toml

$(RUN)/excite.h5: $(RUN)/.config-excite.json | $(INSTALLED)
	$(RRRVIB) excite -c $(CONFIG) -o $@ --force

$(RUN)/ident.h5: $(RUN)/excite.h5 $(RUN)/.config-identify.json | $(INSTALLED)
	$(RRRVIB) identify $< -c $(CONFIG) -o $@ --force

$(RUN)/synth.h5: $(RUN)/ident.h5 $(RUN)/.config-synth.json | $(INSTALLED)
	$(RRRVIB) synth $< -c $(CONFIG) -o $@ --force

$(RUN)/validate.h5: $(RUN)/synth.h5 $(RUN)/.config-validate.json | $(INSTALLED)
	$(RRRVIB) validate $< -c $(CONFIG) -o $@ --force

test: $(INSTALLED)
	$(BIN)/python -m pytest -q

bench: $(INSTALLED)
	$(BIN)/python bench/run_all.py

golden: $(INSTALLED)
	$(BIN)/python tools/golden.py --write

clean:
	rm -rf runs
