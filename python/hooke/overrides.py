"""The params of sweep runs: plain JSON values, the run id they hash to, grids of them, and the
dotted-key overrides that turn a TOML scene (:mod:`hooke.scene_file`) into each run's scene.

:mod:`hooke.sweep` runs them; the names here are also public there (``hooke.sweep.grid``,
``hooke.sweep.run_id``, ``hooke.sweep.override``).

An override key names what it replaces in the parsed scene file: ``"dt"``, ``"seconds"``,
``"integrator"``, ``"record_every"`` (short for ``"simulation.<key>"``),
``"simulation.integrator.<option>"``, ``"model.gravity"``, ``"<element>.<key>"`` for every
entry of an element table (``"springs.stiffness"``, ``"cloth.damping"``) or
``"<element>.<n>.<key>"`` for its n-th entry (from 0). An unknown key raises ``ValueError``
naming it and what was expected.

>>> scene = {"simulation": {"integrator": {"name": "implicit_euler"}}, "cloth": [{"rows": 4}]}
>>> override(scene, {"simulation.integrator.tolerance": 1e-6, "cloth.0.rows": 8})
{'simulation': {'integrator': {'name': 'implicit_euler', 'tolerance': 1e-06}}, 'cloth': [{'rows': 8}]}
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from .scene_file import _ELEMENTS, _MODEL, _SIMULATION

__all__ = ["grid", "override", "run_id"]


def _plain(value: Any, where: str = "params") -> Any:
    """``value`` as plain JSON types (numpy scalars and arrays, tuples to lists), or TypeError."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: keys must be strings, got {k!r}")
            out[k] = _plain(v, f"{where}[{k!r}]")
        return out
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v, where) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"{where}: {value!r} ({type(value).__name__}) is not a JSON value (number, string, "
                    f"bool, list or dict)")


def run_id(params: Mapping[str, Any]) -> str:
    """The id of the run of ``params``: 12 hex digits of the SHA-256 of their canonical JSON
    (keys sorted). The same params give the same id in any order and on any machine.

    >>> run_id({"dt": 1e-3})
    'ee38408767c7'
    """
    text = json.dumps(_plain(params), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def grid(axes: Optional[Mapping[str, Sequence[Any]]] = None, /, **more: Sequence[Any]) -> List[Dict[str, Any]]:
    """The Cartesian product of ``axes``: a list of params dicts.

    Axes are keyword arguments, or a mapping for keys that are not identifiers (dotted
    override keys), or both (the mapping's first). The order is that of
    ``itertools.product``: the first axis varies slowest, the last fastest; each dict has the
    axes' keys in the order given.

    >>> grid({"springs.stiffness": [1e2, 1e3]}, dt=[1e-3])
    [{'springs.stiffness': 100.0, 'dt': 0.001}, {'springs.stiffness': 1000.0, 'dt': 0.001}]
    >>> grid(dt=0.1)
    Traceback (most recent call last):
    ...
    ValueError: grid axis 'dt': expected a list of values, got 0.1
    """
    all_axes: Dict[str, Sequence[Any]] = dict(axes or {})
    for k, v in more.items():
        if k in all_axes:
            raise ValueError(f"grid axis {k!r} given twice")
        all_axes[k] = v
    values = []
    for k, v in all_axes.items():
        if isinstance(v, (str, bytes, Mapping)) or not hasattr(v, "__iter__"):
            raise ValueError(f"grid axis {k!r}: expected a list of values, got {v!r}")
        v = _plain(list(v), f"grid axis {k!r}")
        if not v:
            raise ValueError(f"grid axis {k!r} has no values")
        values.append(v)
    return [dict(zip(all_axes, combo)) for combo in itertools.product(*values)]


def _override_one(data: Dict[str, Any], key: str, value: Any) -> None:
    path = key.split(".")
    if path[0] in _SIMULATION and len(path) == 1:
        path = ["simulation", *path]
    where = f"params key {key!r}"
    table = path[0]
    if table == "simulation":
        sim = data.setdefault("simulation", {})
        if len(path) == 2 and path[1] in _SIMULATION:
            sim[path[1]] = copy.deepcopy(value)
            return
        if len(path) == 3 and path[1] == "integrator":
            integ = sim.get("integrator")
            if not isinstance(integ, dict):
                raise ValueError(f"{where}: the scene's integrator is {integ!r}, not a table; set "
                                 f"'simulation.integrator' to a table (with a name) instead")
            integ[path[2]] = copy.deepcopy(value)
            return
        raise ValueError(f"{where}: [simulation] has no key {'.'.join(path[1:])!r}; expected one of: "
                         f"{', '.join(_SIMULATION)} (or integrator.<option>)")
    if table == "model":
        if len(path) == 2 and path[1] in _MODEL:
            data.setdefault("model", {})[path[1]] = copy.deepcopy(value)
            return
        raise ValueError(f"{where}: [model] has no key {'.'.join(path[1:])!r}; expected one of: {', '.join(_MODEL)}")
    if table in _ELEMENTS:
        if len(path) not in (2, 3):
            raise ValueError(f"{where}: expected '{table}.<key>' or '{table}.<n>.<key>'")
        entries = data.get(table)
        if isinstance(entries, dict):
            entries = data[table] = [entries]
        if not entries:
            raise ValueError(f"{where}: the scene has no [[{table}]]")
        field = path[-1]
        if field not in _ELEMENTS[table]:
            raise ValueError(f"{where}: [[{table}]] has no key {field!r}; expected one of: {', '.join(_ELEMENTS[table])}")
        if len(path) == 3:
            try:
                n = int(path[1])
            except ValueError:
                raise ValueError(f"{where}: {path[1]!r} is not an entry number of [[{table}]]") from None
            if not 0 <= n < len(entries):
                raise ValueError(f"{where}: the scene has {len(entries)} [[{table}]] entries (0 to "
                                 f"{len(entries) - 1}), not {n}")
            targets = [entries[n]]
        else:
            targets = entries
        for entry in targets:
            if not isinstance(entry, dict):
                raise ValueError(f"{where}: an entry of [[{table}]] is not a table")
            entry[field] = copy.deepcopy(value)
        return
    raise ValueError(f"{where}: unknown table {table!r}; expected {', '.join(_SIMULATION)}, simulation.<key>, "
                     f"model.<key> or <element>.<key> with an element of: {', '.join(_ELEMENTS)}")


def override(scene: Mapping[str, Any], params: Mapping[str, Any]) -> Dict[str, Any]:
    """A copy of the parsed scene file ``scene`` with the values of ``params`` (dotted keys,
    see the module's doc) put in; ``scene`` is not changed. Shorter keys are applied first,
    so ``"simulation.integrator"`` (a whole table) comes before its options. An unknown key
    raises ``ValueError`` naming it and what was expected."""
    data = copy.deepcopy(dict(scene))
    params = _plain(params)
    for key in sorted(params, key=lambda k: k.count(".")):
        _override_one(data, key, params[key])
    return data
