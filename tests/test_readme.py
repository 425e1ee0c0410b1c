"""The README's tour runs as written."""

import pathlib
import re


def test_readme_tour_runs(capsys):
    text = (pathlib.Path(__file__).resolve().parent.parent / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has a Python tour"
    namespace = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    sim = namespace["sim"]
    assert sim.steps == 10_000 and namespace["x"].shape == (1024, 3)
    assert "Energy(" in capsys.readouterr().out
