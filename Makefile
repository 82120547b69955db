# hystcomp developer targets. `make help` lists them.
PY ?= python
CC ?= cc
TARGET := $(or $(CARGO_TARGET_DIR),target)
RUN ?= 1

.PHONY: help build dev test lint fmt docs bench perf-docs bench-rust header capi examples soak fuzz corpus clean

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-10s %s\n", $$1, $$2}'

build: ## build and install hystcomp (Rust core + Python package) into the active environment
	$(PY) -m pip install ".[test]"

dev: ## editable install for development (rebuild after Rust changes)
	$(PY) -m pip install -e ".[test]"

test: ## run every test: Python, the Rust suite, fmt, clippy and ruff (same as `pytest`)
	$(PY) -m pytest

lint: ## cargo fmt --check, clippy -D warnings, ruff
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	ruff check python tests benchmarks
	ruff format --check python tests benchmarks

fmt: ## format Rust and Python sources
	cargo fmt --all
	ruff format python tests benchmarks
	ruff check --fix python tests benchmarks

docs: ## build the documentation site (guides and API reference) into docs/_build/html; warnings are errors
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

bench: ## benchmark suite: throughput vs streaming/numpy/numba/python-control, C step latency (docs/performance.md)
	OPENBLAS_NUM_THREADS=1 $(PY) benchmarks/suite.py

perf-docs: ## run the suite into benchmarks/results/latest.json, then write docs/performance.md's tables from it (RUN=0: render only)
ifneq ($(RUN),0)
	OPENBLAS_NUM_THREADS=1 $(PY) benchmarks/suite.py --json benchmarks/results/latest.json
endif
	$(PY) benchmarks/perf_docs.py

bench-rust: ## criterion benchmarks of the Rust core
	cargo bench -p hystcomp --bench operators

soak: ## long runs: 10^8 samples through every operator and the loop, memory measured (docs/reliability.md)
	$(PY) benchmarks/soak.py

fuzz: ## the model-file fuzzers and property tests with 10x their test-suite budget
	HYPOTHESIS_PROFILE=explore HYSTCOMP_FUZZ_EXAMPLES=25000 HYSTCOMP_DIFF_EXAMPLES=6000 \
	  HYSTCOMP_PROPERTY_EXAMPLES=1500 \
	  $(PY) -m pytest -q tests/io/test_model_files.py tests/capi/test_capi_loader_differential.py tests/project/test_api_properties.py

corpus: ## regenerate tests/corpus/model_files (valid seeds and hostile cases)
	$(PY) tests/corpus/generate.py

capi: ## build the C library (static and shared, release) for crates/hystcomp-capi/include/hystcomp.h
	cargo build --release -p hystcomp-capi

examples: capi ## build the C examples into $(CARGO_TARGET_DIR)/c (default target/c)
	mkdir -p $(TARGET)/c
	$(CC) -std=c99 -O2 -Wall -Wextra -Icrates/hystcomp-capi/include examples/c/compensate.c $(TARGET)/release/libhystcomp_capi.a -lpthread -ldl -lm -o $(TARGET)/c/compensate
	$(CC) -std=c99 -O2 -Wall -Wextra -Icrates/hystcomp-capi/include examples/c/bench_step.c $(TARGET)/release/libhystcomp_capi.a -lpthread -ldl -lm -o $(TARGET)/c/bench_step
	$(CC) -std=c99 -O2 -Wall -Wextra -Icrates/hystcomp-capi/include examples/c/realtime_loop.c $(TARGET)/release/libhystcomp_capi.a -lpthread -ldl -lm -o $(TARGET)/c/realtime_loop
	$(CC) -std=c99 -O2 -Wall -Wextra -Icrates/hystcomp-capi/include examples/c/realtime_loop_mimo.c $(TARGET)/release/libhystcomp_capi.a -lpthread -ldl -lm -o $(TARGET)/c/realtime_loop_mimo

header: ## regenerate the committed C header with cbindgen
	cargo test -p hystcomp-capi --test header -- --ignored regenerate

clean: ## remove build products
	cargo clean
	rm -rf build dist .pytest_cache .ruff_cache .hypothesis .mypy_cache docs/_build
