"""How long one start of a program takes, for programs started once per experiment (BENCHMARKS.md).

Each program is started N times in a row (subprocess.run, output discarded) and the median taken; the
programs take turns, R rounds, and the median of each program's R medians is printed beside the rounds
(the machine is shared: a quiet round and a busy one differ by more than the programs do).

    /usr/bin/python3 bench/startup.py [--starts N] [--rounds R] [PROGRAM ...]

A PROGRAM is a command line in one argument ("build/adaptune --version"); by default /bin/true and
build/adaptune --version. Each program's shared objects (as the dynamic loader lists them) are printed
under the table.
"""
import argparse
import shlex
import statistics
import subprocess
import time


def median_start(command, starts):
    times = []
    for _ in range(starts):
        start = time.perf_counter()
        subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def shared_objects(program):
    listing = subprocess.run(["ldd", program], capture_output=True, text=True).stdout
    return [line.split()[0] for line in listing.splitlines() if line.strip()]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("programs", nargs="*", default=["/bin/true", "build/adaptune --version"])
    args = parser.parse_args()
    commands = [shlex.split(p) for p in args.programs]
    rounds = {p: [] for p in args.programs}
    for _ in range(args.rounds):
        for program, command in zip(args.programs, commands):
            rounds[program].append(median_start(command, args.starts) * 1e3)
    print(f"| program | median start (ms) | rounds (ms) |")
    print(f"|---|---|---|")
    for program in args.programs:
        each = ", ".join(f"{r:.2f}" for r in rounds[program])
        print(f"| `{program}` | {statistics.median(rounds[program]):.2f} | {each} |")
    print()
    for program, command in zip(args.programs, commands):
        objects = shared_objects(command[0])
        print(f"{program}: {len(objects)} shared objects: {' '.join(objects)}")


if __name__ == "__main__":
    main()
