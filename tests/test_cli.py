"""The hooke command line."""

import subprocess
import sys

from hooke.cli import main


def test_demo_prints_a_summary(capsys):
    assert main(["demo", "--seconds", "0.2", "-q"]) == 0
    out = capsys.readouterr().out
    assert "steps:          2000" in out
    assert "simulated time: 0.200 s" in out
    assert "energy start:" in out and "energy end:" in out


def test_demo_cloth_falls_and_loses_potential_energy(capsys):
    main(["demo", "--seconds", "1.0", "-q"])
    out = capsys.readouterr().out
    start = float(out.split("energy start:")[1].split()[0])
    end = float(out.split("energy end:")[1].split()[0])
    assert end < start


def test_entry_point_and_help():
    res = subprocess.run([sys.executable, "-m", "hooke.cli", "--version"], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.startswith("hooke ")
    res = subprocess.run([sys.executable, "-m", "hooke.cli"], capture_output=True, text=True)
    assert res.returncode == 2 and "demo" in res.stdout


def test_bench_prints_a_ratio_table(capsys):
    assert main(["bench", "--sizes", "8", "--seconds", "0.05"]) == 0
    out = capsys.readouterr().out
    row = [line for line in out.splitlines() if line.split()[:1] == ["8"]]
    assert row, out
    springs, ratio = int(row[0].split()[1]), row[0].split()[-1]
    assert springs == 306 and ratio.endswith("x") and float(ratio[:-1]) > 0


def test_bench_implicit_prints_both_solvers_and_ratios(capsys):
    assert main(["bench", "implicit", "--sizes", "6", "--steps", "2"]) == 0
    out = capsys.readouterr().out
    rows = {" ".join(line.split()[1:-5]): line for line in out.splitlines() if line.split()[:1] == ["6"]}
    assert any("cholesky" in k for k in rows) and any("cg" in k for k in rows), out
    assert all(line.rstrip().endswith("x") for k, line in rows.items() if k.startswith("hooke")), out
