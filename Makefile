# One entry point for the dev loop; CI (.ci/run) calls `make lint doc test`.
PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
SHARED ?= ../shared
MATURIN := "maturin>=1.9,<2"

.PHONY: all install install-test dev demo test test-rust test-onnx test-python test-training test-slow install-training \
	lint lint-rust lint-python doc format format-check bench bench-python bench-model clean

all: format lint test

$(VPY):
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip

# The wheel as users get it (release build through maturin).
install: $(VPY)
	$(VPY) -m pip install --quiet .

install-test: $(VPY)
	$(VPY) -m pip install --quiet ".[test]"

# The inner loop: an editable build (profile dev-python: optimised, no LTO,
# incremental) into .venv; Python edits need no rebuild, Rust edits a re-run.
dev: $(VPY)
	$(VPY) -m pip install --quiet $(MATURIN)
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --quiet --profile dev-python --extras test

demo: install
	$(VENV)/bin/ptseg demo

test: test-rust test-onnx test-python test-training

test-rust:
	cargo test

# The ONNX scorer's tests (feature onnx) run ONNX Runtime: they find the
# library of .venv's onnxruntime, which `make dev` installs.
test-onnx: dev
	cargo test --features onnx --test rust -- onnx

test-python: dev
	$(VPY) -m pytest -q

# The randomised oracle checks and the large-cloud tests marked #[ignore]
# (minutes, in release).
test-slow:
	cargo test --release -- --ignored --test-threads 1

# The training package (torch from PyPI, ~3.5 min and ~5 GB the first time)
# into the same venv; its tests train, export and segment with a tiny model.
install-training: dev
	$(VPY) -m pip install --quiet -e "training/[test]"

test-training: install-training
	cd training && ../$(VPY) -m pytest -q tests

lint: lint-rust lint-python

lint-rust:
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --all-targets --features python -- -D warnings
	cargo clippy --all-targets --features onnx -- -D warnings

lint-python: dev
	$(VPY) -m ruff check python tests benches training
	$(VPY) -m ruff format --check python tests benches training
	$(VPY) -m mypy.stubtest --ignore-positional-only --ignore-disjoint-bases \
		--allowlist python/stubtest-allowlist.txt ptseg_rs._ptseg_rs

# The crate's API docs, warnings as errors (broken or private links).
doc:
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --features onnx

format:
	cargo fmt
	$(VPY) -m ruff format python tests benches training

format-check:
	cargo fmt --check
	$(VPY) -m ruff format --check python tests benches training

bench:
	cargo bench

# Default model: end-to-end time per real frame, split by stage.
bench-model: install-test
	$(VPY) benches/python/bench_model.py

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
