"""Shared fixtures of the Python tests: the built program (SADFOR_BINARY, set by ctest) to compare
against, and the repository root. ctest runs these with PYTHONPATH=build/python."""
import json
import os
import subprocess

import pytest

ROOT = os.environ.get("SADFOR_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BINARY = os.environ.get("SADFOR_BINARY", os.path.join(ROOT, "build", "sadfor"))


def run_cli(*args, check=True):
    """The program's CompletedProcess for args, from the repository root."""
    p = subprocess.run([BINARY, *args], cwd=ROOT, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"sadfor {' '.join(args)} exited {p.returncode}: {p.stderr}")
    return p


def cli_error(*args):
    """The one stderr line of a refused command line (exit 2)."""
    p = run_cli(*args, check=False)
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    return lines[0]


def exact(value):
    """A result as text that differs whenever any double differs in any bit."""
    return json.dumps(value, sort_keys=True, allow_nan=False)


@pytest.fixture
def root():
    return ROOT


def path(*parts):
    return os.path.join(ROOT, *parts)
