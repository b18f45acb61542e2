"""The quadratic test rig of tests/python: the same experiment as an evaluator
callable (rig) and as a JSON-lines process (run as a script), so that the CLI's
process path and the Python callable path can be compared."""
import json
import sys


def rig(p):
    return {"rms": (p["kp"] - 2.0) ** 2 + 0.1, "me": abs(p["ki"] - 0.5), "st": 1.0 + 0.1 * p["kp"]}


if __name__ == "__main__":
    for line in sys.stdin:
        print(json.dumps(rig(json.loads(line)["params"])), flush=True)
