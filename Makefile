# The two set-up commands: `make run` (the main job) and `make test` (the tests). Both create
# .venv/ when it is missing, install the project into it, and make sure the system GL libraries
# the GL cross-check needs are there.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run test test-cpus mutate bench load fuzz accuracy lint system-deps clean

run: $(STAMP) system-deps
	$(PY) -m vpasm.cli.mainjob

test: $(STAMP) system-deps
	$(PY) -m pytest -q

bench: $(STAMP) system-deps
	@mkdir -p out
	$(PY) -m pytest -q -s -p no:cacheprovider --benchmark-enable --benchmark-only --benchmark-columns=median,iqr,rounds --benchmark-sort=name --benchmark-json=out/bench.json tests/bench/bench_lighting.py
	$(PY) tests/bench/summary.py out/bench.json
	$(PY) tests/bench/interleaved.py
	$(PY) tests/bench/interleaved.py
	$(PY) -m pytest -q -s -p no:cacheprovider --benchmark-enable --benchmark-only --benchmark-columns=median,iqr,rounds tests/bench/bench_serve.py
	$(PY) -m pytest -q -s -p no:cacheprovider --benchmark-enable --benchmark-only --benchmark-columns=median,iqr,rounds --benchmark-sort=name tests/bench/bench_check.py

# A class on one server (tests/bench/load.py): vpasm serve under 30 clients rendering at depth
# 6-7 and 10 students on the cheap routes for 20 s, then 20 abandoned heavy renders; per route
# p50/p95/p99, errors, throughput and the server's peak RSS. LOAD_ARGS="--renderers 60 ..."
LOAD_ARGS ?=
load: $(STAMP) system-deps
	$(PY) tests/bench/load.py $(LOAD_ARGS)

# The numerics tests again as numba compiles for other CPUs: "generic" (x86-64 without AVX)
# and "haswell" (AVX2, no AVX-512), what a user's machine may be (issue 27 item 11 failed only
# there). The files that test the policies' bits, fmath and the compiled tier (about 2 CPU
# minutes a CPU name, kernels compiled cold; the conformance vectors, five more minutes each,
# stay in the native run); CI runs this.
NUMERICS_TESTS ?= tests/test_fmath.py tests/test_numerics.py tests/test_fused.py \
	tests/test_hardening2_num_item06.py tests/test_lit_wide.py
CPU_NAMES ?= generic haswell
test-cpus: $(STAMP)
	@for cpu in $(CPU_NAMES); do \
	    echo "== NUMBA_CPU_NAME=$$cpu"; \
	    NUMBA_CPU_NAME=$$cpu $(PY) -m pytest -q -p no:cacheprovider $(NUMERICS_TESTS) || exit 1; \
	done

# Mutation testing (cosmic-ray) of the core: each module with the tests that cover it, a seeded
# sample of MUTANTS mutants a module (0: all), survivors listed with their diffs; a surviving
# mutant is a missing test, or an equivalent one (say which in the issue). Minutes per module.
MUTANTS ?= 20
mutate: $(STAMP)
	$(PY) tests/mutate.py --mutants $(MUTANTS) $(MUTATE_ARGS)

# The assembler's fuzz targets (tests/test_fuzz.py) for FUZZ_EXAMPLES inputs in all, with
# hypothesis' count of the inputs each target ran (about half an hour for the million).
FUZZ_EXAMPLES ?= 1000000
fuzz: $(STAMP)
	VPASM_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q -p no:cacheprovider --hypothesis-show-statistics tests/test_fuzz.py

# vpasm.sim.fmath's accuracy: exhaustive over float32, sampled over float64 (minutes; not in CI).
accuracy: $(STAMP)
	$(PY) tests/bench/accuracy.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

system-deps:
	@sh .ci/system-deps.sh

# The system packages first: pip builds nv2a-debug's C emulator with them.
$(STAMP): pyproject.toml | system-deps
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,dask]'
	@touch $(STAMP)

clean:
	rm -rf $(VENV) out .pytest_cache .benchmarks .hypothesis
