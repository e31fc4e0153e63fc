# What .ci/run does on the project's own machines, on pushes and pull
# requests: the whole suite (`make test`, which includes the wheel in a fresh
# venv per tested CPython), the linters (`make lint`) and the crate's package
# check (`make check-crate`). Tests on real KITTI frames skip here: the
# frames are never part of the repository.
name: CI

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: ci-${{ github.ref }}
  cancel-in-progress: true

jobs:
  test:
    name: make test
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v6
      - name: Tested CPython versions (pyproject.toml's classifiers)
        id: pythons
        run: |
          {
            echo "versions<<EOF"
            python3 scripts/pythons.py
            echo "EOF"
          } >> "$GITHUB_OUTPUT"
      - uses: actions/setup-python@v6
        with:
          # Each on PATH as python3.X for tests/python/test_wheel.py.
          python-version: ${{ steps.pythons.outputs.versions }}
      - uses: actions/setup-python@v6
        with:
          # The interpreter of .venv, as on the project's machines.
          python-version: "3.11"
      - uses: dtolnay/rust-toolchain@stable
      - run: bash .ci/run

  lint:
    name: make lint
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v6
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - name: shellcheck for actionlint's checks of run scripts
        run: sudo apt-get install -y -qq shellcheck
      - run: make lint

  crate:
    name: make check-crate
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v6
      - uses: dtolnay/rust-toolchain@stable
      - run: make check-crate
