# hystcomp developer targets. `make help` lists them.
CARGO_TARGET_DIR ?= $(CURDIR)/target
export CARGO_TARGET_DIR
PYTHON ?= python
CC ?= cc
CAPI_INCLUDE := crates/hystcomp-capi/include
CAPI_LIB := $(CARGO_TARGET_DIR)/release/libhystcomp_capi.a
C_LIBS := -lpthread -ldl -lm

.PHONY: help build test lint header capi examples bench bench-rust

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

build: ## build and install the Python package (Rust core included) in the active environment
	$(PYTHON) -m pip install -e .

test: ## run the Rust and Python test suites
	cargo test --workspace
	$(PYTHON) -m pytest

lint: ## cargo fmt --check, clippy with warnings as errors, ruff
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(PYTHON) -m ruff check python tests

header: ## regenerate the committed C header crates/hystcomp-capi/include/hystcomp.h
	HYSTCOMP_BLESS_HEADER=1 cargo test -q -p hystcomp-capi --test header

capi: ## build the C library (static and shared) in release mode
	cargo build --release -p hystcomp-capi

examples: capi ## build the C examples into $(CARGO_TARGET_DIR)/c
	mkdir -p $(CARGO_TARGET_DIR)/c
	$(CC) -std=c99 -O2 -Wall -Wextra -I$(CAPI_INCLUDE) examples/c/compensate.c $(CAPI_LIB) $(C_LIBS) -o $(CARGO_TARGET_DIR)/c/compensate
	$(CC) -std=c99 -O2 -Wall -Wextra -I$(CAPI_INCLUDE) examples/c/bench_step.c $(CAPI_LIB) $(C_LIBS) -o $(CARGO_TARGET_DIR)/c/bench_step

bench: ## the benchmark suite: throughput table, ratios to numpy/numba/python-control, C step latency
	$(PYTHON) -m hystcomp.bench

bench-rust: ## criterion benchmarks of the Rust core
	cargo bench -p hystcomp --bench operators
