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


def test_hanging_cloth(tmp_path):
    out = run("hanging_cloth.py", "--seconds", "0.5", "--out", str(tmp_path))
    assert "lowest point" in out and (tmp_path / "hanging_cloth.png").exists()


def test_euler_overshoot(tmp_path):
    out = run("euler_overshoot.py", "--out", str(tmp_path))
    amp = {line.split(":")[0].strip(): float(line.split()[-2]) for line in out.splitlines() if "max |x - l0|" in line}
    # 200 steps of growth by sqrt(1 + 0.04): far past the rest length, where it turns nonlinear
    assert amp["euler"] > 1.0
    assert amp["symplectic_euler"] < 0.12 and amp["rk4"] <= 0.1 + 1e-9
    assert (tmp_path / "euler_overshoot.png").exists()


def test_test_equation(tmp_path):
    out = run("test_equation.py", "--out", str(tmp_path))
    factors = [float(line.split("factor per step")[1].split()[0]) for line in out.splitlines() if "factor per step" in line]
    assert factors == pytest.approx([0.5, -0.5, -1.2], abs=1e-12)
    assert (tmp_path / "test_equation.png").exists()


def test_rotation_field(tmp_path):
    out = run("rotation_field.py", "--out", str(tmp_path))
    radius = {(line.split(":")[0], line.split()[3]): float(line.split()[-1]) for line in out.splitlines() if "final radius" in line}
    for h in ("h = 0.3", "h = 0.1", "h = 0.03"):
        assert radius[(h, "euler")] > 1.2  # outward at every step size
        assert abs(radius[(h, "rk4")] - 1) < 1e-2 and abs(radius[(h, "verlet")] - 1) < 2e-2
    assert (tmp_path / "rotation_field.png").exists()


def test_explicit_vs_implicit(tmp_path):
    out = run("explicit_vs_implicit.py", "--n", "8", "--seconds", "0.5", "--out", str(tmp_path))
    first = next(line for line in out.splitlines() if line.startswith("symplectic Euler, 60 Hz:"))
    energy = float(first.split("final energy")[1].split()[0])
    assert "simulation diverged" in out or not energy < 1e6  # exploded (or inf)
    implicit = next(line for line in out.splitlines() if line.startswith("implicit Euler, 60 Hz:"))
    assert "30 steps" in implicit and abs(float(implicit.split("final energy")[1].split()[0])) < 20
    assert (tmp_path / "explicit_vs_implicit.png").exists()


@pytest.mark.filterwarnings("ignore")
def test_stiff_cloth_implicit():
    out = run("stiff_cloth_implicit.py", "--seconds", "1")
    assert "implicit Euler (cholesky)" in out and "symplectic Euler: simulation diverged" in out


def test_soft_body_drop(tmp_path):
    out = run("soft_body_drop.py", "--seconds", "1.0", "--out", str(tmp_path))
    line = [l for l in out.splitlines() if l.startswith("t = ")][0]
    most = int(line.split("most contacts in a step")[1].split(",")[0])
    box_top = float(line.split("box top y =")[1].split()[0])
    ball_bottom = float(line.split("ball bottom y =")[1].split()[0])
    assert most > 0
    assert abs(box_top - 0.3) < 0.02  # the box stands on the floor
    assert ball_bottom > box_top - 0.03 or ball_bottom < 0.05  # on the box, or rolled off it: never inside
    assert (tmp_path / "soft_body_drop.png").exists()


def test_verlet_constraints(tmp_path):
    out = run("verlet_constraints.py", "--periods", "4", "--out", str(tmp_path))
    rows = {line.split(":")[0].strip(): line for line in out.splitlines() if "period" in line}
    rel = lambda name: float(rows[name].split("s, ")[1].split(")")[0])  # period / exact - 1
    loss = lambda name: float(rows[name].split("swings")[1].split("%")[0])
    # SHAKE keeps the exact period of the 30-degree swing and its amplitude; the seed's rule damps
    assert abs(rel("shake")) < 1e-5 and loss("shake") < 0.05
    assert loss("seed") > 2.0 and abs(rel("seed")) < 5e-3
    for name in ("seed", "shake"):
        assert float(rows[name].split("rod length error")[1].split()[0]) < 1e-12
    chain = next(line for line in out.splitlines() if line.startswith("chain"))
    assert float(chain.split("rod length error")[1].split()[0]) < 1e-4
    assert (tmp_path / "verlet_constraints.png").exists()
