# pre-commit hooks call the make targets, so a commit checks what CI checks.
# `pip install pre-commit && pre-commit install` once per clone.
repos:
  - repo: local
    hooks:
      - id: format
        name: cargo fmt --check, ruff format --check
        entry: make format-check
        language: system
        pass_filenames: false
      - id: lint
        name: make lint (clippy, ruff, stubtest)
        entry: make lint
        language: system
        pass_filenames: false
      - id: doc
        name: make doc (cargo doc, warnings as errors)
        entry: make doc
        language: system
        pass_filenames: false
        files: '\.rs$'
