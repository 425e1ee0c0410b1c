"""Mutation fuzzing of every file reader hooke has, through its Python API.

    python benches/fuzz.py --seconds 60          # 60 s per target, prints executions per target
    python benches/fuzz.py --seconds 5 --target mcap obj

Targets: MCAP recordings (``hooke.read_recording``), OBJ, STL (ASCII and binary), PLY
(ASCII and binary), Gmsh ``.msh`` (4.1 and 2.2), VTK ``.vtu``, TetGen ``.node``/``.ele``
(``hooke.mesh.load`` / ``load_tets``) and TOML scene files (``hooke.scene_file.load_scene``).
The seed corpus is made by hooke's own writers and a few hand-written files, so it needs
nothing but the package. Each execution mutates a seed (bytes set, flipped, inserted,
deleted or repeated, the file cut, two seeds spliced) with a deterministic generator, writes
it and reads it. The contract: a reader returns, or raises ``ValueError`` (``UnicodeDecodeError``
and ``hooke.InvalidIndexError`` are ones), ``OSError`` or ``MemoryError``, and warns at
most; anything else (a Rust panic reaching Python, a ``TypeError``, an abort of the whole
process) is a failure, reported with the input that caused it (written next to the corpus).

Not coverage-guided (no instrumentation is needed, so it runs in CI); ``tests/test_fuzz.py``
runs every target for a few seconds.
"""

from __future__ import annotations

import argparse
import os
import random
import tempfile
import time
import warnings
from pathlib import Path
from typing import Callable, Dict, List, Tuple

import hooke
from hooke.scene_file import load_scene

ALLOWED = (ValueError, OSError, MemoryError)

_ASCII_STL = b"""solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid t
"""

_ASCII_PLY = b"""ply
format ascii 1.0
element vertex 4
property double x
property double y
property double z
element face 4
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
0 0 1
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
"""


def _binary_stl() -> bytes:
    import struct

    tris = [((0, 0, 0), (0, 1, 0), (1, 0, 0)), ((0, 0, 0), (1, 0, 0), (0, 0, 1)),
            ((0, 0, 0), (0, 0, 1), (0, 1, 0)), ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    out = bytearray(b"binary".ljust(80, b"\0")) + struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v) for v in t) + b"\0\0"
    return bytes(out)


def corpus(folder: Path) -> Dict[str, List[bytes]]:
    """Seed files per target, made by hooke's writers in ``folder``."""
    seeds: Dict[str, List[bytes]] = {}
    surf = hooke.mesh.box((1.0, 0.5, 0.8))
    for ext in ("obj", "ply"):
        p = folder / f"seed.{ext}"
        hooke._native.mesh_save(surf, str(p))
        seeds.setdefault(ext, []).append(p.read_bytes())
    seeds["ply"].append(_ASCII_PLY)
    seeds["stl"] = [_ASCII_STL, _binary_stl()]
    tets = hooke.mesh.tet_box((1.0, 1.0, 1.0), (2, 1, 1))
    for ext in ("msh", "vtu", "node"):
        p = folder / f"seed.{ext}"
        hooke.mesh.save_tets(tets, p)
        seeds[ext] = [p.read_bytes()]
    seeds["ele"] = [(folder / "seed.ele").read_bytes()]
    b = hooke.ModelBuilder()
    b.add_rope((0, 1, 0), (1, 1, 0), segments=4)
    sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
    for compression in ("lz4", "zstd", None):
        p = folder / f"seed-{compression}.mcap"
        with hooke.Recorder(p, sim, every=50, compression=compression) as rec:
            sim.run(seconds=0.2, recorder=rec, progress=False)
        seeds.setdefault("mcap", []).append(p.read_bytes())
    scenes = Path(__file__).resolve().parent.parent / "scenes"
    seeds["toml"] = [p.read_bytes() for p in sorted(scenes.glob("*.toml"))] or [
        b'[simulation]\nintegrator = "rk4"\ndt = 1e-3\n[[rope]]\nstart = [0, 1, 0]\nend = [1, 1, 0]\nsegments = 4\n'
    ]
    return seeds


