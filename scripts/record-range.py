#!/usr/bin/env python3
"""Run one `nfoc range --json` rung and keep it as a recorded ladder rung (results/ranges/).

Usage: scripts/record-range.py [--commit C] CLAIM OUT.json -- nfoc range ... --json [--progress]

Writes OUT.json in the format of include/nfoc/twr/recorded_ranges.hpp: the claim id, the command
as run, the commit its nfoc was built from (as the range's JSON states it, `build.commit`; for a
binary too old to say, --commit C, or else this working tree's HEAD with "+dirty" when it has
changes), the machine (cores, memory, load when it started), the wall time, the range's JSON
unchanged and its --progress lines.
The run's stderr is also passed through as it comes, so a search of hours can be watched.
"""
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time


def commit():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine():
    mem = "?"
    try:
        with open("/proc/meminfo") as f:
            kib = int(f.readline().split()[1])
        mem = f"{kib / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{os.cpu_count()} cores, {mem}, load {load:.2f} at the start"


def main(argv):
    built = None
    if len(argv) >= 2 and argv[0] == "--commit":
        built, argv = argv[1], argv[2:]
    if len(argv) < 4 or argv[2] != "--":
        sys.exit(__doc__.strip().splitlines()[2])
    claim, out, cmd = argv[0], argv[1], argv[3:]
    if "--json" not in cmd:
        sys.exit("record-range: the command must print JSON (--json)")
    record = {"claim": claim, "command": shlex.join(["nfoc"] + cmd[1:]), "machine": machine()}
    head = commit()  # the tree as the run starts, for a binary that does not state its commit
    start = time.monotonic()
    # stdout to a file: a pipe read only after stderr closes could fill and stall the run.
    with tempfile.TemporaryFile("w+") as result:
        proc = subprocess.Popen(cmd, stdout=result, stderr=subprocess.PIPE, text=True)
        progress = []
        for line in proc.stderr:
            sys.stderr.write(line)
            sys.stderr.flush()
            if line.startswith("range: "):
                progress.append(line.rstrip("\n"))
        proc.wait()
        result.seek(0)
        stdout = result.read()
    if proc.returncode != 0:
        sys.exit(f"record-range: the command exited with {proc.returncode}; nothing written")
    record["wall_s"] = round(time.monotonic() - start, 3)
    record["range"] = json.loads(stdout)
    stated = record["range"].get("build", {}).get("commit")
    if stated == "unknown":  # built outside a git checkout
        stated = None
    if stated and built and stated != built:
        sys.exit(f"record-range: --commit {built}, but the binary says it was built from {stated};"
                 " nothing written")
    record["commit"] = stated or built or head
    record["progress"] = progress
    with open(out, "w") as f:
        json.dump(record, f, indent=1, sort_keys=True)
        f.write("\n")


if __name__ == "__main__":
    main(sys.argv[1:])
