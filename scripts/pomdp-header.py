#!/usr/bin/env python3
"""Prints "states actions observations discount" of a Cassandra `.pomdp` file
(comments stripped; a count, or the length of a list of names; "?" for a
missing discount), for scripts/pomdp-table.sh and scripts/pomdp-bounds.sh.

    scripts/pomdp-header.py FILE
"""
import re, sys
text = re.sub(r"#[^\n]*", "", open(sys.argv[1], errors="replace").read())
keys = ("discount", "values", "states", "actions", "observations", "start", "T", "O", "R")
tokens = re.findall(r"[^\s:]+:?|:", text)
def field(name):
    for i, t in enumerate(tokens):
        if t in (name + ":", name) and (t.endswith(":") or tokens[i + 1] == ":"):
            j = i + (1 if t.endswith(":") else 2)
            vals = []
            while j < len(tokens) and tokens[j].rstrip(":") not in keys and tokens[j] != ":":
                vals.append(tokens[j])
                j += 1
            return vals
    return []
out = []
for name in ("states", "actions", "observations"):
    v = field(name)
    out.append(v[0] if len(v) == 1 and v[0].isdigit() else str(len(v)))
d = field("discount")
out.append(d[0] if d else "?")
print(" ".join(out))
