"""`cmake --install` puts the package into dist-packages under the prefix, and it imports and
runs from there (no build tree on the path)."""

import os
import subprocess
import sys

from conftest import BUILD_DIR, PAPER


def test_cmake_install_gives_an_importable_package(tmp_path):
    cmake = os.environ.get("ISAC_CMAKE", "cmake")
    subprocess.run([cmake, "--install", str(BUILD_DIR), "--prefix", str(tmp_path)], check=True,
                   capture_output=True, timeout=120)
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = tmp_path / "lib" / version / "dist-packages"
    assert (site / "isac_twin" / "__init__.py").is_file()
    assert any(p.name.startswith("_core.") for p in (site / "isac_twin").iterdir())
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    code = ("import isac_twin; e = isac_twin.VectorEnv(config=%r, num_envs=2); e.reset(); "
            "print(isac_twin.__file__)" % PAPER)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=str(tmp_path))
    assert out.stdout.strip().startswith(str(site))
