"""The hooke command line."""

import subprocess
import sys

import numpy as np
import pytest

from hooke.cli import main


def test_demo_prints_a_summary_and_records(capsys, tmp_path):
    out_file = tmp_path / "demo.mcap"
    assert main(["demo", "--seconds", "0.2", "-q", "-o", str(out_file)]) == 0
    out = capsys.readouterr().out
    import hooke

    from hooke.scenes import demo_scene

    n = demo_scene()[0].particle_count
    rec = hooke.read_recording(out_file)
    assert rec.times[-1] == pytest.approx(0.2) and rec.positions.shape[1:] == (n, 3)
    assert (tmp_path / "demo.png").stat().st_size > 1000
    assert "Foxglove" in out and "demo.png" in out
    assert "steps:          48" in out  # 0.2 s at 240 Hz
    assert "simulated time: 0.200 s" in out
    assert "energy start:" in out and "energy end:" in out


def test_demo_bodies_fall_collide_and_lose_energy(capsys, tmp_path):
    main(["demo", "--seconds", "1.0", "-q", "--no-preview", "-o", str(tmp_path / "d.mcap")])
    out = capsys.readouterr().out
    start = float(out.split("energy start:")[1].split()[0])
    end = float(out.split("energy end:")[1].split()[0])
    assert end < start
    assert int(out.split("contacts:")[1].split()[0]) > 0


def test_entry_point_and_help():
    res = subprocess.run([sys.executable, "-m", "hooke.cli", "--version"], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.startswith("hooke ")
    res = subprocess.run([sys.executable, "-m", "hooke.cli"], capture_output=True, text=True)
    assert res.returncode == 2 and "demo" in res.stdout


def test_info_and_render(capsys, tmp_path):
    rec = tmp_path / "r.mcap"
    assert main(["demo", "--seconds", "0.3", "-q", "--no-preview", "-o", str(rec)]) == 0
    capsys.readouterr()
    assert main(["info", str(rec)]) == 0
    out = capsys.readouterr().out
    from hooke.scenes import demo_scene

    assert f"{demo_scene()[0].particle_count} particles" in out and "implicit_euler" in out
    import hooke

    frames = len(hooke.read_recording(rec).times)
    assert frames == 1 + 72 // 8  # entry, then every 1/30 s (8 steps); the last is also the exit
    for topic in ("/hooke/particles", "/hooke/scene", "/hooke/energy", "/tf"):
        assert f"{topic} ({frames} messages)" in out, out
    assert main(["render", str(rec), "-o", str(tmp_path / "a.png"), "--frame", "3"]) == 0
    assert main(["render", str(rec), "-o", str(tmp_path / "a.gif"), "--frames", "4"]) == 0
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "a.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    capsys.readouterr()
    assert main(["render", str(rec), "-o", str(tmp_path / "a.bmp")]) == 2  # user errors: exit status 2
    assert "must end in .png or .gif" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "nope.mcap")]) == 2
    assert "nope.mcap" in capsys.readouterr().err
    assert main(["render", str(rec), "-o", str(tmp_path / "b.png"), "--frame", "99"]) == 2
    assert "frame 99 is out of range" in capsys.readouterr().err


SCENES = sorted((__import__("pathlib").Path(__file__).resolve().parent.parent / "scenes").glob("*.toml"))


@pytest.mark.parametrize("scene", SCENES, ids=[s.name for s in SCENES])
def test_run_every_scene_file(capsys, tmp_path, scene):
    import hooke

    out = tmp_path / (scene.stem + ".mcap")
    assert main(["run", str(scene), "-o", str(out), "--seconds", "0.2", "-q"]) == 0
    assert "wrote" in capsys.readouterr().out
    rec = hooke.read_recording(out)
    assert rec.times[-1] == pytest.approx(0.2, abs=0.02) and np.isfinite(rec.positions).all()


