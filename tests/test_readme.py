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


def test_readme_mesh_tour_runs():
    text = (pathlib.Path(__file__).resolve().parent.parent / "README.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "add_soft_body" in b]
    assert blocks, "the README shows soft bodies"
    namespace = {"hooke": __import__("hooke")}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    surf, sim, verts = namespace["surf"], namespace["sim"], namespace["verts"]
    assert sim.steps == 240 and verts.shape == surf.vertices.shape
    assert verts[:, 1].min() > -0.02  # it fell onto the floor and stayed above it
