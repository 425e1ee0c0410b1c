"""The side-by-side benchmark scripts of benches/ (outside the package) run and print their tables."""

import doctest
import importlib
import pathlib
import sys

import pytest

BENCHES = pathlib.Path(__file__).resolve().parent.parent / "benches"


@pytest.fixture(scope="module")
def benches():
    """The bench scripts as modules, imported as they import each other: from their folder."""
    sys.path.insert(0, str(BENCHES))
    try:
        yield {name: importlib.import_module(name) for name in ("cloth", "implicit", "recording", "fuzz_args")}
    finally:
        sys.path.remove(str(BENCHES))


def test_cloth_prints_a_ratio_table(benches, capsys):
    assert benches["cloth"].main(["--sizes", "8", "--seconds", "0.05"]) == 0
    out = capsys.readouterr().out
    row = [line for line in out.splitlines() if line.split()[:1] == ["8"]]
    assert row, out
    springs, ratio = int(row[0].split()[1]), row[0].split()[-1]
    assert springs == 306 and ratio.endswith("x") and float(ratio[:-1]) > 0


def test_implicit_prints_both_solvers_and_ratios(benches, capsys):
    assert benches["implicit"].main(["--sizes", "6", "--steps", "2"]) == 0
    out = capsys.readouterr().out
    rows = {" ".join(line.split()[1:-5]): line for line in out.splitlines() if line.split()[:1] == ["6"]}
    assert any("cholesky" in k for k in rows) and any("cg" in k for k in rows), out
    assert all(line.rstrip().endswith("x") for k, line in rows.items() if k.startswith("hooke")), out


def test_recording_prints_overheads(benches, capsys):
    assert benches["recording"].main(["--sizes", "8", "--steps", "40", "--fps", "1000", "--every", "10", "1"]) == 0
    out = capsys.readouterr().out
    assert "no recording" in out and "zstd, every 10 steps" in out and "none, every 1 steps" in out
    assert "zstd, 1000 fps" in out and "lz4, 1000 fps" in out


@pytest.mark.parametrize("name", ["cloth", "implicit"])
def test_docstring_examples(benches, name):
    module = benches[name]
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in doctest.DocTestFinder(exclude_empty=True).find(module, module.__name__):
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.attempted > 0 and res.failed == 0


def test_the_command_line_has_no_bench_command(capsys):
    from hooke.cli import main

    with pytest.raises(SystemExit) as e:
        main(["bench"])
    assert e.value.code == 2 and "invalid choice: 'bench'" in capsys.readouterr().err


def test_fuzz_args_classifies_every_hostile_case(benches):
    fz = benches["fuzz_args"]
    out = fz.run_target("pin")  # in this process: 19 hostile values in each of its 2 slots
    counts = out["counts"]
    assert sum(counts.values()) == 2 * len(fz.HOSTILE)
    assert counts["refused"] > 0 and counts["panic"] == counts["bare"] == 0, out["bad"]
    import hooke

    assert fz._classify(OverflowError("x")) == "bare"
    assert fz._classify(hooke.InternalError("x")) == "panic"
    assert fz._classify(ValueError("x")) == "refused"
    assert fz._classify(hooke.SolverError("x")) == "error"
    assert fz._classify(KeyError("x")) == "panic"  # not a documented refusal