def test_scene_errors_name_the_table_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[simulation]\ndt = 1e-3\n[[sphere]]\nradius = 0.5\ncolour = 'red'\n")
    assert main(["run", str(bad), "-o", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: [[sphere]] #1: unknown key(s) 'colour'" in err
    bad.write_text("[[springs]]\ni = 0\nj = 5\n")
    assert main(["run", str(bad), "-o", str(tmp_path / "x.mcap")]) == 2
    assert "[[springs]] #1: particle index 0 is out of range" in capsys.readouterr().err
    bad.write_text("[simulation\n")
    assert main(["run", str(bad), "-o", str(tmp_path / "x.mcap")]) == 2
    assert "not valid TOML" in capsys.readouterr().err


ROPE = '[[rope]]\nstart = [0, 1, 0]\nend = [1, 1, 0]\nsegments = 4\n'


@pytest.mark.parametrize("text, message", [
    ("collisions = true\n" + ROPE, r"\[collisions\] must be a table, got True"),
    ("simulation = 3\n" + ROPE, r"\[simulation\] must be a table, got 3"),
    ("[model]\nspring_law = 3\n" + ROPE, r"\[model\]: spring_law must be a string, got 3"),
    (ROPE + "fix = [10]\n", r"\[\[rope\]\] #1: fix index 10 is out of range for a body of 5 particles"),
    (ROPE + 'fix = "0"\n', r"\[\[rope\]\] #1: fix must be a list of integers >= 0, got '0'"),
    ("[[rope]]\nend = [1, 1, 0]\n", r"\[\[rope\]\] #1: .*start"),
    (ROPE.replace("segments = 4", "segments = 2.5"), r"\[\[rope\]\] #1: segments must be an integer >= 1, got 2.5"),
    ('[[soft_body]]\nsurface = {shape = "sphere", radious = 0.3}\nspacing = 0.1\n',
     r"\[\[soft_body\]\] #1: surface \(sphere\): unknown key\(s\) 'radious'; expected: radius, subdivisions"),
    (ROPE + "fix = [-1]\n", r"fix must be a list of integers >= 0, got \[-1\]"),
    ("[simulation]\ndt = true\n" + ROPE, r"\[simulation\]: dt must be a number, got True"),
    ("[simulation]\nrecord_every = 0\n" + ROPE, r"record_every must be an integer >= 1, got 0"),
    ("[simulation]\nrecord_every = 2.5\n" + ROPE, r"record_every must be an integer >= 1, got 2.5"),
    ("[simulation]\ndt = -1e-3\n" + ROPE, r"dt must be finite and > 0, got -0.001"),
    ("[simulation]\nintegrator = \"rk5\"\n" + ROPE, r"rk5"),
    ("[[obstacle_mesh]]\nstiffness = 1e4\n", r"\[\[obstacle_mesh\]\] #1: needs a surface"),  # found by benches/fuzz.py
])
def test_scene_errors_are_one_line_with_exit_status_2(tmp_path, capsys, text, message):
    import re

    scene = tmp_path / "s.toml"
    scene.write_text(text)
    assert main(["run", str(scene), "-o", str(tmp_path / "x.mcap"), "-q"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"hooke run: error: {scene}") or "s.toml" in err, err
    assert re.search(message, err), err
    assert "Traceback" not in err


def test_cli_user_errors_print_no_traceback_unless_debug(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text("collisions = true\n" + ROPE)
    cmd = [sys.executable, "-m", "hooke", "run", str(scene), "-o", str(tmp_path / "x.mcap")]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 2 and "Traceback" not in res.stderr and "s.toml" in res.stderr, res.stderr
    res = subprocess.run(cmd[:3] + ["--debug"] + cmd[3:], capture_output=True, text=True)
    assert res.returncode == 1 and "Traceback" in res.stderr
    res = subprocess.run([sys.executable, "-m", "hooke", "render", str(tmp_path / "x.mcap"), "-o", "y.gif",
                          "--frames", "0"], capture_output=True, text=True)
    assert res.returncode == 2 and "--frames: expected an integer >= 1, got 0" in res.stderr
