"""cloth-N: hooke against vectorised numpy, side by side (the same as `hooke bench`).

    python benches/cloth.py [--sizes 64 128 256 512] [--seconds 2]
"""

from hooke.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
