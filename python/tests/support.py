"""The module under test: the build tree's impsph (IMPSPH_PYTHON_DIR, set by ctest), or a skip."""
import os
import sys

import pytest

MODULE_DIR = os.environ.get("IMPSPH_PYTHON_DIR")
if not MODULE_DIR:
    pytest.skip("the Python module is not built (IMPSPH_PYTHON=OFF or pybind11 missing)", allow_module_level=True)
sys.path.insert(0, MODULE_DIR)

import impsph  # noqa: E402  (a failing import is a failure: the module was built)

# Not an installed copy from site-packages: the one just built.
assert os.path.dirname(os.path.abspath(impsph.__file__)) == os.path.abspath(MODULE_DIR), impsph.__file__

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
