# hystcomp developer targets. `make help` lists them.
PY ?= python

.PHONY: help build dev test lint fmt bench header clean

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-8s %s\n", $$1, $$2}'

build: ## build and install hystcomp (Rust core + Python package) into the active environment
	$(PY) -m pip install ".[test]"

dev: ## editable install for development (rebuild after Rust changes)
	$(PY) -m pip install -e ".[test]"

test: ## run every test: Python, the Rust suite, fmt, clippy and ruff (same as `pytest`)
	$(PY) -m pytest

lint: ## cargo fmt --check, clippy -D warnings, ruff
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	ruff check python tests
	ruff format --check python tests

fmt: ## format Rust and Python sources
	cargo fmt --all
	ruff format python tests
	ruff check --fix python tests

bench: ## benchmark suite: throughput table against numpy baselines (docs/performance.md)
	$(PY) -m hystcomp.bench

header: ## regenerate the committed C header with cbindgen
	cargo test -p hystcomp-capi --test header -- --ignored regenerate

clean: ## remove build products
	cargo clean
	rm -rf build dist .pytest_cache .ruff_cache .hypothesis
