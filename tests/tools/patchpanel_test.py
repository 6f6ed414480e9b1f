#!/usr/bin/env python3
"""`patchpanel` as a user runs it: bad input refused up front in one line, no hang.

usage: patchpanel_test.py CASE PATCHPANEL SOURCE_DIR WORK_DIR
Each CASE is one ctest test (tests/CMakeLists.txt); every command runs under a timeout.
"""
import os
import resource
import signal
import subprocess
import sys
import time

PATCHPANEL = SOURCE = None
failures = []


def pp(*args, timeout=30, stdout=subprocess.PIPE):
    try:
        p = subprocess.run([PATCHPANEL, *args], stdout=stdout, stderr=subprocess.PIPE, timeout=timeout)
    except subprocess.TimeoutExpired:
        failures.append(f"patchpanel {' '.join(args)}: still running after {timeout} s (killed)")
        return None, "", ""
    return p.returncode, (p.stdout or b"").decode("utf-8", "replace"), p.stderr.decode("utf-8", "replace")


def expect(args, status, line, **kw):
    """`patchpanel args` exits with `status` and says exactly `line` on stderr."""
    got = pp(*args, **kw)
    if got[0] != status or got[2] != line + "\n":
        failures.append(f"patchpanel {' '.join(args)}: exit {got[0]}, stderr {got[2]!r}; expected exit {status} and {line!r}")
    return got


def yale():
    return os.path.join(SOURCE, "topology", "yale_juggler.toml")


def case_numbers():
    """--duration nan loops for ever today; every number option is finite and in range."""
    run = ["run", yale(), "--quiet"]
    for v in ("nan", "inf", "-inf", "1e23", "0", "1s", " 1"):
        expect(run + ["--duration", v], 2,
               f"patchpanel: --duration: '{v}' is not a number from 0.001 to 10000000; see 'patchpanel --help'")
    expect(run + ["--clock", "realtime", "--spin-us", "nan"], 2,
           "patchpanel: --spin-us: 'nan' is not a number from 0 to 100000; see 'patchpanel --help'")
    expect(["trials", yale(), "--duration", "nan"], 2,
           "patchpanel: --duration: 'nan' is not a number from 1 to 100000; see 'patchpanel --help'")
    expect(["trials", yale(), "--z-min", "nan"], 2,
           "patchpanel: --z-min: 'nan' is not a number from 0.1 to 2; see 'patchpanel --help'")


def case_integers():
    """--seed -1, 2^64 and 1e23 all became 2^64-1."""
    run = ["run", yale(), "--quiet", "--duration", "0.01"]
    for v in ("-1", "18446744073709551616", "1e23", "0x10", "+1", "1.0", ""):
        expect(run + ["--seed", v], 2,
               f"patchpanel: --seed: '{v}' is not a whole number from 0 to 18446744073709551615; see 'patchpanel --help'")
    status, _, err = pp(*run, "--seed", "18446744073709551615")
    if status != 0:
        failures.append(f"--seed 2^64-1: exit {status}, {err!r}")
    expect(["run", yale(), "--clock", "realtime", "--threads", "-1"], 2,
           "patchpanel: --threads: '-1' is not a whole number from 0 to 256; see 'patchpanel --help'")
    expect(["commstime", "--loops", "1e3"], 2,
           "patchpanel: --loops: '1e3' is not a whole number from 1 to 1099511627776; see 'patchpanel --help'")


def case_impulse():
    """--impulse took 1,0,0,0,9 and 1,0,0,0junk; a NaN time stalled the plant's clock."""
    for v in ("1,0,0,0,9", "1,0,0,0junk", "1,0,0", "nan,0,0,0", "1,inf,0,0", "-1,0,0,0", "1,0,0,1e9", "1,,0,0"):
        expect(["run", yale(), "--quiet", "--impulse", v], 2,
               f"patchpanel: --impulse: '{v}' is not T,DVX,DVY,DVZ: four numbers, T from 0 to 10000000 s, each DV from "
               f"-100 to 100 m/s, like 10.3,0.3,0,0; see 'patchpanel --help'")
    status, _, err = pp("run", yale(), "--quiet", "--duration", "0.5", "--impulse", "0.2,0.1,0,0")
    if status != 0:
        failures.append(f"a good --impulse: exit {status}, {err!r}")


def case_figure_png():
    """--figure f.jpg wrote a PNG."""
    expect(["run", yale(), "--quiet", "--figure", "f.jpg"], 2,
           "patchpanel: --figure: 'f.jpg' does not end in .png; only PNG is written; see 'patchpanel --help'")
    if os.path.exists("f.jpg"):
        failures.append("f.jpg was written")


def case_outputs_first():
    """A bad output path is found before the run starts (a real-time run of 60 s), exit 2."""
    missing = os.path.join(os.getcwd(), "no", "such", "dir")
    for option, name in (("--summary-json", "s.json"), ("--figure", "f.png"), ("--log", "l.csv"), ("--trace", "t.json")):
        start = time.monotonic()
        expect(["run", yale(), "--clock", "realtime", "--duration", "60", "--quiet", option, os.path.join(missing, name)], 2,
               f"patchpanel: {option}: cannot open '{os.path.join(missing, name)}': No such file or directory")
        if time.monotonic() - start > 5:
            failures.append(f"{option}: refused only after {time.monotonic() - start:.1f} s")
    expect(["topo", yale(), "--dot", os.path.join(missing, "n.dot")], 2,
           f"patchpanel: --dot: cannot open '{os.path.join(missing, 'n.dot')}': No such file or directory")
    expect(["commstime", "--loops", "10", "--trace", os.path.join(missing, "c.json")], 2,
           f"patchpanel: --trace: cannot open '{os.path.join(missing, 'c.json')}': No such file or directory")
    expect(["run", yale(), "--threads", "2"], 2,
           "patchpanel: --threads and --spin-us apply to --clock realtime; virtual time runs on one thread")


