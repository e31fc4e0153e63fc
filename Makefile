# One entry point for the dev loop; CI (.ci/run) calls `make lint doc test`.
PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
SHARED ?= ../shared
MATURIN := "maturin>=1.9,<2"

.PHONY: all install install-test dev demo test test-rust test-onnx test-python test-training test-slow test-wheel test-sdist \
	install-training lint lint-rust lint-python lint-workflows msrv doc docs format format-check bench bench-python bench-scan \
	bench-model dist-tools wheel sdist check-crate fuzz test-open3d clean

all: format lint test

$(VPY):
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip

# The package as users get it (a release build through maturin).
install: $(VPY)
	$(VPY) -m pip install --quiet .

install-test: $(VPY)
	$(VPY) -m pip install --quiet ".[test]"

# The inner loop: an editable build (profile dev-python: optimised, no LTO,
# incremental) into .venv; Python edits need no rebuild, Rust edits a re-run.
dev: $(VPY)
	$(VPY) -m pip install --quiet $(MATURIN)
	@# The build is abi3 (_ptseg_rs.abi3.so); an older per-version build left
	@# in the tree would shadow it on import.
	rm -f python/ptseg_rs/_ptseg_rs.cpython-*.so
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --quiet --profile dev-python --extras test

demo: install
	$(VENV)/bin/ptseg demo

test: test-rust test-onnx test-python test-training test-wheel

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

lint: lint-rust lint-python lint-workflows msrv

lint-rust:
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --all-targets --features python -- -D warnings
	cargo clippy --all-targets --features onnx -- -D warnings

lint-python: dev
	$(VPY) -m ruff check python tests benches training scripts
	$(VPY) -m ruff format --check python tests benches training scripts
	$(VPY) -m mypy.stubtest --ignore-positional-only --ignore-disjoint-bases \
		--allowlist python/stubtest-allowlist.txt ptseg_rs._ptseg_rs
	$(VPY) scripts/docstrings.py --check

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

# A browsable API site in target/docs: the Python package (pdoc, from the
# run-time docstrings, which equal the stub's) and the crate (cargo doc),
# warnings as errors in both.
DOCS ?= target/docs
docs: dev doc
	$(VPY) -m pip install --quiet ".[docs]"
	rm -rf $(DOCS) && mkdir -p $(DOCS)
	$(VPY) -W error -m pdoc ptseg_rs ptseg_rs.stream ptseg_rs.models ptseg_rs.onnx ptseg_rs.view3d \
		--docformat google -o $(DOCS)/python
	cp -r target/doc $(DOCS)/rust
	printf '%s\n' '<!doctype html><meta charset="utf-8"><title>ptseg-rs API</title>' \
		'<h1>ptseg-rs</h1><ul><li><a href="python/ptseg_rs.html">Python package <code>ptseg_rs</code></a></li>' \
		'<li><a href="rust/ptseg_rs/index.html">Rust crate <code>ptseg_rs</code></a></li></ul>' > $(DOCS)/index.html
	@echo "API site: $(DOCS)/index.html"

# The crate's API docs, warnings as errors (broken or private links).
doc:
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --features onnx

# actionlint (pinned in requirements-dist.txt) on .github/workflows/; it runs
# shellcheck on the `run:` scripts when shellcheck is on PATH.
lint-workflows: dist-tools
	$(DIST_BIN)/actionlint -no-color

# rust-version in Cargo.toml against what the locked dependencies declare.
msrv:
	$(PYTHON) scripts/msrv.py --check

format:
	cargo fmt
	$(VPY) -m ruff format python tests benches training scripts

format-check:
	cargo fmt --check
	$(VPY) -m ruff format --check python tests benches training scripts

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

# segment_scan against the sweep peers, on the release wheel users get.
bench-scan:
	test -x $(BENCH_VENV)/bin/python || $(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install --quiet ".[bench]"
	$(BENCH_VENV)/bin/python benches/python/bench_scan.py

# Distribution: one abi3 wheel for every CPython >= 3.10, and the sdist,
# built with the pinned tools of requirements-dist.txt in $(DIST_VENV).
DIST_VENV ?= .venv-dist
DIST_BIN := $(abspath $(DIST_VENV))/bin
DIST ?= dist
# glibc >= 2.28: RHEL/Alma/Rocky 8, Debian 10, Ubuntu 20.04 and later.
MANYLINUX ?= manylinux_2_28
WHEEL := $(DIST)/ptseg_rs-*-abi3-*.whl
ifeq ($(shell uname -s),Linux)
WHEEL_ARGS ?= --zig --compatibility $(MANYLINUX)
endif

$(DIST_VENV)/.installed: requirements-dist.txt
	test -x $(DIST_VENV)/bin/python || $(PYTHON) -m venv $(DIST_VENV)
	$(DIST_VENV)/bin/python -m pip install --quiet -r requirements-dist.txt
	touch $@

dist-tools: $(DIST_VENV)/.installed

# zig (the ziglang package) links the extension against glibc 2.28's symbol
# versions, so the wheel needs no newer glibc than its tag says; maturin checks
# the symbols against the tag and auditwheel reports what it finds.
wheel: dist-tools
	rm -f $(DIST)/ptseg_rs-*.whl
	PATH="$(DIST_BIN):$$PATH" maturin build --release --locked $(WHEEL_ARGS) --out $(DIST)
	@if [ -n "$(WHEEL_ARGS)" ]; then echo "$(DIST_BIN)/auditwheel show" $(WHEEL); $(DIST_BIN)/auditwheel show $(WHEEL); fi

sdist: dist-tools
	rm -f $(DIST)/ptseg_rs-*.tar.gz
	$(DIST_BIN)/maturin sdist --out $(DIST)

# The wheel in a fresh venv per supported CPython (tests/python/test_wheel.py).
test-wheel: wheel dev
	PTSEG_WHEEL="$$(ls $(WHEEL))" PTSEG_AUDITWHEEL="$(DIST_BIN)/auditwheel" \
		$(VPY) -m pytest -v -s -p no:cacheprovider tests/python/test_wheel.py

# pip building the sdist from the file in a fresh venv (a full release build
# of the crate, several minutes: not part of `make test`), then the smoke test.
SDIST_VENV ?= $(DIST)/.venv-sdist
test-sdist: sdist
	rm -rf $(SDIST_VENV)
	$(PYTHON) -m venv $(SDIST_VENV)
	start=$$(date +%s); $(SDIST_VENV)/bin/python -m pip install --quiet --no-cache-dir $(DIST)/ptseg_rs-*.tar.gz && \
		echo "sdist built and installed in $$(( $$(date +%s) - start )) s"
	cd $(DIST) && $(abspath $(SDIST_VENV))/bin/python $(abspath tests/python/wheel_smoke.py)

# The crate as crates.io gets it: sources, README and licences only.
check-crate:
	mkdir -p target && cargo package --list --locked > target/package-list.txt
	@# Only the two models the onnx feature builds in may come from python/.
	@if grep -vxE 'python/ptseg_rs/models/(default|sweep)\.onnx' target/package-list.txt | \
		grep -E '^(python|training|tests|benches|examples|scripts|\.ci|\.github)/|\.onnx$$|^pyproject'; then \
		echo "the crate would ship the files above" >&2; exit 1; fi
	cargo publish --dry-run --locked

clean:
	cargo clean
	rm -rf $(VENV) $(DIST_VENV) $(DIST)
