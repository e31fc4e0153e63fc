# Wheels (abi3: one per platform serves CPython 3.10 and later), the sdist
# and the crate. Every run builds and tests them all; a tag v* then publishes
# the wheels and the sdist to PyPI (trusted publishing: the PyPI project trusts
# this workflow and the `pypi` environment, no token) and the crate to
# crates.io (the CARGO_REGISTRY_TOKEN secret of the `crates-io` environment).
name: Release

on:
  push:
    tags: ["v*"]
  pull_request:
    paths:
      - .github/workflows/release.yml
      - pyproject.toml
      - Cargo.toml
      - Cargo.lock
  workflow_dispatch:

permissions:
  contents: read

jobs:
  pythons:
    name: Tested CPython versions
    runs-on: ubuntu-latest
    outputs:
      versions: ${{ steps.list.outputs.versions }}
    steps:
      - uses: actions/checkout@v6
      - id: list
        run: echo "versions=$(python3 scripts/pythons.py --json)" >> "$GITHUB_OUTPUT"

  wheels:
    name: Wheel ${{ matrix.platform.name }}
    runs-on: ${{ matrix.platform.runner }}
    strategy:
      fail-fast: false
      matrix:
        platform:
          - { name: linux-x86_64, runner: ubuntu-latest, target: x86_64 }
          - { name: linux-aarch64, runner: ubuntu-24.04-arm, target: aarch64 }
          - { name: macos-x86_64, runner: macos-15-intel, target: x86_64 }
          - { name: macos-arm64, runner: macos-latest, target: aarch64 }
          - { name: windows-x64, runner: windows-latest, target: x64 }
    steps:
      - uses: actions/checkout@v6
      - uses: actions/setup-python@v6
        with:
          python-version: "3.12"
      - name: Build the wheel
        uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.platform.target }}
          # manylinux_2_28 containers (quay.io/pypa) on Linux; ignored elsewhere.
          manylinux: "2_28"
          args: --release --locked --out dist
      - name: Check its name, contents and platform tag
        shell: bash
        run: |
          python -m pip install pytest
          if [ "$RUNNER_OS" = Linux ]; then python -m pip install auditwheel; fi
          wheel=$(ls dist/ptseg_rs-*-abi3-*.whl)
          echo "$wheel"
          PTSEG_WHEEL="$wheel" python -m pytest -v -p no:cacheprovider tests/python/test_wheel.py \
            -k "name or contents or auditwheel"
      - uses: actions/upload-artifact@v6
        with:
          name: wheels-${{ matrix.platform.name }}
          path: dist/*.whl
          if-no-files-found: error

  test:
    name: Test ${{ matrix.platform.name }} CPython ${{ matrix.python }}
    needs: [pythons, wheels]
    runs-on: ${{ matrix.platform.runner }}
    strategy:
      fail-fast: false
      matrix:
        python: ${{ fromJSON(needs.pythons.outputs.versions) }}
        platform:
          - { name: linux-x86_64, runner: ubuntu-latest }
          - { name: linux-aarch64, runner: ubuntu-24.04-arm }
          - { name: macos-x86_64, runner: macos-15-intel }
          - { name: macos-arm64, runner: macos-latest }
          - { name: windows-x64, runner: windows-latest }
    steps:
      - uses: actions/checkout@v6
      - uses: actions/setup-python@v6
        with:
          python-version: ${{ matrix.python }}
      - uses: actions/download-artifact@v7
        with:
          name: wheels-${{ matrix.platform.name }}
          path: dist
      - name: Install the wheel (numpy and onnxruntime from PyPI)
        shell: bash
        run: python -m pip install dist/ptseg_rs-*.whl
      - name: Segment with the embedded models
        shell: bash
        # From outside the checkout, so the installed package is imported.
        working-directory: ${{ runner.temp }}
        run: |
          python "$GITHUB_WORKSPACE/tests/python/wheel_smoke.py"
          ptseg --help

  sdist:
    name: Source distribution
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v6
      - name: Build the sdist
        uses: PyO3/maturin-action@v1
        with:
          command: sdist
          args: --out dist
      - uses: actions/upload-artifact@v6
        with:
          name: wheels-sdist
          path: dist/*.tar.gz
          if-no-files-found: error

  test-sdist:
    name: Test the sdist
    needs: sdist
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v6
      - uses: actions/setup-python@v6
        with:
          python-version: "3.12"
      - uses: dtolnay/rust-toolchain@stable
      - uses: actions/download-artifact@v7
        with:
          name: wheels-sdist
          path: dist
      - name: pip builds and installs it (a release build of the crate)
        run: python -m pip install dist/ptseg_rs-*.tar.gz
      - name: Segment with the embedded models
        working-directory: ${{ runner.temp }}
        run: python "$GITHUB_WORKSPACE/tests/python/wheel_smoke.py"

  crate:
    name: Crate
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v6
      - uses: dtolnay/rust-toolchain@stable
      - name: The tag is the crate's version
        if: startsWith(github.ref, 'refs/tags/v')
        run: |
          version=$(cargo metadata --format-version 1 --no-deps --locked \
            | python3 -c 'import json, sys; print(json.load(sys.stdin)["packages"][0]["version"])')
          test "v$version" = "$GITHUB_REF_NAME" || { echo "tag $GITHUB_REF_NAME, crate $version" >&2; exit 1; }
      - name: Package list and cargo publish --dry-run
        run: make check-crate

  publish-pypi:
    name: Publish to PyPI
    if: startsWith(github.ref, 'refs/tags/v')
    needs: [test, test-sdist, crate]
    runs-on: ubuntu-latest
    environment:
      name: pypi
      url: https://pypi.org/project/ptseg-rs/
    permissions:
      id-token: write
    steps:
      - uses: actions/download-artifact@v7
        with:
          pattern: wheels-*
          merge-multiple: true
          path: dist
      - run: ls -l dist
      - uses: pypa/gh-action-pypi-publish@release/v1
        with:
          packages-dir: dist

  publish-crate:
    name: Publish to crates.io
    if: startsWith(github.ref, 'refs/tags/v')
    needs: publish-pypi
    runs-on: ubuntu-latest
    environment:
      name: crates-io
      url: https://crates.io/crates/ptseg-rs
    steps:
      - uses: actions/checkout@v6
      - uses: dtolnay/rust-toolchain@stable
      - run: cargo publish --locked
        env:
          CARGO_REGISTRY_TOKEN: ${{ secrets.CARGO_REGISTRY_TOKEN }}
