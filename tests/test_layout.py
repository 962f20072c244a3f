"""The library stands without its command lines: nothing in tdrl_suite imports launch."""

import pathlib
import re

IMPORTS_LAUNCH = re.compile(r"^\s*(from|import)\s+launch\b", re.M)


def test_tdrl_suite_never_imports_launch():
    package = pathlib.Path(__file__).resolve().parents[1] / "tdrl_suite"
    offenders = [str(path) for path in package.rglob("*.py") if IMPORTS_LAUNCH.search(path.read_text())]
    assert not offenders
