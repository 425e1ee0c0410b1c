"""The viewer's GUI panel (viser widgets): play/pause, step, reset, integrator, dt, real time,
gravity, the drawn layers, each body's spring stiffness and damping, contact stiffness,
recording, and the live readouts (time, real-time factor, step rate, energy plot).

Each widget's handler is a method (``set_stiffness(body, value)``, ...) that tests call as the
GUI would.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, Optional

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .app import Viewer

__all__ = ["Controls", "body_springs"]

#: The integrators the dropdown offers.
INTEGRATOR_CHOICES = ("symplectic_euler", "verlet", "velocity_verlet", "midpoint", "rk4", "implicit_euler",
                      "euler")

#: Sliders span this factor below and above a parameter's initial value.
SLIDER_SPAN = 10.0

#: Seconds of simulated time the energy plot shows.
PLOT_SECONDS = 10.0


def body_springs(model: Any, k: int) -> np.ndarray:
    """Indices of the springs with both ends in body ``k``."""
    inside = np.zeros(model.particle_count, dtype=bool)
    inside[np.asarray(model.bodies[k].particles)] = True
    ends = np.asarray(model.springs, dtype=np.int64).reshape(-1, 2)
    return np.flatnonzero(inside[ends[:, 0]] & inside[ends[:, 1]])


def _slider_range(value: float) -> Dict[str, float]:
    lo, hi = value / SLIDER_SPAN, value * SLIDER_SPAN
    return {"min": lo, "max": hi, "step": (hi - lo) / 1000.0}


class Controls:
    """The GUI of one :class:`~hooke.view.app.Viewer`."""

    def __init__(self, viewer: "Viewer") -> None:
        import viser.uplot as uplot

        self.viewer = viewer
        gui = viewer.server.gui
        sim = viewer.sim
        self._plot_every = 3  # the energy plot at 10 Hz of the 30 frames a second
        self._shown = 0
        self.status = gui.add_markdown("**t = 0.000 s**")
        with gui.add_folder("Simulation"):
            self.play = gui.add_button("Pause" if not viewer.paused else "Play")
            self.play.on_click(lambda _: self.toggle_play())
            self.step = gui.add_button("Step one frame")
            self.step.on_click(lambda _: viewer.step_once())
            self.reset = gui.add_button("Reset")
            self.reset.on_click(lambda _: viewer.reset())
            current = str(sim.integrator)
            choices = list(INTEGRATOR_CHOICES) if current in INTEGRATOR_CHOICES else [current, *INTEGRATOR_CHOICES]
            self.integrator = gui.add_dropdown("Integrator", choices, initial_value=current)
            self.integrator.on_update(lambda _: self.set_integrator(self.integrator.value))
            self.dt = gui.add_number("dt [s]", initial_value=float(sim.dt), min=1e-7, max=0.1, step=1e-6)
            self.dt.on_update(lambda _: self.set_dt(self.dt.value))
            self.realtime = gui.add_checkbox("Real time", initial_value=viewer.realtime)
            self.realtime.on_update(lambda _: setattr(viewer, "realtime", self.realtime.value))
            self.gravity = gui.add_checkbox("Gravity", initial_value=bool(np.any(viewer._gravity != 0)),
                                            disabled=not bool(np.any(viewer._gravity != 0)))
            self.gravity.on_update(lambda _: self.set_gravity(self.gravity.value))
        with gui.add_folder("Draw"):
            self.springs = gui.add_checkbox("Springs", initial_value=False)
            self.springs.on_update(lambda _: self.set_layer("springs", self.springs.value))
            self.particles = gui.add_checkbox("Particles", initial_value=False)
            self.particles.on_update(lambda _: self.set_layer("particles", self.particles.value))
        self.stiffness: Dict[int, Any] = {}
        self.damping: Dict[int, Any] = {}
        k_all = np.asarray(sim.spring_stiffness, dtype=np.float64)
        c_all = np.asarray(sim.spring_damping, dtype=np.float64)
        with gui.add_folder("Springs"):
            for k in range(len(sim.model.bodies)):
                springs = body_springs(sim.model, k)
                if len(springs) == 0:
                    continue
                k0 = float(np.median(k_all[springs]))
                c0 = float(np.median(c_all[springs]))
                if k0 > 0:
                    s = gui.add_slider(f"body {k} stiffness", initial_value=k0, **_slider_range(k0))
                    s.on_update(lambda _, k=k, s=s: self.set_stiffness(k, s.value))
                    self.stiffness[k] = s
                if c0 > 0:
                    d = gui.add_slider(f"body {k} damping", initial_value=c0, **_slider_range(c0))
                    d.on_update(lambda _, k=k, d=d: self.set_damping(k, d.value))
                    self.damping[k] = d
            self.contact: Optional[Any] = None
            k_contact = self._contact_stiffness()
            if k_contact is not None:
                self.contact = gui.add_slider("contact stiffness", initial_value=k_contact,
                                              **_slider_range(k_contact))
                self.contact.on_update(lambda _: self.set_contact_stiffness(self.contact.value))
        with gui.add_folder("Mouse"):
            gui.add_markdown("Drag a body to pull it; shift-drag pins the grabbed particle.")
            self.unpin = gui.add_button("Unpin all")
            self.unpin.on_click(lambda _: viewer.unpin_all())
        with gui.add_folder("Record"):
            self.record = gui.add_button("Record")
            self.record.on_click(lambda _: self.toggle_record())
            self.record_status = gui.add_markdown("not recording")
        empty = tuple(np.zeros(0) for _ in range(6))
        colors = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#000000")
        series = (uplot.Series(label="t [s]"),
                  *(uplot.Series(label=name, stroke=c, width=2 if name == "total" else 1)
                    for name, c in zip(("kinetic", "spring", "gravity", "contact", "total"), colors)))
        self.plot = gui.add_uplot(data=empty, series=series, title="energy [J]", aspect=1.4,
                                  scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)})

    def _contact_stiffness(self) -> Optional[float]:
        """The body-collision stiffness, None without body collisions."""
        try:
            params = self.viewer.sim.set_contact_params()  # changes nothing: returns the values in force
        except ValueError:
            return None
        value = float(params.get("stiffness", 0.0))
        return value if value > 0 else None

    # -- handlers (what each widget does) ----------------------------------------------------

    def toggle_play(self) -> None:
        """Play/pause."""
        if self.viewer.paused:
            self.viewer.resume()
        else:
            self.viewer.pause()

    def set_integrator(self, name: str) -> None:
        """Switches the integrator, keeping the state."""
        with self.viewer._lock:
            self.viewer.sim.set_integrator(name)

    def set_dt(self, dt: float) -> None:
        """Sets the step (and so the steps per frame)."""
        with self.viewer._lock:
            self.viewer.sim.dt = float(dt)
            self.viewer.pacer.dt = float(self.viewer.sim.dt)
            self.viewer.pacer.restart()

    def set_gravity(self, on: bool) -> None:
        """Gravity as built (on) or zero (off)."""
        with self.viewer._lock:
            g = self.viewer._gravity if on else np.zeros(3)
            self.viewer.sim.gravity = g

    def set_layer(self, layer: str, on: bool) -> None:
        """Shows or hides the ``"springs"`` or ``"particles"`` layer."""
        setattr(self.viewer.drawing, layer, on)
        self.viewer._dirty = True
        self.viewer._wake.set()

    def set_stiffness(self, body: int, value: float) -> None:
        """Every spring of ``body`` gets stiffness ``value``."""
        with self.viewer._lock:
            self.viewer.sim.set_spring_params(stiffness=float(value), body=int(body))

    def set_damping(self, body: int, value: float) -> None:
        """Every spring of ``body`` gets damping ``value``."""
        with self.viewer._lock:
            self.viewer.sim.set_spring_params(damping=float(value), body=int(body))

    def set_contact_stiffness(self, value: float) -> None:
        """The stiffness of body collisions."""
        with self.viewer._lock:
            self.viewer.sim.set_contact_params(stiffness=float(value))

    def toggle_record(self) -> None:
        """Starts or stops the recording."""
        if self.viewer.recorder is None:
            self.viewer.start_recording()
        else:
            self.viewer.stop_recording()

    # -- readouts ----------------------------------------------------------------------------

    def sync(self) -> None:
        """The buttons' labels after a state change."""
        self.play.label = "Play" if self.viewer.paused else "Pause"
        rec = self.viewer.recorder
        self.record.label = "Stop recording" if rec is not None else "Record"
        self.record_status.content = f"recording to `{rec.path}`" if rec is not None else "not recording"

    def show(self, t: float, energy: Any) -> None:
        """The readouts of one published frame."""
        factor, rate = self.viewer.pacer.rates()
        parts = [f"**t = {t:.3f} s**"]
        if self.viewer.paused:
            parts.append("paused")
        elif factor is not None and rate is not None:
            parts.append(f"real time x{factor:.2f}" + (" (cannot keep up)" if self.viewer.realtime and factor < 0.95
                                                      else ""))
            parts.append(f"{rate:,.0f} steps/s")
        parts.append(f"E = {energy.total:+.4g} J")
        text = " · ".join(parts)
        if self.viewer.error:
            text += f"\n\n**stopped: {self.viewer.error}** (Reset, or change dt or the integrator, then Play)"
        self.status.content = text
        self._shown += 1
        if self._shown % self._plot_every == 0 or self.viewer.paused:
            h = self.viewer.history
            t_arr = np.asarray(h["t"])
            keep = t_arr >= (t_arr[-1] - PLOT_SECONDS) if len(t_arr) else slice(None)
            self.plot.data = tuple(np.asarray(h[k])[keep] for k in ("t", "kinetic", "spring", "gravity", "contact",
                                                                      "total"))
