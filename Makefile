# One entry point for the dev loop; CI (.ci/run) calls `make test`.
PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
SHARED ?= ../shared

.PHONY: all install install-test demo test test-rust test-python lint format bench bench-python clean

all: format lint test

$(VPY):
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip

# The wheel as users get it (release build through maturin).
install: $(VPY)
	$(VPY) -m pip install --quiet .

install-test: $(VPY)
	$(VPY) -m pip install --quiet ".[test]"

demo: install
	$(VENV)/bin/ptseg demo

test: test-rust test-python

test-rust:
	cargo test

test-python: install-test
	$(VPY) -m pytest -q

lint: install-test
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --all-targets --features python -- -D warnings
	$(VPY) -m ruff check python tests benches training
	$(VPY) -m ruff format --check python tests benches training
	$(VPY) -m mypy.stubtest --ignore-positional-only --ignore-disjoint-bases \
		--allowlist python/stubtest-allowlist.txt ptseg_rs._ptseg_rs

format:
	cargo fmt
	$(VPY) -m ruff format python tests benches training

bench:
	cargo bench

# The peers live in their own environment: open3d brings packages (dash)
# whose pytest plugin breaks the test suite's warning policy.
BENCH_VENV ?= .venv-bench
bench-python:
	test -x $(BENCH_VENV)/bin/python || $(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install --quiet ".[bench]"
	@ldconfig -p | grep -q libusb-1.0 || echo "note: open3d needs libusb-1.0 (apt-get install libusb-1.0-0); it is skipped without it"
	$(BENCH_VENV)/bin/python benches/python/bench_hierarchy.py

clean:
	cargo clean
	rm -rf $(VENV)
