"""cmake --install puts the package where Debian's interpreter imports it from."""
import os
import subprocess

import pytest


def test_cmake_install_gives_an_importable_package(tmp_path):
    build = os.environ.get("CDKF_BUILD_DIR")
    if not build:
        pytest.skip("CDKF_BUILD_DIR is unset (ctest sets it)")
    subprocess.run(["cmake", "--install", build, "--prefix", str(tmp_path)], check=True,
                   capture_output=True, timeout=300)
    site = subprocess.run(["/usr/bin/python3", "-c",
                           "import sysconfig; print(sysconfig.get_path('platlib', "
                           f"vars={{'platbase': '{tmp_path}', 'base': '{tmp_path}'}}))"],
                          capture_output=True, text=True, check=True).stdout.strip()
    site = site.replace(f"{tmp_path}/local/", f"{tmp_path}/")  # Debian's posix_local scheme
    assert os.path.isfile(os.path.join(site, "cdkf", "__init__.py")), os.listdir(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = site
    r = subprocess.run(["/usr/bin/python3", "-c",
                        "import cdkf; print(cdkf.__file__); print(cdkf.presets()[0])"],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(site)
