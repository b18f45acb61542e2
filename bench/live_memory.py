"""A long live supervision's memory and time: the online supervisor of a program's own loop (the
Python module's Supervisor, engine::OnlineSupervisor, as `supervise --process` uses it) stepped
through many windows against the built-in scenario's knowledge base (BENCHMARKS.md).

    /usr/bin/python3 bench/live_memory.py [--windows N] [--every K] [--build build]

The knowledge base is learned first (`adaptune learn --scenario builtin`, in a temporary folder).
Every other window is intolerable in RMS, so the generated rules, the vetoes and the undos all fire.
Every K windows it prints the windows so far, the seconds and the process's peak resident memory.
"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--windows", type=int, default=80000)
    parser.add_argument("--every", type=int, default=20000)
    parser.add_argument("--build", default="build")
    args = parser.parse_args()
    sys.path.insert(0, os.path.join(args.build, "python"))
    import adaptune  # noqa: E402 (the module of the build asked for)

    with tempfile.TemporaryDirectory() as folder:
        db = os.path.join(folder, "kb.sqlite")
        subprocess.run([os.path.join(args.build, "adaptune"), "--db", db, "learn", "--scenario", "builtin"],
                       check=True, stdout=subprocess.DEVNULL)
        supervisor = adaptune.Supervisor(db)
        print("| windows | seconds | peak resident memory (MB) |")
        print("|---|---|---|")
        start = time.perf_counter()
        for k in range(1, args.windows + 1):
            rms = 0.002 if k % 2 == 0 else 0.0004
            supervisor.step(6.0 * k, rms, 0.0015, 2.9)
            if k % args.every == 0:
                peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
                print(f"| {k} | {time.perf_counter() - start:.1f} | {peak:.0f} |", flush=True)
        supervisor.end(True, "done")


if __name__ == "__main__":
    main()
