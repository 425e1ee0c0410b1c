"""hooke.view in a real browser: headless Chromium (the system's, with software WebGL) driven by
Playwright loads the page, presses on the cloth and drags; the grabbed part must follow in the
simulation and the page must change. Saves the screenshot the README shows
(docs/img/viewer.png) when HOOKE_SCREENSHOT is set.
"""

from __future__ import annotations

import io
import os
import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest

import hooke

pytest.importorskip("viser")
playwright_api = pytest.importorskip("playwright.sync_api", reason="needs Playwright for Python: pip install playwright")

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium on PATH (Debian: apt-get install chromium)")

ARGS = ["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]
WIDTH, HEIGHT = 1280, 860
README_SHOT = Path(__file__).resolve().parents[1] / "docs" / "img" / "viewer.png"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def changed_pixels(a: bytes, b: bytes) -> int:
    from PIL import Image

    x = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), dtype=np.int16)
    y = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=np.int16)
    return int(np.count_nonzero(np.abs(x - y).sum(axis=2) > 30))


def wait_for(condition, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return False


def test_drag_the_cloth_in_chromium():
    # a cloth hanging from its top edge in the x-y plane
    b = hooke.ModelBuilder(gravity=(0.0, -9.81, 0.0))
    n = 12
    cloth = b.add_cloth(rows=n, cols=n, size=(1.0, 1.0), origin=(-0.5, 1.2, 0.0), mass=0.3, stiffness=150.0,
                        damping=0.1)
    b.fix(cloth.particles[:n])  # the first row
    b.add_plane(point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), stiffness=1e4, damping=10.0)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 240)
    sim.step(2000)  # let it settle: hanging
    x0 = sim.positions
    center = (x0.min(axis=0) + x0.max(axis=0)) / 2
    with hooke.view(sim, port=free_port(), open_browser=False, verbose=False) as v:
        # the viewer's camera looks at the middle of the scene's bounding box: the cloth's centre
        assert np.allclose(v.server.initial_camera.look_at, center)
        with playwright_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
                page.goto(v.url)
                page.wait_for_selector("canvas", timeout=60_000)
                # the "software WebGL" notice would cover a corner of the screenshots
                page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
                assert wait_for(lambda: len(v.server.get_clients()) > 0, 30), "the page did not connect"
                time.sleep(4.0)  # the scene's first frames through software WebGL
                before = page.screenshot()
                box = page.locator("canvas").first.bounding_box()
                assert box is not None
                # the cloth's centre is at the canvas centre: press there and pull down-right
                cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
                page.mouse.move(cx, cy)
                page.mouse.down()
                for k in range(1, 31):
                    page.mouse.move(cx + 6 * k, cy + 4 * k)
                    time.sleep(0.05)
                assert wait_for(lambda: sim.drag is not None, 10), "no drag reached the simulation"
                drag = sim.drag
                parts, w = np.asarray(drag.particles), np.asarray(drag.weights)
                grabbed0 = w @ x0[parts]
                time.sleep(1.5)  # it follows the pointer
                during = page.screenshot()
                pull = np.asarray(sim.drag.target) - grabbed0  # where the pointer asks it to go
                shift = w @ sim.positions[parts] - grabbed0
                moved = float(np.linalg.norm(shift))
                toward = float(shift @ pull / (np.linalg.norm(shift) * np.linalg.norm(pull)))
                page.mouse.up()
                assert wait_for(lambda: sim.drag is None, 10), "the drag did not end"
            finally:
                browser.close()
    if os.environ.get("HOOKE_SCREENSHOT"):
        from PIL import Image

        img = Image.open(io.BytesIO(during)).convert("RGB")
        img = img.resize((WIDTH * 3 // 4, HEIGHT * 3 // 4), Image.LANCZOS).quantize(colors=128)
        README_SHOT.parent.mkdir(parents=True, exist_ok=True)
        img.save(README_SHOT, optimize=True)
        assert README_SHOT.stat().st_size < 300_000
    # the cloth (150 N/m springs, pinned along its top) resists the pull: it gave 0.12 to 0.14 m
    # of the pointer's 0.5 to 0.6 m, within 30 degrees of the pull
    assert moved > 0.05, f"the grabbed point moved {moved:.3f} m"
    assert toward > 0.8, f"it moved at {np.degrees(np.arccos(toward)):.0f} degrees from the pull"
    assert changed_pixels(before, during) > 2000
