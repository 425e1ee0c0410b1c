"""TOML scene files: everything the builder can do, plus how to run it.

A scene file has a ``[simulation]`` table and any number of element tables::

    [simulation]
    integrator = "symplectic_euler"   # any name of hooke.INTEGRATORS, or a table (below)
    dt = 1e-4                         # [s]
    seconds = 3.0                     # simulated time of `hooke run`
    record_every = 100                # steps between recorded frames (default: 30 frames/s)

    [simulation.integrator]           # instead of a name: options of Verlet / ImplicitEuler
    name = "implicit_euler"           # or "verlet"
    solver = "cholesky"               # ... any keyword of hooke.ImplicitEuler / hooke.Verlet

    [model]
    gravity = [0.0, -9.81, 0.0]
    spring_law = "linear"             # or "strain"
    fix = [0, 3]                      # pinned particles (global indices)

    [[particles]]                     # position, mass = 1, velocity = [0, 0, 0], fixed = false
    [[springs]]                       # i, j, stiffness = 100, damping = 0.1, rest_length (default: current)
    [[anchors]]                       # i, target (default: current), stiffness = 100, damping = 0
    [[constraints]]                   # i, j, length (default: current), kind = "equal" | "max"
    [[cloth]]                         # the keywords of ModelBuilder.add_cloth, plus fix = [local indices]
    [[rope]]                          # the keywords of ModelBuilder.add_rope, plus fix = [local indices]
    [[plane]]                         # point, normal, stiffness, damping, friction
    [[sphere]]                        # center, radius, stiffness, damping, friction

Elements are added in this order: particles, springs, anchors, constraints, cloth, rope,
plane, sphere; indices of later bodies count on from earlier ones. An unknown table or key,
or a value of the wrong type, raises ``ValueError`` naming the file, the table and the key.

>>> model, opts = load_scene({"simulation": {"integrator": "rk4", "dt": 1e-3, "seconds": 1.0},
...                           "rope": [{"start": [0, 1, 0], "end": [1, 1, 0], "segments": 4, "fix": [0]}]})
>>> model.particle_count, bool(model.fixed[0]), opts["integrator"]
(5, True, 'rk4')
"""

from __future__ import annotations

import os
import sys
from typing import Any, Dict, List, Mapping, Tuple, Union

from ._native import ImplicitEuler, Model, ModelBuilder, Verlet

__all__ = ["load_scene"]

_ELEMENTS: Dict[str, Tuple[str, ...]] = {
    "particles": ("position", "mass", "velocity", "fixed"),
    "springs": ("i", "j", "stiffness", "damping", "rest_length"),
    "anchors": ("i", "target", "stiffness", "damping"),
    "constraints": ("i", "j", "length", "kind"),
    "cloth": ("rows", "cols", "size", "origin", "mass", "stiffness", "damping", "structural", "shear", "bend",
              "anchor_stiffness", "fix"),
    "rope": ("start", "end", "segments", "mass", "stiffness", "damping", "fix"),
    "plane": ("point", "normal", "stiffness", "damping", "friction"),
    "sphere": ("center", "radius", "stiffness", "damping", "friction"),
}
_SIMULATION = ("integrator", "dt", "seconds", "record_every")
_MODEL = ("gravity", "spring_law", "fix")


def _read(path: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.9 and 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{os.fspath(path)}: not valid TOML: {e}") from None


def _check_keys(where: str, table: Mapping[str, Any], allowed: Tuple[str, ...]) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; expected: {', '.join(allowed)}")


def _integrator(where: str, spec: Any) -> Any:
    if isinstance(spec, str):
        return spec
    if isinstance(spec, Mapping):
        opts = dict(spec)
        name = opts.pop("name", None)
        try:
            if name == "implicit_euler":
                return ImplicitEuler(**opts)
            if name == "verlet":
                return Verlet(**opts)
        except TypeError as e:
            raise ValueError(f"{where}.integrator: {e}") from None
        raise ValueError(f"{where}.integrator: name must be \"implicit_euler\" or \"verlet\" in a table, got {name!r}")
    raise ValueError(f"{where}.integrator: expected a name or a table, got {type(spec).__name__}")


def load_scene(source: Union[str, "os.PathLike[str]", Mapping[str, Any]]) -> Tuple[Model, Dict[str, Any]]:
    """Builds the model of a scene file (a path, or the parsed dict) and returns it with the
    run options: ``integrator``, ``dt``, ``seconds`` and ``record_every`` (None: 30 frames/s)."""
    name = "scene" if isinstance(source, Mapping) else os.fspath(source)
    data = dict(source) if isinstance(source, Mapping) else _read(source)
    _check_keys(name, data, ("simulation", "model", *_ELEMENTS))
    sim = dict(data.get("simulation", {}))
    _check_keys(f"{name}: [simulation]", sim, _SIMULATION)
    mod = dict(data.get("model", {}))
    _check_keys(f"{name}: [model]", mod, _MODEL)
    b = ModelBuilder(gravity=mod.get("gravity", (0.0, -9.81, 0.0)), spring_law=mod.get("spring_law", "linear"))

    def add(kind: str, call: Any) -> None:
        entries = data.get(kind, [])
        if isinstance(entries, Mapping):
            entries = [entries]
        for k, entry in enumerate(entries):
            where = f"{name}: [[{kind}]] #{k + 1}"
            if not isinstance(entry, Mapping):
                raise ValueError(f"{where}: expected a table")
            _check_keys(where, entry, _ELEMENTS[kind])
            try:
                call(dict(entry))
            except (TypeError, ValueError, IndexError) as e:
                raise type(e)(f"{where}: {e}") from None

    def particle(e: Dict[str, Any]) -> None:
        fixed = e.pop("fixed", False)
        i = b.add_particle(**e)
        if fixed:
            b.fix([i])

    def body(method: Any) -> Any:
        def call(e: Dict[str, Any]) -> None:
            fix: List[int] = e.pop("fix", [])
            created = method(**e)
            if fix:
                b.fix(created.particles[list(fix)])
        return call

    add("particles", particle)
    add("springs", lambda e: b.add_spring(**e))
    add("anchors", lambda e: b.add_anchor(**e))
    add("constraints", lambda e: b.add_distance_constraint(**e))
    add("cloth", body(b.add_cloth))
    add("rope", body(b.add_rope))
    add("plane", lambda e: b.add_plane(**e))
    add("sphere", lambda e: b.add_sphere(**e))
    if mod.get("fix"):
        try:
            b.fix(mod["fix"])
        except (ValueError, IndexError) as e:
            raise type(e)(f"{name}: [model] fix: {e}") from None
    try:
        model = b.build()
    except ValueError as e:
        raise ValueError(f"{name}: {e}") from None
    opts = {
        "integrator": _integrator(f"{name}: [simulation]", sim.get("integrator", "rk4")),
        "dt": float(sim.get("dt", 1e-3)),
        "seconds": float(sim.get("seconds", 1.0)),
        "record_every": sim.get("record_every"),
    }
    return model, opts
