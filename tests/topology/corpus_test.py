#!/usr/bin/env python3
"""Broken topology files, each with the one line it must give (tests/topology/broken/EXPECTED).

Both `patchpanel topo` and `patchpanel run` must refuse every file the same way: exit
status 2, nothing on stdout, exactly the expected line on stderr. They run one
validation, so what one accepts the other accepts.

usage: corpus_test.py PATCHPANEL CORPUS_DIR
"""
import os
import subprocess
import sys


def main():
    patchpanel, corpus = os.path.abspath(sys.argv[1]), sys.argv[2]
    failures = []
    with open(os.path.join(corpus, "EXPECTED"), encoding="utf-8") as f:
        cases = [line.rstrip("\n") for line in f if line.strip() and not line.startswith("#")]
    names = {c.split(":", 1)[0] for c in cases}
    on_disk = {n for n in os.listdir(corpus) if n.endswith(".toml")}
    if names != on_disk:
        failures.append(f"EXPECTED and the files differ: {sorted(names ^ on_disk)}")
    for expected in cases:
        name = expected.split(":", 1)[0]
        for command in (["topo", name], ["run", name, "--duration", "0.01", "--quiet"]):
            p = subprocess.run([patchpanel] + command, cwd=corpus, capture_output=True, timeout=30)
            err = p.stderr.decode("utf-8", "replace")
            if p.returncode != 2 or p.stdout or err != expected + "\n":
                failures.append(f"{' '.join(command)}: exit {p.returncode}, stdout {p.stdout[:80]!r}, stderr {err!r}; "
                                f"expected exit 2 and {expected!r}")
    for f in failures:
        print(f)
    print(f"{len(cases)} files, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
