"""Implicit Euler on cloth-81: hooke's solvers against scipy.sparse (the same as `hooke bench implicit`).

    python benches/implicit.py [--sizes 81] [--steps 20] [--stiffness 1e4]
"""

from hooke.bench_implicit import main

if __name__ == "__main__":
    raise SystemExit(main())
