# One entry point for the dev loop; CI (.ci/run) calls `make lint doc test`.
PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
SHARED ?= ../shared
MATURIN := "maturin>=1.9,<2"

.PHONY: all install install-test dev demo test test-rust test-python test-training test-slow install-training \
	lint lint-rust lint-python doc format bench bench-python bench-model fuzz test-open3d clean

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

test: test-rust test-python test-training

test-rust:
	cargo test

test-python: dev
	$(VPY) -m pytest -q

# The randomised oracle checks and the large-cloud tests marked #[ignore]
# (minutes, in release).
test-slow:
	cargo test --release -- --ignored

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

lint-python: dev
	$(VPY) -m ruff check python tests benches training
	$(VPY) -m ruff format --check python tests benches training
	$(VPY) -m mypy.stubtest --ignore-positional-only --ignore-disjoint-bases \
		--allowlist python/stubtest-allowlist.txt ptseg_rs._ptseg_rs

# Every file reader on 10,000 seeded mutants per format (bit flips, byte
# sets, truncation, chunk duplication, header counts set to 0, huge or
# negative), each in a worker under a 2 GiB address-space limit and a
# timeout; `make test` runs 300 per format (tests/python/test_fuzz.py).
# FUZZ_ARGS="--seed 1 --save fuzz-out" varies the run and keeps bad mutants.
FUZZ_MUTANTS ?= 10000
fuzz: dev
	$(VPY) tests/fuzz/fuzz_readers.py --per-format $(FUZZ_MUTANTS) $(FUZZ_ARGS)

# Open3D reading our labelled PCD/PLY (tests/python/test_open3d.py, which
# skips elsewhere): its own venv, as open3d is ~400 MB and its dash plugin
# breaks the suite's warning policy; it needs libusb-1.0 at import.
O3D_VENV ?= .venv-open3d
test-open3d:
	test -x $(O3D_VENV)/bin/python || $(PYTHON) -m venv $(O3D_VENV)
	$(O3D_VENV)/bin/python -m pip install --quiet --upgrade pip $(MATURIN) "open3d>=0.17" "pytest>=7"
	@ldconfig -p | grep -q libusb-1.0 || echo "note: open3d needs libusb-1.0 (apt-get install libusb-1.0-0); the tests skip without it"
	VIRTUAL_ENV=$(abspath $(O3D_VENV)) $(O3D_VENV)/bin/maturin develop --quiet --profile dev-python
	$(O3D_VENV)/bin/python -m pytest -q -p no:dash -p no:cacheprovider tests/python/test_open3d.py

# The crate's API docs, warnings as errors (broken or private links).
doc:
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps

format:
	cargo fmt
	$(VPY) -m ruff format python tests benches training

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