def _readers(folder: Path) -> Dict[str, Tuple[str, Callable[[Path], object]]]:
    def scene(path: Path) -> object:
        return load_scene(path)

    def node(path: Path) -> object:  # the .node mutated, its .ele intact
        (path.with_suffix(".ele")).write_bytes((folder / "seed.ele").read_bytes())
        return hooke.mesh.load_tets(path)

    def ele(path: Path) -> object:  # the .ele mutated, its .node intact
        (path.with_suffix(".node")).write_bytes((folder / "seed.node").read_bytes())
        return hooke.mesh.load_tets(path)

    return {
        "mcap": ("mcap", hooke.read_recording),
        "obj": ("obj", hooke.mesh.load),
        "stl": ("stl", hooke.mesh.load),
        "ply": ("ply", hooke.mesh.load),
        "msh": ("msh", hooke.mesh.load_tets),
        "vtu": ("vtu", hooke.mesh.load_tets),
        "node": ("node", node),
        "ele": ("ele", ele),
        "toml": ("toml", scene),
    }


def mutate(rng: random.Random, data: bytes, other: bytes) -> bytes:
    """One to four random edits of ``data``."""
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        k = rng.randrange(len(b)) if b else 0
        if op == 0 and b:
            b[k] = rng.choice((0x00, 0xFF, 0x7F, 0x80, ord("9"), ord("-"), ord("\n"), ord(" "), ord("e")))
        elif op == 1 and b:
            b[k] ^= 1 << rng.randrange(8)
        elif op == 2:
            b[k:k] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 3 and b:
            del b[k:k + rng.randint(1, 16)]
        elif op == 4 and b:
            b = b[:k]
        elif op == 5 and b:
            n = rng.randint(1, 64)
            b[k:k] = b[k:k + n] * rng.randint(1, 4)
        elif op == 6 and other:
            j = rng.randrange(len(other))
            b = b[:k] + bytearray(other[j:])
    return bytes(b)


def run(targets: List[str], seconds: float, seed: int = 0, out: Path | None = None) -> Dict[str, Dict[str, int]]:
    """Fuzzes each target for ``seconds``; returns counts per target (executions, ok, refused).

    Raises ``AssertionError`` naming the target and the saved input at the first failure.
    """
    work = Path(tempfile.mkdtemp(prefix="hooke-fuzz-"))
    seeds = corpus(work)
    readers = _readers(work)
    results: Dict[str, Dict[str, int]] = {}
    for name in targets:
        ext, read = readers[name]
        rng = random.Random(f"{seed}-{name}")
        pool = seeds[name]
        path = work / f"input.{ext}"
        counts = {"executions": 0, "ok": 0, "refused": 0}
        stop = time.perf_counter() + seconds
        while time.perf_counter() < stop:
            data = mutate(rng, rng.choice(pool), rng.choice(pool))
            path.write_bytes(data)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    read(path)
                    counts["ok"] += 1
                except ALLOWED:
                    counts["refused"] += 1
                except BaseException as e:  # noqa: BLE001 - the point: nothing else may escape
                    if isinstance(e, KeyboardInterrupt):
                        raise
                    keep = (out or work) / f"crash-{name}-{counts['executions']}.{ext}"
                    keep.write_bytes(data)
                    raise AssertionError(f"{name}: {type(e).__name__}: {e} (input saved as {keep})") from e
            counts["executions"] += 1
        results[name] = counts
    return results


def main(argv: List[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="time per target (default 60)")
    parser.add_argument("--target", nargs="+", default=None, help="targets (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    targets = args.target or list(_readers(Path(".")))
    results = run(targets, args.seconds, args.seed, Path(os.getcwd()))
    print(f"{'target':<8} {'executions':>11} {'exec/s':>8} {'read':>8} {'refused':>8}")
    for name, c in results.items():
        print(f"{name:<8} {c['executions']:>11} {c['executions'] / args.seconds:>8.0f} {c['ok']:>8} {c['refused']:>8}")
    print("no crash, no panic, no unexpected exception")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
