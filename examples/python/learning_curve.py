"""Read a knowledge base and plot a frame's learning curve: the PI of every trial of the session that
learned it, and the best so far.

    PYTHONPATH=build/python python3 examples/python/learning_curve.py [--db adaptune.sqlite] [--frame ID] [--out curve.png]

Without --frame, the newest Hooke-Jeeves frame. matplotlib (Debian python3-matplotlib) is optional:
without it the curve is printed as a table instead.
"""
import argparse
import math
import sys

import adaptune


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default="adaptune.sqlite")
    parser.add_argument("--frame", type=int)
    parser.add_argument("--out", default="learning-curve.png")
    args = parser.parse_args()
    kb = adaptune.KnowledgeBase(args.db)
    frames = [f for f in kb.frames() if f["learner"] == "hooke-jeeves" and f["session"] is not None]
    if args.frame is not None:
        frames = [f for f in frames if f["id"] == args.frame]
    if not frames:
        sys.exit(f"learning_curve: no Hooke-Jeeves frame{' ' + str(args.frame) if args.frame else ''} in {args.db}")
    frame = frames[-1]
    trials = kb.trials(frame["session"])
    pi = [math.nan if t["objective"] is None else t["objective"] for t in trials]
    best, low = [], math.inf
    for x in pi:
        low = min(low, x) if not math.isnan(x) else low
        best.append(low)
    print(f"frame {frame['id']} of region {frame['region']}: session {frame['session']}, {len(trials)} trials, "
          f"PI {frame['initial_metrics'].get('pi') or pi[0]:.4g} -> {best[-1]:.4g}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed (Debian: python3-matplotlib); the curve as a table:")
        for t, x, b in zip(trials, pi, best):
            print(f"  trial {t['seq']:4d}  PI {x:10.5g}  best {b:10.5g}")
        return
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot([t["seq"] for t in trials], pi, ".", label="PI of each trial")
    ax.step([t["seq"] for t in trials], best, where="post", color="tab:red", label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("PI")
    ax.set_yscale("log")
    ax.set_title(f"{frame['region']}: frame {frame['id']}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
