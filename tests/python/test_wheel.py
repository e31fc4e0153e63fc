"""The built wheel as a user gets it: its name, contents and platform tag, and
a fresh venv per supported CPython that installs it from the file (numpy and
onnxruntime from PyPI, through pip's cache) and segments with it.

`make test-wheel` builds the wheel (`make wheel`) and runs this module with
``PTSEG_WHEEL`` set to it and ``PTSEG_AUDITWHEEL`` to the pinned auditwheel;
without ``PTSEG_WHEEL`` every test here is skipped. The CPython versions are
the ``Programming Language :: Python :: 3.x`` classifiers of pyproject.toml
(the one list, read by scripts/pythons.py); a version with no interpreter on this machine is skipped,
saying so, except under CI when none at all is found.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SMOKE = Path(__file__).with_name("wheel_smoke.py")
WHEEL = os.environ.get("PTSEG_WHEEL")

pytestmark = pytest.mark.skipif(not WHEEL, reason="PTSEG_WHEEL not set (`make test-wheel` builds and tests the wheel)")


def _load_versions() -> list[str]:
    spec = importlib.util.spec_from_file_location("pythons", ROOT / "scripts" / "pythons.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.supported_versions()


VERSIONS = _load_versions()


def _reports(exe: str, version: str) -> bool:
    try:
        out = subprocess.run(
            [exe, "-c", "import sys, venv; print('%d.%d' % sys.version_info[:2])"],
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return out.returncode == 0 and out.stdout.strip() == version


def find_python(version: str) -> str | None:
    """A CPython `version` interpreter with venv: pyenv's build, else one on PATH."""
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    builds = sorted(
        glob.glob(str(pyenv / f"{version}.*" / "bin" / "python3")),
        key=lambda p: [int(x) if x.isdigit() else -1 for x in re.split(r"[.]", Path(p).parents[1].name)],
        reverse=True,
    )
    candidates = [*builds, shutil.which(f"python{version}"), f"/usr/bin/python{version}"]
    for exe in candidates:
        if exe and _reports(exe, version):
            return exe
    return None


@pytest.fixture(scope="module")
def wheel() -> Path:
    path = Path(WHEEL or "")
    assert path.is_file(), f"PTSEG_WHEEL={WHEEL} is not a file"
    return path


def _project_version() -> str:
    text = (ROOT / "Cargo.toml").read_text(encoding="utf-8")
    match = re.search(r'^version = "([^"]+)"', text, re.MULTILINE)
    assert match
    return match.group(1)


def test_wheel_name_is_abi3_manylinux(wheel: Path) -> None:
    # name-version-python-abi-platform.whl (PEP 427)
    name, version, python, abi, platform = wheel.stem.split("-")
    assert (name, version) == ("ptseg_rs", _project_version())
    assert (python, abi) == (f"cp{VERSIONS[0].replace('.', '')}", "abi3")
    if sys.platform.startswith("linux"):
        assert re.fullmatch(r"manylinux_2_(\d+)_\w+", platform), platform
        assert int(platform.split("_")[2]) <= 28, platform


def test_wheel_contents(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        info = f"ptseg_rs-{_project_version()}.dist-info"
        metadata = zf.read(f"{info}/METADATA").decode()
    for need in (
        "ptseg_rs/__init__.py",
        "ptseg_rs/_ptseg_rs.pyi",
        "ptseg_rs/py.typed",
        "ptseg_rs/models/default.onnx",
        "ptseg_rs/models/sweep.onnx",
        "ptseg_rs/models/MODEL_CARD.md",
        "ptseg_rs/view3d.html",
        "ptseg_rs/schemas/segments.schema.json",
        f"{info}/licenses/LICENSE-MIT",
        f"{info}/licenses/LICENSE-APACHE",
    ):
        assert need in names, need
    assert [n for n in names if re.fullmatch(r"ptseg_rs/_ptseg_rs\.abi3\.so|ptseg_rs/_ptseg_rs\.pyd", n)]
    assert not [n for n in names if n.startswith(("tests/", "training/", "benches/"))]
    assert f"Requires-Python: >={VERSIONS[0]}" in metadata
    assert "License-Expression: MIT OR Apache-2.0" in metadata
    for extra in ("ray", "bag", "pandas", "test", "bench"):
        assert f"Provides-Extra: {extra}" in metadata


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="auditwheel checks Linux wheels")
def test_auditwheel_agrees_with_the_tag(wheel: Path) -> None:
    exe = os.environ.get("PTSEG_AUDITWHEEL") or shutil.which("auditwheel")
    if not exe:
        pytest.skip("auditwheel not found (PTSEG_AUDITWHEEL, or on PATH)")
    out = subprocess.run([exe, "show", str(wheel)], capture_output=True, text=True, check=True).stdout
    text = " ".join(out.split())
    match = re.search(r'is consistent with the following platform tag: "([^"]+)"', text)
    assert match, out
    assert wheel.stem.endswith(match.group(1)), (wheel.name, match.group(1))


@pytest.mark.parametrize("version", VERSIONS)
def test_installs_and_segments(version: str, wheel: Path, tmp_path: Path) -> None:
    python = find_python(version)
    if python is None:
        if os.environ.get("CI") and not any(find_python(v) for v in VERSIONS):
            pytest.fail(f"CI found no interpreter for any of {VERSIONS}")
        pytest.skip(f"no CPython {version} interpreter on this machine")
    venv = tmp_path / "venv"
    subprocess.run([python, "-m", "venv", str(venv)], check=True, timeout=300)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    vpy = bindir / "python"
    subprocess.run(
        [str(vpy), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(wheel.resolve())],
        check=True,
        timeout=900,
    )
    # From tmp_path, so the repository's python/ cannot shadow the install.
    run = subprocess.run(
        [str(vpy), str(SMOKE), "--version", _project_version()],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    assert report["python"].startswith(version + ".")
    assert report["points"] > 0 and report["segments"] > 0
    print(f"CPython {report['python']}: {report}")
    cli = subprocess.run([str(bindir / "ptseg"), "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0 and "usage" in cli.stdout.lower(), cli.stdout + cli.stderr
