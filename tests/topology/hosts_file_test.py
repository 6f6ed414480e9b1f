#!/usr/bin/env python3
"""topology/yale_juggler_hosts.toml is topology/yale_juggler.toml on three hosts, and nothing else.

Takes the hosts out of the three-host file (its [[host]] tables, [network]'s domain and
lease, each processor's host) and requires what is left to equal the one-host file,
value for value; checks which processors each host holds (docs/topology.md gives the
reasons); and has `patchpanel topo` accept the file and list its hosts.

usage: hosts_file_test.py PATCHPANEL TOPOLOGY_DIR
"""
import os
import subprocess
import sys
import tomllib

PLACEMENT = {
    "vision": {"20", "21", "30", "31"},
    "control": {"00", "10", "11", "12", "ui"},
    "arm": {"a1", "a2", "a3", "world"},
}


def main():
    patchpanel, topology = os.path.abspath(sys.argv[1]), sys.argv[2]
    failures = []
    with open(os.path.join(topology, "yale_juggler.toml"), "rb") as f:
        one = tomllib.load(f)
    path = os.path.join(topology, "yale_juggler_hosts.toml")
    with open(path, "rb") as f:
        three = tomllib.load(f)

    hosts = three.pop("host", [])
    if [h["name"] for h in hosts] != list(PLACEMENT):
        failures.append(f"hosts {[h['name'] for h in hosts]}, expected {list(PLACEMENT)}")
    if any(h.get("address", "127.0.0.1") != "127.0.0.1" for h in hosts):
        failures.append("every host should be at 127.0.0.1")
    if any("participant" in h for h in hosts):
        failures.append("participant indices should be the defaults (each host's place)")
    for key in ("domain", "lease_ms"):
        three["network"].pop(key, None)
    placed = {}
    for p in three["processor"]:
        placed.setdefault(p.pop("host", None), set()).add(p["id"])
    if placed != PLACEMENT:
        failures.append(f"processors by host {placed}, expected {PLACEMENT}")
    if three != one:
        keys = sorted(k for k in set(one) | set(three) if one.get(k) != three.get(k))
        failures.append(f"apart from its hosts the file differs from yale_juggler.toml in: {keys}")

    p = subprocess.run([patchpanel, "topo", path], capture_output=True, timeout=30)
    out = p.stdout.decode("utf-8", "replace")
    if p.returncode != 0 or "3 hosts, domain 17, lease 50 ms:" not in out or "channels between hosts:" not in out:
        failures.append(f"patchpanel topo: exit {p.returncode}, stdout {out!r}, stderr {p.stderr!r}")

    for f in failures:
        print(f)
    print(f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
