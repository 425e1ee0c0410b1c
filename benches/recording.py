"""Recording overhead on cloth-N (the same as `hooke bench recording`).

    python benches/recording.py [--sizes 128] [--steps 400]
"""

from hooke.bench_recording import main

if __name__ == "__main__":
    raise SystemExit(main())