def case_full_disk():
    """A failed write at the end is exit 1 in one line; the other outputs are still written."""
    for f in ("fig.png", "log.csv"):
        if os.path.exists(f):
            os.remove(f)
    status, out, err = expect(["run", yale(), "--quiet", "--duration", "1", "--summary-json", "/dev/full", "--figure", "fig.png",
                               "--log", "log.csv"], 1,
                              "patchpanel: --summary-json: cannot write '/dev/full': No space left on device")
    with open("fig.png", "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n":
            failures.append("fig.png is not a PNG")
    with open("log.csv") as f:
        if len(f.readlines()) < 900:
            failures.append("log.csv is short")
    if "summary:" in out or "figure:  fig.png" not in out:
        failures.append(f"stdout: {out!r}")
    expect(["run", yale(), "--quiet", "--duration", "0.1", "--summary-json", "/dev/full", "--log", "/dev/full"], 1,
           "patchpanel: --summary-json: cannot write '/dev/full': No space left on device; "
           "--log: cannot write '/dev/full': No space left on device")
    with open("/dev/full", "w") as full:
        expect(["topo", yale()], 1, "patchpanel: cannot write standard output: No space left on device", stdout=full)
    # The trace is written as the run goes and finished at its end: a failed write is found.
    status, out, err = expect(["run", yale(), "--quiet", "--duration", "0.5", "--trace", "/dev/full", "--log", "log.csv"], 1,
                              "patchpanel: trace: cannot write '/dev/full': No space left on device")
    if "trace:" in out or "log:     log.csv" not in out:
        failures.append(f"stdout: {out!r}")
    expect(["commstime", "--loops", "1000", "--trace", "/dev/full"], 1,
           "patchpanel: trace: cannot write '/dev/full': No space left on device")


def case_one_line():
    """Messages are one line whatever the input; inputs are read up to 64 MiB."""
    expect(["topo", "/dev/null"], 2, "/dev/null:1:1: no processes; a topology needs at least one [[process]]")
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    expect(["topo", "/dev/zero"], 2, "/dev/zero:1:1: the file is over 64 MiB, the most a topology file may hold")
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if max(before, after) > 400_000:  # KiB
        failures.append(f"reading /dev/zero took {after // 1024} MiB")
    name = "bad\n\x1b[31mname.toml"
    with open(name, "w") as f:
        f.write("[netwerk]\n")
    expect(["topo", name], 2,
           "bad\\n\\x1b[31mname.toml:1:2: unknown section 'netwerk'; valid: channel, host, link, network, process, processor, "
           "scenario")
    expect(["run", "\x1b]0;title\x07", "--quiet"], 2,
           "patchpanel: topology: File does not exist: \\x1b]0;title\\x07; see 'patchpanel --help'")
    # CLI11's own messages are cut like names: the whole message at 200 characters.
    long_path = "/no/such/" + "d" * 300 + ".toml"
    message = "topology: File does not exist: " + long_path
    expect(["topo", long_path], 2, "patchpanel: " + message[:200] + "…; see 'patchpanel --help'")


def case_sigint_while_loading():
    """SIGINT while the file is still being read ends the command in one line, not by the signal."""
    fifo = "slow.toml"
    for command, sig, line in ((["run", fifo, "--quiet", "--duration", "5"], signal.SIGINT,
                                "patchpanel: interrupted before the run started; nothing ran"),
                               (["run", fifo, "--quiet", "--clock", "realtime"], signal.SIGTERM,
                                "patchpanel: interrupted before the run started; nothing ran"),
                               (["trials", fifo, "--trials", "2"], signal.SIGINT,
                                "patchpanel: interrupted before the run started; nothing ran"),
                               (["topo", fifo], signal.SIGINT, "patchpanel: interrupted while loading; nothing printed")):
        if os.path.exists(fifo):
            os.remove(fifo)
        os.mkfifo(fifo)
        p = subprocess.Popen([PATCHPANEL, *command], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(0.5)  # patchpanel is blocked opening the FIFO: loading has begun
        p.send_signal(sig)
        time.sleep(0.2)
        if p.poll() is not None:
            failures.append(f"{command[0]}: {sig.name} while loading ended patchpanel at once: exit {p.returncode}, "
                            f"stderr {p.stderr.read()!r}")
            continue
        with open(fifo, "w") as f, open(yale()) as y:
            f.write(y.read())
        out, err = p.communicate(timeout=30)
        if p.returncode != 130 or err.decode() != line + "\n" or out:
            failures.append(f"{command[0]}: {sig.name} while loading: exit {p.returncode}, stdout {out!r}, stderr {err!r}")
    # Between trials, `trials` stops with the tally so far.
    p = subprocess.Popen([PATCHPANEL, "trials", yale(), "--trials", "10000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    last = out.decode().splitlines()[-1] if out else ""
    if p.returncode != 130 or err or not last.startswith("interrupted: ") or "of 10000 trials done" not in last:
        failures.append(f"trials: SIGINT between trials: exit {p.returncode}, last line {last!r}, stderr {err!r}")


def main():
    global PATCHPANEL, SOURCE
    case, PATCHPANEL, SOURCE, work = sys.argv[1], os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3]), sys.argv[4]
    os.makedirs(work, exist_ok=True)
    os.chdir(work)
    globals()["case_" + case]()
    for f in failures:
        print(f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
