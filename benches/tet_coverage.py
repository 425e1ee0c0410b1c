"""Coverage of hooke.mesh.tetrahedralize: for the procedural shapes and every OBJ mesh in a
folder (--meshes DIR, or the folder named by the environment variable HOOKE_MESHES, such
as a checkout of test scans like the cow and the bunny), both methods, at spacing = bounding-box diagonal / 25 (or
--divisions):

    python benches/tet_coverage.py [--samples 2000] [--divisions 25] [--seed 0] [--meshes DIR]

Columns: the fraction of points of the solid (sampled uniformly in the bounding box, kept
where a brute-force solid-angle sum written here gives a winding number >= 1/2) that lie in
no tet (a brute-force barycentric test over every tet, also written here); the smallest
weight of a surface vertex in hooke.mesh.embed (>= 0: every one inside a tet); the tets'
volume over the solid's (open scans: '-'), and the contract's upper bound
1 + 1.5 x spacing x area / volume; the farthest tet vertex outside the solid from the
surface, in spacings (an upper bound: the distance to a dense sampling of the triangles);
the worst dihedral angle (degrees); the time of the tetrahedralize call (best of 3).
"""

import argparse
import os
import pathlib
import time

import numpy as np
from scipy.spatial import cKDTree

import hooke

# a folder of test meshes (closed scans such as a cow and a bunny), when one is named
MESHES = os.environ.get("HOOKE_MESHES")


def winding(tris: np.ndarray, points: np.ndarray, chunk: int = 64) -> np.ndarray:
    """Generalised winding number at each point: the sum of the triangles' signed solid angles
    (van Oosterom and Strackee) over 4 pi."""
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk, None, None, :]
        d = tris[None, :, :, :] - p  # (P, T, 3, 3)
        a, b, c = d[:, :, 0], d[:, :, 1], d[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        num = np.einsum("ptk,ptk->pt", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ptk,ptk->pt", a, b) * lc + np.einsum("ptk,ptk->pt", b, c) * la
               + np.einsum("ptk,ptk->pt", c, a) * lb)
        out[s:s + chunk] = 2.0 * np.arctan2(num, den).sum(axis=1) / (4.0 * np.pi)
    return out


def solid_samples(surf, tris, n, rng):
    lo, hi = surf.vertices.min(0), surf.vertices.max(0)
    found = []
    total = 0
    while total < n:
        p = lo + (hi - lo) * rng.random((4 * n, 3))
        p = p[winding(tris, p) >= 0.5]
        found.append(p)
        total += len(p)
        if not found[0].size:
            break
    return np.concatenate(found)[:n]


def uncovered(v, t, points, chunk=4096):
    """Which points lie in no tet (barycentric weights all >= -1e-9 in some tet)."""
    inside = np.zeros(len(points), bool)
    for s in range(0, len(t), chunk):
        q = v[t[s:s + chunk]]  # (C, 4, 3)
        m = np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0], q[:, 3] - q[:, 0]], axis=-1)  # columns
        minv = np.linalg.inv(m)
        lo, hi = q.min(1), q.max(1)
        for i in np.flatnonzero(~inside):
            p = points[i]
            near = np.flatnonzero(((p >= lo - 1e-12) & (p <= hi + 1e-12)).all(1))
            if near.size == 0:
                continue
            lam = np.einsum("cij,cj->ci", minv[near], p - q[near, 0])
            w = np.concatenate([1 - lam.sum(1, keepdims=True), lam], axis=1)
            if (w.min(1) >= -1e-9).any():
                inside[i] = True
    return ~inside


def surface_samples(tris, spacing):
    """Points on every triangle, no farther than spacing / 20 apart."""
    out = [tris.reshape(-1, 3)]
    for tri in tris:
        e = max(np.linalg.norm(tri[1] - tri[0]), np.linalg.norm(tri[2] - tri[1]), np.linalg.norm(tri[0] - tri[2]))
        k = int(np.ceil(e / (spacing / 20)))
        if k < 2:
            continue
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        keep = i + j <= k
        a, b = i[keep] / k, j[keep] / k
        out.append(tri[0] + a[:, None] * (tri[1] - tri[0]) + b[:, None] * (tri[2] - tri[0]))
    return np.concatenate(out)


def row(name, surf, method, divisions, samples, seed):
    lo, hi = surf.vertices[surf.triangles].reshape(-1, 3).min(0), surf.vertices[surf.triangles].reshape(-1, 3).max(0)
    h = float(np.linalg.norm(hi - lo)) / divisions
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        tets = hooke.mesh.tetrahedralize(surf, spacing=h, method=method, seed=seed)
        best = min(best, time.perf_counter() - t0)
    v, t = tets.vertices, tets.tets
    tris = surf.vertices[surf.triangles]
    rng = np.random.default_rng(seed)
    pts = solid_samples(surf, tris, samples, rng)
    miss = uncovered(v, t, pts).mean() if len(pts) else float("nan")
    used = np.unique(surf.triangles)
    emb = hooke.mesh.embed(surf.vertices[used], tets)
    closed = surf.is_closed()
    ratio = tets.volumes().sum() / surf.volume() if closed else float("nan")
    bound = 1 + 1.5 * h * surf.area() / surf.volume() if closed else float("nan")
    outside = v[winding(tris, v) < 0.5]
    far = cKDTree(surface_samples(tris, h)).query(outside)[0].max() / h if len(outside) else 0.0
    q = tets.quality()
    vol = f"{ratio:7.3f} <= {bound:5.2f}" if closed else f"{'-':>16}"
    print(f"{name:16s} {method:9s} {h:9.3g} {len(t):7d} {miss:9.4f} {emb.weights.min():10.2e} {vol} "
          f"{far:7.2f} {q['min_dihedral']:8.2f} {best * 1e3:8.1f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--divisions", type=float, default=25.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--meshes", type=pathlib.Path, default=pathlib.Path(MESHES) if MESHES else None,
                    help="a folder of .obj surfaces to add (default: $HOOKE_MESHES)")
    args = ap.parse_args()
    shapes = [
        ("box", hooke.mesh.box((1.0, 0.6, 0.8))),
        ("sphere", hooke.mesh.sphere(0.5, 3)),
        ("torus", hooke.mesh.torus(0.5, 0.2, 40, 20)),
        ("capsule", hooke.mesh.capsule(0.2, 0.6, 24, 8)),
        ("tetrahedron", hooke.TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                      [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])),
    ]
    if args.meshes is not None and args.meshes.is_dir():
        for f in sorted(args.meshes.glob("*.obj")):
            shapes.append((f.stem, hooke.mesh.load(f)))
    else:
        print(f"({args.meshes or 'no --meshes folder'} is absent: procedural shapes only)")
    print(f"{'mesh':16s} {'method':9s} {'spacing':>9s} {'tets':>7s} {'uncovered':>9s} {'min weight':>10s} "
          f"{'volume ratio':>16s} {'out [h]':>7s} {'min dih':>8s} {'ms':>8s}")
    for name, surf in shapes:
        for method in ("bcc", "delaunay"):
            row(name, surf, method, args.divisions, args.samples, args.seed)


if __name__ == "__main__":
    main()
