"""The shipped three-host juggler file, copied for one test case (distributed_test.py,
security_test.py): in a DDS domain of the case's own, so that ctest may run cases beside
each other, with [security] if asked, hosts renamed, another lease if asked."""
import os
import re


def copy(source, work, domain, security_dir=None, rename=None, lease_ms=None):
    """The copy's path: `work`/hosts`domain`.toml."""
    with open(os.path.join(source, "topology", "yale_juggler_hosts.toml")) as f:
        text = f.read()
    text, n = re.subn(r"(?m)^domain = 17$", f"domain = {domain}", text)
    assert n == 1, "yale_juggler_hosts.toml: no 'domain = 17' line"
    if lease_ms:
        text, n = re.subn(r"(?m)^lease_ms = 50$", f"lease_ms = {lease_ms}", text)
        assert n == 1, "yale_juggler_hosts.toml: no 'lease_ms = 50' line"
    for old, new in (rename or {}).items():
        text = text.replace(f'"{old}"', f'"{new}"')
    if security_dir:
        text += f'\n[security]\ndir = "{security_dir}"\n'
    path = os.path.join(work, f"hosts{domain}.toml")
    with open(path, "w") as f:
        f.write(text)
    return path
