#!/usr/bin/env python3
"""Mutations of topology/yale_juggler.toml, each refused in one line naming the file.

Kinds of mutation: a line deleted, a value swapped for one of another type, a number made
non-finite, huge or fractional, the file cut short. A mutation is *known invalid* only
when its invalidity follows from the format (docs/topology.md), not from what the
loader happens to do:
  - deleting a required key (a processor's id, a link's a or b, a process's name, type or
    processor, a channel's from or to) or any section header (its keys then fall into
    the table before, where they are duplicates or unknown);
  - a string, number, boolean, array or table where the file's key wants another type;
  - nan, inf, -inf, 1e300, -1e300 or 2^63-1 for any number (every number has a finite range), or
    a fraction where an integer is meant (camera, joint);
  - cutting the file anywhere before the end of the last channel's 'to' (that channel,
    or a port of it, is then missing or a string is left open).
A known-invalid mutation must give exit status 2, nothing on stdout and exactly one
line on stderr that starts with the mutated file's name and line:col. Any other
mutation may be valid (exit 0) or refused the same way; nothing else is allowed (no
crash, no second line, no other status). Every tenth known-invalid file is also given
to `patchpanel run`, which must say the same as `topo`.

There are some 1,400 mutations; to keep the suite near a minute every eighth is tried,
all of them with PATCHPANEL_MUTATIONS=all.

usage: mutation_test.py PATCHPANEL YALE_TOML WORKDIR
"""
import os
import re
import shutil
import subprocess
import sys

REQUIRED = {"processor": {"id"}, "link": {"a", "b"}, "process": {"name", "type", "processor"}, "channel": {"from", "to"}}
NUMBER = re.compile(r"(?<![\w.\"])-?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.\"])")


def code(line):
    """The line without its comment (the file has no '#' inside strings)."""
    return line.split("#", 1)[0].rstrip()


def mutations(lines):
    """Yields (name, text, known_invalid)."""
    section = None
    last_to_end = None
    offset = 0
    for i, line in enumerate(lines):
        c = code(line)
        header = re.fullmatch(r"\[\[?(\w+)\]\]?", c.strip())
        if header:
            section = header.group(1)
        key = re.match(r"(\w+) = (.*)", c)
        if section == "channel" and key and key.group(1) == "to":
            last_to_end = offset + len(line.rstrip("\n"))
        offset += len(line)
        rest = lines[:i] + lines[i + 1:]
        # Deletions.
        known = bool(header) or bool(key and key.group(1) in REQUIRED.get(section, set()))
        yield f"delete-{i + 1:03}", "".join(rest), known
        if not key:
            continue
        name, value = key.group(1), key.group(2)
        def swap(new_value, tag, known=True, i=i, name=name):
            return f"swap-{i + 1:03}-{tag}", "".join(lines[:i] + [f"{name} = {new_value}\n"] + lines[i + 1:]), known
        # Type swaps.
        if value.startswith('"'):
            yield swap("7", "int")
            yield swap("true", "bool")
        elif value.startswith("["):
            yield swap('"[0.5, 0.0, 0.68]"', "string")
        elif value.startswith("{"):
            yield swap("7", "int")
            for m in re.finditer(r"(\w+) = ([^,}]+)", value):
                inner = value[:m.start(2)] + '"' + m.group(2).strip() + '"' + value[m.end(2):]
                yield swap(inner, f"{m.group(1)}-string")
        elif value in ("true", "false"):
            yield swap("1", "int")
        elif NUMBER.fullmatch(value):
            yield swap(f'"{value}"', "string")
        # Numbers: non-finite, huge, and fractions where an integer is meant.
        for k, m in enumerate(NUMBER.finditer("" if value.startswith('"') else value)):
            # (bigint: an integer past 2^53, which toml++ will not give as a double)
            for tag, new in (("nan", "nan"), ("inf", "inf"), ("-inf", "-inf"), ("huge", "1e300"), ("-huge", "-1e300"),
                             ("bigint", "9223372036854775807")):
                yield swap(value[:m.start()] + new + value[m.end():], f"n{k}-{tag}")
            if re.search(r"\b(camera|joint) = $", value[:m.start()]):
                yield swap(value[:m.start()] + m.group(0) + ".5" + value[m.end():], f"n{k}-fraction")
    # Truncations: every 37th byte, and at each line's end.
    text = "".join(lines)
    cuts = sorted(set(range(0, len(text), 37)) | {m.end() for m in re.finditer("\n", text)})
    for n in cuts:
        if n < len(text):
            yield f"cut-{n:05}", text[:n], n < last_to_end


def one_line_naming(stderr, name):
    return re.fullmatch(re.escape(name) + r":\d+:\d+: [^\n]*\n", stderr) is not None


def main():
    patchpanel, source, work = os.path.abspath(sys.argv[1]), sys.argv[2], sys.argv[3]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    with open(source, encoding="utf-8") as f:
        lines = f.readlines()
    failures, counts = [], {"known": 0, "other": 0, "other_valid": 0}
    known_seen = 0
    stride = 1 if os.environ.get("PATCHPANEL_MUTATIONS") == "all" else 8
    for index, (name, text, known) in enumerate(mutations(lines)):
        if index % stride:
            continue
        file = name + ".toml"
        with open(os.path.join(work, file), "w", encoding="utf-8") as f:
            f.write(text)
        commands = [["topo", file]]
        if known:
            known_seen += 1
            if known_seen % 10 == 0:
                commands.append(["run", file, "--duration", "0.01", "--quiet"])
        said = []
        for command in commands:
            p = subprocess.run([patchpanel] + command, cwd=work, capture_output=True, timeout=30)
            err = p.stderr.decode("utf-8", "replace")
            said.append(err)
            refused = p.returncode == 2 and not p.stdout and one_line_naming(err, file)
            if known and not refused:
                failures.append(f"{' '.join(command)} (known invalid): exit {p.returncode}, stderr {err!r}")
            elif not known and not refused and not (p.returncode == 0 and command[0] == "topo" and not err):
                failures.append(f"{' '.join(command)}: exit {p.returncode}, stderr {err!r}")
            elif not known and p.returncode == 0:
                counts["other_valid"] += 1
        if len(said) == 2 and said[0] != said[1]:
            failures.append(f"{file}: topo said {said[0]!r} but run said {said[1]!r}")
        counts["known" if known else "other"] += 1
        if not failures or not failures[-1].startswith(file):
            os.remove(os.path.join(work, file))
    for f in failures[:50]:
        print(f)
    print(f"{counts['known']} known-invalid mutations, {counts['other']} others ({counts['other_valid']} of them valid); "
          f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
