"""A bounded run of the mutation fuzzer (benches/fuzz.py) over every file reader."""

import importlib.util
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parent.parent / "benches" / "fuzz.py"


def _fuzz():
    spec = importlib.util.spec_from_file_location("hooke_fuzz", FUZZ)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("target", ["mcap", "obj", "stl", "ply", "msh", "vtu", "node", "ele", "toml"])
def test_mutated_files_are_read_or_refused_with_valueerror_never_anything_else(target, tmp_path):
    fuzz = _fuzz()
    counts = fuzz.run([target], seconds=2.0, seed=0, out=tmp_path)[target]
    print(target, counts)
    assert counts["executions"] > 100  # the run did run
    assert counts["refused"] > 0  # the mutations reach the readers' checks


def test_the_fuzzer_reports_an_unexpected_exception_with_the_input(tmp_path, monkeypatch):
    fuzz = _fuzz()
    real = fuzz._readers

    def broken(folder):
        readers = real(folder)
        readers["obj"] = ("obj", lambda path: (_ for _ in ()).throw(TypeError("boom")))
        return readers

    monkeypatch.setattr(fuzz, "_readers", broken)
    with pytest.raises(AssertionError, match=r"obj: TypeError: boom \(input saved as .*crash-obj-0\.obj\)"):
        fuzz.run(["obj"], seconds=1.0, out=tmp_path)
    assert list(tmp_path.glob("crash-obj-*.obj"))
