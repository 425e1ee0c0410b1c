"""The README's picture of ``hooke view --demo`` being pulled: the demo scene at rest, served by
``hooke.view``, loaded in headless Chromium (Debian's ``chromium``, software WebGL) with
Playwright; the pointer presses on the box's front face and pulls up and left. Prints what the
simulation saw (the grabbed particles and how far the grabbed point moved) and writes
docs/img/viewer_demo.png. ``python scripts/view_screenshot.py`` (needs viser, Playwright and
Chromium, as tests/test_browser.py does).
"""

from __future__ import annotations

import io
import shutil
import socket
import time
from pathlib import Path

import numpy as np
from PIL import Image
from playwright.sync_api import sync_playwright

import hooke
from hooke.scenes import demo_scene

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "viewer_demo.png"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def main() -> None:
    model, opts = demo_scene()
    sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    sim.step(720)  # 3 s: the bodies at rest
    x0 = sim.positions
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    with hooke.view(sim, port=free_port(), open_browser=False, verbose=False) as v, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium,
                                     args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
        page = browser.new_page(viewport={"width": 1280, "height": 860})
        page.goto(v.url)
        page.wait_for_selector("canvas", timeout=60_000)
        page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
        time.sleep(5.0)  # the first frames through software WebGL
        cx, cy = 550, 530  # the box's front face in the viewer's first camera
        page.mouse.move(cx, cy)
        page.mouse.down()
        for k in range(1, 25):
            page.mouse.move(cx - 4 * k, cy - 8 * k)
            time.sleep(0.05)
        time.sleep(0.5)
        drag = sim.drag
        shot = page.screenshot()
        page.mouse.up()
        browser.close()
    if drag is None:
        raise SystemExit("the press did not grab a body: the camera or the scene changed")
    parts, w = np.asarray(drag.particles), np.asarray(drag.weights)
    print(f"grabbed particles {parts.tolist()} (weights {np.round(w, 3).tolist()}); the grabbed point moved "
          f"{np.linalg.norm(w @ sim.positions[parts] - w @ x0[parts]):.3f} m")
    img = Image.open(io.BytesIO(shot)).convert("RGB").resize((960, 645), Image.LANCZOS).quantize(colors=256)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    img.save(OUT, optimize=True)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
