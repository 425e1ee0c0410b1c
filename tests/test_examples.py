"""Every script in examples/ runs and prints what it promises."""

import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def run(name, *args):
    res = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_integrators_on_a_spring():
    out = run("integrators_on_a_spring.py", "--seconds", "1")
    lines = {line.split(":")[0].strip(): line for line in out.splitlines()[1:]}
    ratio = lambda name: float(lines[name].split("(")[1].split("x")[0])
    assert ratio("euler") > 2.0  # (1 + 0.01)^100 ~ 2.7 in one second
    assert 0.95 < ratio("symplectic_euler") < 1.05 and abs(ratio("rk4") - 1) < 1e-4
    assert ratio("implicit_euler") < 0.5


def test_hanging_cloth():
    out = run("hanging_cloth.py", "--seconds", "0.5")
    assert "lowest point" in out


@pytest.mark.filterwarnings("ignore")
def test_stiff_cloth_implicit():
    out = run("stiff_cloth_implicit.py", "--seconds", "1")
    assert "implicit Euler (cholesky)" in out and "symplectic Euler: simulation diverged" in out
