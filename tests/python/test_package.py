"""The package's surface: exports, docstrings, the exception hierarchy, lazy plotting."""

from __future__ import annotations

import subprocess
import sys

import mwmr


def test_all_names_exist_and_are_documented() -> None:
    for name in mwmr.__all__:
        obj = getattr(mwmr, name)
        assert obj.__doc__, name


def test_exception_hierarchy() -> None:
    assert issubclass(mwmr.MwmrError, Exception)
    for cls in (mwmr.ScenarioError, mwmr.ModelError, mwmr.PsoError):
        assert issubclass(cls, mwmr.MwmrError)
        assert issubclass(cls, ValueError)
        assert cls.__module__ == "mwmr"


def test_importing_mwmr_does_not_import_matplotlib() -> None:
    code = "import sys, mwmr; mwmr.RobotModel(); print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_native_module_is_private_and_typed() -> None:
    from importlib.resources import files

    assert mwmr.run.__module__ in ("mwmr", "mwmr._mwmr")
    package = files("mwmr")
    assert package.joinpath("py.typed").is_file()
    assert package.joinpath("_mwmr.pyi").is_file()
