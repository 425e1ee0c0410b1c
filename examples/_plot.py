"""Shared helpers of the examples: an output folder and a matplotlib figure that saves to PNG."""

import argparse
import os


def args(doc, **extra):
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=".", help="folder for the PNG (default: the current one)")
    for name, (kind, default, help_) in extra.items():
        ap.add_argument(f"--{name}", type=kind, default=default, help=help_)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    return a


def figure(*subplots, size=(7, 4.5)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(*subplots, figsize=size) if subplots else plt.subplots(figsize=size)
    return plt, fig, axes


def save(plt, fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"wrote {path}")
