"""The CPU-kernel pins (furuta_gym.determinism): set by the CLI before torch, checked after."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from furuta_gym.determinism import OFF_VARIABLE, PINS, apply, pinned, record


def _python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter with none of the pinned variables inherited."""
    clean = {k: v for k, v in os.environ.items() if k not in PINS and k != OFF_VARIABLE}
    return subprocess.run(
        [sys.executable, "-c", code],
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=300,
    )


_CLI_THEN_TORCH = """
import os
from experiments.cli import main
try:
    main(["--version"])
except SystemExit:
    pass
import torch
print(torch.backends.cpu.get_cpu_capability(), os.environ.get("MKL_CBWR"))
"""


def test_the_cli_pins_torchs_kernels_before_torch_runs():
    done = _python(_CLI_THEN_TORCH)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-2:] == ["DEFAULT", "COMPATIBLE"]


def test_a_process_that_ran_torch_first_is_refused_in_one_line():
    done = _python(
        "import torch\n"
        "torch.ones(3).tanh()\n"
        "print(torch.backends.cpu.get_cpu_capability())\n"
        "from experiments.cli import main\n"
        "raise SystemExit(main(['--version']))\n"
    )
    capability = done.stdout.split()[0]
    if capability == "DEFAULT":  # pragma: no cover - a CPU without AVX2
        pytest.skip("this CPU runs torch's default kernels anyway")
    assert done.returncode == 1
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("furuta: error: torch already runs its") and capability in line
    assert "Traceback" not in done.stderr


def test_apply_sets_every_pin_and_record_reports_it(monkeypatch):
    for name in PINS:
        monkeypatch.setenv(name, "something else")
    apply()  # this test process imported torch under the pins (tests/conftest.py)
    assert {name: os.environ[name] for name in PINS} == PINS
    assert record() == {
        "pinned": True,
        "variables": PINS,
        "torch_cpu_capability": "DEFAULT" if "torch" in sys.modules else None,
    }


def test_the_pins_can_be_turned_off_for_measurements(monkeypatch):
    monkeypatch.setenv(OFF_VARIABLE, "0")
    for name in PINS:
        monkeypatch.delenv(name, raising=False)
    assert not pinned()
    apply()
    assert not any(name in os.environ for name in PINS)
    assert record()["pinned"] is False
    monkeypatch.setenv(OFF_VARIABLE, "1")
    assert pinned()
