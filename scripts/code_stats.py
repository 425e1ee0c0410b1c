"""Code statistics of the Rust crates: lines of code per crate, the binding's share, the largest
files and the module import graph of each crate (with any cycles).

    python scripts/code_stats.py

"Code lines" are lines that are neither blank nor comments (`//`, `///`, `//!`), counted in
`crates/*/src` outside `#[cfg(test)]` modules; tests/, benches/ and examples/ are left out.
The import graph joins top-level module A to B when a file of A names `crate::B` (or `super::B`
from the crate root). A cycle is reported as a strongly connected component of more than one
module.
"""

from __future__ import annotations

import re
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRATES = ROOT / "crates"


def code_lines(text: str) -> int:
    """Counts code lines, skipping `#[cfg(test)]` items (a module or a function) by brace depth."""
    return len(code(text))


def code(text: str) -> list:
    """The code lines of `text`, without `#[cfg(test)]` items (a module or a function)."""
    kept = []
    skip_depth = None  # brace depth at which a cfg(test) item started
    depth = 0
    pending_test = False
    for raw in text.splitlines():
        line = raw.strip()
        if skip_depth is None and line.startswith("#[cfg(test)]"):
            pending_test = True
            continue
        opens, closes = line.count("{"), line.count("}")
        if pending_test and skip_depth is None:
            if line.endswith(";"):  # `#[cfg(test)] mod tests;`: a file of its own
                pending_test = False
                continue
            if opens:
                skip_depth = depth
                pending_test = False
        depth += opens - closes
        if skip_depth is not None:
            if depth <= skip_depth:
                skip_depth = None
            continue
        if not line or line.startswith("//"):
            continue
        kept.append(line)
    return kept


def test_files(src: Path) -> set:
    """Files included only under `#[cfg(test)] mod name;`."""
    out = set()
    for f in src.rglob("*.rs"):
        text = f.read_text()
        for m in re.finditer(r"#\[cfg\(test\)\]\s*(?:pub(?:\([a-z]+\))?\s+)?mod\s+(\w+)\s*;", text):
            name = m.group(1)
            base = f.parent if f.name in ("mod.rs", "lib.rs") else f.parent / f.stem
            for cand in (base / f"{name}.rs", base / name / "mod.rs"):
                if cand.exists():
                    out.add(cand)
    return out


def module_of(src: Path, f: Path) -> str:
    rel = f.relative_to(src)
    top = rel.parts[0]
    return top[:-3] if top.endswith(".rs") else top


def main() -> int:
    totals = {}
    sizes = []
    graphs = {}
    for crate in sorted(p for p in CRATES.iterdir() if (p / "src").is_dir()):
        src = crate / "src"
        skip = test_files(src)
        total = 0
        edges = defaultdict(set)
        for f in sorted(src.rglob("*.rs")):
            text = f.read_text()
            sizes.append((len(text.splitlines()), f.relative_to(ROOT)))
            if f in skip:
                continue
            lines = code(text)
            total += len(lines)
            a = module_of(src, f)
            if a in ("lib", "main"):
                continue
            for b in set(re.findall(r"\bcrate::(\w+)", "\n".join(lines))):
                if b != a and ((src / f"{b}.rs").exists() or (src / b).is_dir()):
                    edges[a].add(b)
        totals[crate.name] = total
        graphs[crate.name] = edges
    print("code lines per crate (outside tests):")
    for name, n in totals.items():
        print(f"  {name:10s} {n:6d}")
    below = sum(n for k, n in totals.items() if k != "py")
    if "py" in totals and below:
        print(f"  binding share: py / (the other crates) = {totals['py']} / {below} = {totals['py'] / below:.1%}")
    print("largest source files (lines):")
    for n, f in sorted(sizes, reverse=True)[:12]:
        print(f"  {n:5d} {f}")
    over = [f for n, f in sizes if n > 600]
    print(f"files over 600 lines: {len(over)}")
    cycles_found = False
    for name, edges in graphs.items():
        print(f"import graph of crates/{name} (module -> modules it uses):")
        for a in sorted(edges):
            print(f"  {a} -> {', '.join(sorted(edges[a]))}")
        for scc in sccs(edges):
            if len(scc) > 1:
                cycles_found = True
                print(f"  CYCLE: {' <-> '.join(sorted(scc))}")
    return 1 if cycles_found or over else 0


def sccs(edges: dict) -> list:
    """Tarjan's strongly connected components."""
    index, low, stack, on, out = {}, {}, [], set(), []
    nodes = set(edges) | {b for bs in edges.values() for b in bs}
    sys.setrecursionlimit(10000)

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(comp)

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out


if __name__ == "__main__":
    sys.exit(main())
