"""The package imports, exposes its version and its exception tree."""

from __future__ import annotations

import ptseg_rs


def test_version_and_exports() -> None:
    assert ptseg_rs.__version__.count(".") == 2
    for name in ptseg_rs.__all__:
        assert hasattr(ptseg_rs, name), name


def test_exception_tree() -> None:
    assert issubclass(ptseg_rs.ParseError, ptseg_rs.PtsegError)
    assert issubclass(ptseg_rs.NonFiniteError, ptseg_rs.InvalidArgumentError)
    assert issubclass(ptseg_rs.PtsegError, Exception)


def test_threads() -> None:
    assert ptseg_rs.num_threads() >= 1
