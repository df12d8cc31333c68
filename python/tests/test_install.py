"""cmake --install puts the module into the interpreter's site-packages under the prefix."""
import os
import re
import subprocess
import sys

import pytest

from support import impsph  # noqa: F401  (skips without the module)

BUILD = os.environ.get("IMPSPH_BUILD_DIR")


@pytest.mark.skipif(not BUILD, reason="IMPSPH_BUILD_DIR is not set")
def test_installed_module_imports(tmp_path):
    cache = open(os.path.join(BUILD, "CMakeCache.txt")).read()
    site = re.search(r"^IMPSPH_PYTHON_INSTALL_DIR:STRING=(.*)$", cache, re.M).group(1)
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", BUILD, "--prefix", str(prefix), "--component", "python"], check=True,
                   capture_output=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(prefix / site)
    out = subprocess.run([sys.executable, "-c", "import impsph; print(impsph.__file__); print(impsph.__version__, "
                          "impsph.simd_arch())"], env=env, cwd=tmp_path, capture_output=True, text=True, check=True)
    path, line = out.stdout.splitlines()
    assert path.startswith(str(prefix / site))
    assert line == f"{impsph.__version__} {impsph.simd_arch()}"


def test_interpreter_site_packages_is_the_default_destination():
    """For the default prefix the destination is on /usr/bin/python3's own path."""
    if not BUILD:
        pytest.skip("IMPSPH_BUILD_DIR is not set")
    cache = open(os.path.join(BUILD, "CMakeCache.txt")).read()
    prefix = re.search(r"^CMAKE_INSTALL_PREFIX:PATH=(.*)$", cache, re.M).group(1)
    site = re.search(r"^IMPSPH_PYTHON_INSTALL_DIR:STRING=(.*)$", cache, re.M).group(1)
    if prefix != "/usr/local":
        pytest.skip("configured with another prefix")
    assert os.path.join(prefix, site) in sys.path
