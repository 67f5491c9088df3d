import os
import subprocess
import sys


def test_importing_tooluse_defaults_mujoco_to_headless_egl() -> None:
    """Regression: `tooluse experiment` crashed making its video when MUJOCO_GL was unset,
    because mujoco was imported (choosing GLFW) before render.py could pick EGL."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    code = "import tooluse, os; print(os.environ.get('MUJOCO_GL'))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "egl"
    env["MUJOCO_GL"] = "osmesa"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "osmesa"  # an explicit choice is respected
