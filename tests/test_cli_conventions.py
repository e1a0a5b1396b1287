"""The command-line conventions a Python user expects of ``repac``."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import version


def _repac(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "repac_core", *args], capture_output=True, text=True,
                          timeout=120, **kwargs)


def test_version_is_the_installed_distributions():
    done = _repac("--version")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"repac {version('repac')}"


def test_python_dash_m_runs_the_command():
    done = _repac("skills", "list")
    assert done.returncode == 0, done.stderr
    assert "state_machine" in done.stdout


def test_a_closed_pipe_is_no_traceback():
    with subprocess.Popen([sys.executable, "-m", "repac_core", "skills", "list"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE) as reader:
        reader.stdout.close()  # like `| head` that has read enough
        stderr = reader.stderr.read().decode()
        assert reader.wait(timeout=120) == 0
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr
