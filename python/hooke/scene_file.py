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

# The type of every key: "float" (a number, not a bool), "int" (an integer, not a bool or 2.5),
# "count" (an int >= 1), "index" (an int >= 0), "indices" (a list of those), "vec3" / "vec2"
# (a list of 3 / 2 numbers), "bool", "str", "table", "str|table". Checked before the builder
# sees a value, so that nothing is coerced in silence (true is not 1.0, 2.5 is not 2, -1 is
# not the last particle).
_FLOAT, _VEC3 = "float", "vec3"
_TYPES: Dict[str, Dict[str, str]] = {
    "particles": {"position": _VEC3, "mass": _FLOAT, "velocity": _VEC3, "fixed": "bool"},
    "springs": {"i": "index", "j": "index", "stiffness": _FLOAT, "damping": _FLOAT, "rest_length": _FLOAT},
    "anchors": {"i": "index", "target": _VEC3, "stiffness": _FLOAT, "damping": _FLOAT},
    "constraints": {"i": "index", "j": "index", "length": _FLOAT, "kind": "str"},
    "cloth": {"rows": "count", "cols": "count", "size": "vec2", "origin": _VEC3, "mass": _FLOAT,
              "stiffness": _FLOAT, "damping": _FLOAT, "structural": "bool", "shear": "bool", "bend": "bool",
              "anchor_stiffness": _FLOAT, "fix": "indices"},
    "rope": {"start": _VEC3, "end": _VEC3, "segments": "count", "mass": _FLOAT, "stiffness": _FLOAT,
             "damping": _FLOAT, "fix": "indices"},
    "plane": {"point": _VEC3, "normal": _VEC3, "stiffness": _FLOAT, "damping": _FLOAT, "friction": _FLOAT},
    "sphere": {"center": _VEC3, "radius": _FLOAT, "stiffness": _FLOAT, "damping": _FLOAT, "friction": _FLOAT},
    "soft_body": {"box": "table", "surface": "table", "mesh": "str", "tets": "str", "spacing": _FLOAT,
                  "method": "str", "seed": "index", "offset": _VEC3, "density": _FLOAT, "stiffness": _FLOAT,
                  "damping": _FLOAT, "fix": "indices"},
    "obstacle_mesh": {"surface": "table", "mesh": "str", "offset": _VEC3, "stiffness": _FLOAT, "damping": _FLOAT},
    "collisions": {"stiffness": _FLOAT, "damping": _FLOAT, "self_collisions": "bool", "cell_size": _FLOAT,
                   "friction": _FLOAT},
    "simulation": {"integrator": "str|table", "dt": _FLOAT, "seconds": _FLOAT, "record_every": "count"},
    "model": {"gravity": _VEC3, "spring_law": "str", "fix": "indices"},
}
_SHAPE_TYPES: Dict[str, Dict[str, str]] = {
    "box": {"size": _VEC3},
    "sphere": {"radius": _FLOAT, "subdivisions": "index"},
    "torus": {"major_radius": _FLOAT, "minor_radius": _FLOAT, "segments": "count", "sides": "count"},
    "capsule": {"radius": _FLOAT, "length": _FLOAT, "segments": "count", "rings": "count"},
}
_EXPECTED = {
    "float": "a number", "int": "an integer", "count": "an integer >= 1", "index": "an integer >= 0",
    "indices": "a list of integers >= 0", "vec3": "a list of 3 numbers", "vec2": "a list of 2 numbers",
    "bool": "true or false", "str": "a string", "table": "a table", "str|table": "a name or a table",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _fits(kind: str, v: Any) -> bool:
    if kind == "float":
        return _is_number(v)
    if kind == "int":
        return _is_int(v)
    if kind == "count":
        return _is_int(v) and v >= 1
    if kind == "index":
        return _is_int(v) and v >= 0
    if kind == "indices":
        return isinstance(v, list) and all(_is_int(k) and k >= 0 for k in v)
    if kind in ("vec3", "vec2"):
        return isinstance(v, list) and len(v) == int(kind[-1]) and all(_is_number(c) for c in v)
    if kind == "bool":
        return isinstance(v, bool)
    if kind == "str":
        return isinstance(v, str)
    if kind == "table":
        return isinstance(v, Mapping)
    return isinstance(v, (str, Mapping))  # str|table


def _describe(v: Any) -> str:
    text = repr(v) if not isinstance(v, Mapping) else "a table"
    return text if len(text) <= 40 else text[:37] + "..."


def _check_types(where: str, table: Mapping[str, Any], types: Mapping[str, str]) -> None:
    """Raises ``ValueError`` naming the key, what it expects and what it got."""
    for key, value in table.items():
        kind = types.get(key)
        if kind is not None and not _fits(kind, value):
            raise ValueError(f"{where}: {key} must be {_EXPECTED[kind]}, got {_describe(value)}")


def _check_local(fix: List[int], count: int, what: str) -> None:
    bad = [k for k in fix if k >= count]
    if bad:
        raise ValueError(f"fix index {bad[0]} is out of range for {what} of {count} particles "
                         f"(local indices 0 to {count - 1})")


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
        cls = {"implicit_euler": ImplicitEuler, "verlet": Verlet}.get(name)
        if cls is not None:
            try:
                return cls(**opts)
            except TypeError as e:
                # name the key: the first option that the class refuses on its own
                for key, value in opts.items():
                    try:
                        cls(**{key: value})
                    except TypeError as one:
                        raise ValueError(f"{where}.integrator: {key}: {one} (got {_describe(value)})") from None
                    except ValueError:
                        pass
                raise ValueError(f"{where}.integrator: {e}") from None
        raise ValueError(f"{where}.integrator: name must be \"implicit_euler\" or \"verlet\" in a table, got {name!r}")
    raise ValueError(f"{where}.integrator: expected a name or a table, got {type(spec).__name__}")


def load_scene(source: Union[str, "os.PathLike[str]", Mapping[str, Any]]) -> Tuple[Model, Dict[str, Any]]:
    """Builds the model of a scene file (a path, or the parsed dict) and returns it with the
    run options: ``integrator``, ``dt``, ``seconds`` and ``record_every`` (None: 30 frames/s)."""
    name = "scene" if isinstance(source, Mapping) else os.fspath(source)
    data = dict(source) if isinstance(source, Mapping) else _read(source)
    _check_keys(name, data, ("simulation", "model", "collisions", *_ELEMENTS))
    for table in ("simulation", "model", "collisions"):
        if table in data and not isinstance(data[table], Mapping):
            raise ValueError(f"{name}: [{table}] must be a table, got {_describe(data[table])}")
    for kind in _ELEMENTS:
        entries = data.get(kind, [])
        if not isinstance(entries, (list, Mapping)):
            raise ValueError(f"{name}: [[{kind}]] must be a table or a list of tables, got {_describe(entries)}")
    base = "." if isinstance(source, Mapping) else os.path.dirname(os.path.abspath(os.fspath(source)))
    sim = dict(data.get("simulation", {}))
    _check_keys(f"{name}: [simulation]", sim, _SIMULATION)
    _check_types(f"{name}: [simulation]", sim, _TYPES["simulation"])
    for key in ("dt", "seconds"):
        if key in sim and not (sim[key] > 0 and sim[key] < float("inf")):
            raise ValueError(f"{name}: [simulation]: {key} must be finite and > 0, got {sim[key]!r}")
    mod = dict(data.get("model", {}))
    _check_keys(f"{name}: [model]", mod, _MODEL)
    _check_types(f"{name}: [model]", mod, _TYPES["model"])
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
            _check_types(where, entry, _TYPES[kind])
            try:
                call(dict(entry))
            except (TypeError, ValueError, IndexError) as e:
                raise ValueError(f"{where}: {e}") from None

    def particle(e: Dict[str, Any]) -> None:
        fixed = e.pop("fixed", False)
        i = b.add_particle(**e)
        if fixed:
            b.fix([i])

    def body(method: Any) -> Any:
        def call(e: Dict[str, Any]) -> None:
            fix: List[int] = e.pop("fix", [])
            created = method(**e)
            _check_local(fix, len(created.particles), "a body")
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
        if "surface" not in e and "mesh" not in e:
            raise ValueError("needs a surface = {shape = ...} or a mesh = \"file\"")
        if "mesh" in e:
            return mesh.load(os.path.join(base, e.pop("mesh")))
        spec = dict(e.pop("surface"))
        shape = spec.pop("shape", None)
        if shape not in _SHAPES:
            raise ValueError(f"surface.shape must be one of {', '.join(_SHAPES)}, got {shape!r}")
        _check_keys(f"surface ({shape})", spec, tuple(_SHAPE_TYPES[shape]))
        _check_types(f"surface ({shape})", spec, _SHAPE_TYPES[shape])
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
            _check_keys("box", spec, ("size", "divisions"))
            _check_types("box", spec, {"size": _VEC3})
            divisions = spec.get("divisions", [4, 4, 4])
            if not (isinstance(divisions, list) and len(divisions) == 3 and all(_is_int(d) and d >= 1 for d in divisions)):
                raise ValueError(f"box: divisions must be a list of 3 integers >= 1, got {_describe(divisions)}")
            tets = mesh.tet_box(tuple(spec.get("size", (1.0, 1.0, 1.0))), tuple(divisions))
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
        _check_local(fix, len(body.particles), "a soft body")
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
        _check_types(f"{name}: [collisions]", col, _TYPES["collisions"])
        try:
            b.enable_collisions(**col)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}: [collisions]: {e}") from None
    if mod.get("fix"):
        try:
            b.fix(mod["fix"])
        except (ValueError, IndexError) as e:
            raise ValueError(f"{name}: [model] fix: {e}") from None
    try:
        model = b.build()
    except (ValueError, IndexError) as e:
        raise ValueError(f"{name}: {e}") from None
    from . import INTEGRATORS

    integrator = _integrator(f"{name}: [simulation]", sim.get("integrator", "rk4"))
    if isinstance(integrator, str) and integrator not in INTEGRATORS:
        raise ValueError(f"{name}: [simulation]: integrator must be one of {', '.join(INTEGRATORS)}, "
                         f"got {integrator!r}")
    opts = {
        "integrator": integrator,
        "dt": float(sim.get("dt", 1e-3)),
        "seconds": float(sim.get("seconds", 1.0)),
        "record_every": sim.get("record_every"),
    }
    return model, opts
