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
    [[soft_body]]                     # a tet mesh from one of: box = {size, divisions} (a tet grid),
                                      #   surface = {shape = "box"|"sphere"|"torus"|"capsule", ...its
                                      #   keywords}, mesh = "cow.obj" (a surface file), tets = "part.msh";
                                      #   a surface is tetrahedralised at spacing (method, seed) and
                                      #   embedded; offset = [x, y, z], density, stiffness, damping, fix
    [[obstacle_mesh]]                 # a static closed surface: surface = {...} or mesh = "file",
                                      #   offset, stiffness, damping
    [collisions]                      # soft bodies collide: stiffness, damping, self_collisions, cell_size,
                                      #   friction

File paths are relative to the scene file.

Elements are added in this order: particles, springs, anchors, constraints, cloth, rope,
plane, sphere, soft_body, obstacle_mesh; indices of later bodies count on from earlier ones. An unknown table or key,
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
    "soft_body": ("box", "surface", "mesh", "tets", "spacing", "method", "seed", "offset", "density", "stiffness",
                  "damping", "fix"),
    "obstacle_mesh": ("surface", "mesh", "offset", "stiffness", "damping"),
}
_COLLISIONS = ("stiffness", "damping", "self_collisions", "cell_size", "friction")
_SHAPES = ("box", "sphere", "torus", "capsule")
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
    _check_keys(name, data, ("simulation", "model", "collisions", *_ELEMENTS))
    base = "." if isinstance(source, Mapping) else os.path.dirname(os.path.abspath(os.fspath(source)))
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

    def surface_of(e: Dict[str, Any]) -> Any:
        from . import mesh

        if "surface" in e and "mesh" in e:
            raise ValueError("give surface or mesh, not both")
        if "mesh" in e:
            return mesh.load(os.path.join(base, e.pop("mesh")))
        spec = dict(e.pop("surface"))
        shape = spec.pop("shape", None)
        if shape not in _SHAPES:
            raise ValueError(f"surface.shape must be one of {', '.join(_SHAPES)}, got {shape!r}")
        if shape == "box" and "size" in spec:
            spec["size"] = tuple(spec["size"])
        return getattr(mesh, shape)(**spec)

    def soft_body(e: Dict[str, Any]) -> None:
        from . import mesh

        offset = e.pop("offset", (0.0, 0.0, 0.0))
        fix: List[int] = e.pop("fix", [])
        sources = [k for k in ("box", "surface", "mesh", "tets") if k in e]
        if len(sources) != 1:
            raise ValueError(f"needs exactly one of box, surface, mesh, tets; got {sources or 'none'}")
        shape_opts = {k: e.pop(k) for k in ("spacing", "method", "seed") if k in e}
        surf = None
        if "box" in e:
            spec = dict(e.pop("box"))
            tets = mesh.tet_box(tuple(spec.pop("size", (1.0, 1.0, 1.0))), tuple(spec.pop("divisions", (4, 4, 4))))
            if spec:
                raise ValueError(f"box: unknown key(s) {', '.join(map(repr, sorted(spec)))}; expected: size, divisions")
        elif "tets" in e:
            tets = mesh.load_tets(os.path.join(base, e.pop("tets")))
        else:
            surf = surface_of(e)
            if "spacing" not in shape_opts:
                raise ValueError("a surface needs a spacing for its tets")
            tets = mesh.tetrahedralize(surf, **shape_opts)
            surf = mesh.translated(surf, offset)
        tets = mesh.translated(tets, offset)
        body = b.add_soft_body(tets, surface=surf, **e)
        if fix:
            b.fix(body.particles[list(fix)])

    def obstacle_mesh(e: Dict[str, Any]) -> None:
        offset = e.pop("offset", (0.0, 0.0, 0.0))
        surf = surface_of(e)
        from . import mesh

        surf = mesh.translated(surf, offset)
        b.add_obstacle_mesh(surf.vertices, surf.triangles, **e)

    add("soft_body", soft_body)
    add("obstacle_mesh", obstacle_mesh)
    if "collisions" in data:
        col = dict(data["collisions"])
        _check_keys(f"{name}: [collisions]", col, _COLLISIONS)
        try:
            b.enable_collisions(**col)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}: [collisions]: {e}") from None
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
