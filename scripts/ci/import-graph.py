#!/usr/bin/env python3
"""The crate's import graph, and whether it has a circle.

    scripts/ci/import-graph.py [--src DIR] [--tests] [--dot[=files]] [--edges] [--self-test]

Reads the library's module tree from `src/lib.rs` and its `mod` declarations,
then every path into the crate: `use crate::…`, `use super::…`, a child
module's name, a name a `use` brought in, and `crate::…` written in the code.
Each path is followed through re-exports (`pub use`, and a private `use` a
child reaches by `super::`) to the module that defines the item, so that
`crate::Experiment` is an arrow to `experiment::schema`, not to `lib.rs`.

Two graphs are built: file by file, and module by module (the top-level
modules, with `experiment::*` kept apart). A module's unit tests
(`#[cfg(test)]`) are left out unless `--tests` is given: a test may use what
sits above the code it tests. Comments, strings and doc examples are left out.

Prints each circle (a strongly connected set of two or more nodes, with one
cycle through it and where each of its arrows is written) and exits 1 if there
is one, 0 otherwise. `--dot` prints the module graph as Graphviz DOT instead
(`--dot=files` the file graph); `--edges` prints the module graph's arrows,
one a line. Python 3 standard library only.
"""

import argparse
import os
import re
import sys
from collections import defaultdict, deque

# ---------------------------------------------------------------- reading


def strip(text):
    """`text` with comments, string and char literals blanked (newlines kept,
    so that line numbers stay)."""
    out = []
    i, n = 0, len(text)

    def blank(s):
        return re.sub(r"[^\n]", " ", s)

    raw = re.compile(r'b?r(#*)"')
    char = re.compile(r"b?'(?:\\u\{[0-9a-fA-F]+\}|\\x[0-9a-fA-F]{2}|\\.|[^\\'\n])'")
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(blank(text[i:j]))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(blank(text[i:j]))
            i = j
        elif (m := raw.match(text, i)) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            end = '"' + m.group(1)
            j = text.find(end, m.end())
            j = n if j < 0 else j + len(end)
            out.append(blank(text[i:j]))
            i = j
        elif c == '"' or (c == "b" and text.startswith('b"', i) and not (i and (text[i - 1].isalnum() or text[i - 1] == "_"))):
            j = i + (2 if c == "b" else 1)
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(blank(text[i : j + 1]))
            i = j + 1
        elif c in "'b" and (m := char.match(text, i)) and not (i and (text[i - 1].isalnum() or text[i - 1] == "_")):
            out.append(blank(m.group(0)))
            i = m.end()
        else:
            out.append(c)
            i += 1
    return "".join(out)


def drop_test_items(code):
    """`code` (already stripped) with every item under `#[cfg(test)]` blanked."""
    while True:
        m = re.search(r"#\s*\[\s*cfg\s*\(\s*test\s*\)\s*\]", code)
        if not m:
            return code
        i = m.end()
        # Further attributes, then the item to its `;` or its braced body.
        while True:
            a = re.compile(r"\s*#\s*\[").match(code, i)
            if not a:
                break
            depth, j = 1, a.end()
            while j < len(code) and depth:
                depth += {"[": 1, "]": -1}.get(code[j], 0)
                j += 1
            i = j
        is_use = re.compile(r"\s*(?:pub(?:\s*\([^)]*\))?\s+)?use\b").match(code, i)
        semi = code.find(";", i)
        brace = code.find("{", i)
        if is_use or (semi >= 0 and (brace < 0 or semi < brace)):
            end = semi + 1
        else:
            depth, j = 1, brace + 1
            while j < len(code) and depth:
                depth += {"{": 1, "}": -1}.get(code[j], 0)
                j += 1
            end = j
        code = code[: m.start()] + re.sub(r"[^\n]", " ", code[m.start() : end]) + code[end:]


def line_of(code, pos):
    return code.count("\n", 0, pos) + 1


TOKEN = re.compile(r"::|\{|\}|,|\*|[A-Za-z_]\w*")


def parse_use_tree(tokens):
    """[(path, local name or '*')] of a `use` tree's tokens."""
    out = []

    def tree(i, prefix):
        path = list(prefix)
        while i < len(tokens):
            t = tokens[i]
            if t == "{":
                i += 1
                while i < len(tokens) and tokens[i] != "}":
                    i = tree(i, path)
                    if i < len(tokens) and tokens[i] == ",":
                        i += 1
                return i + 1
            if t == "*":
                out.append((path, "*"))
                return i + 1
            if t == "::":  # a leading `::`
                i += 1
                continue
            path.append(t)
            i += 1
            if i < len(tokens) and tokens[i] == "::":
                i += 1
                continue
            name = t
            if i + 1 < len(tokens) and tokens[i] == "as":
                name, i = tokens[i + 1], i + 2
            if path[-1] == "self":
                path.pop()
                if name == "self":
                    name = path[-1] if path else "self"
            out.append((path, name))
            return i
        return i

    i = 0
    while i < len(tokens):
        i = tree(i, [])
        if i < len(tokens) and tokens[i] == ",":
            i += 1
    return out


USE = re.compile(r"\buse\s+([^;]*);")
PATH = re.compile(r"(?<![\w:$])\$?([A-Za-z_]\w*)((?:\s*::\s*[A-Za-z_]\w*)+)")
ITEM = re.compile(r"\b(?:fn|struct|enum|trait|type|const|static|union|macro_rules\s*!)\s+([A-Za-z_]\w*)")
MOD = re.compile(r"\b(?:pub(?:\s*\([^)]*\))?\s+)?mod\s+([A-Za-z_]\w*)\s*;")


class Crate:
    def __init__(self, src, tests):
        self.src = src
        self.files = {}  # module path (tuple) -> file
        self.code = {}  # module path -> stripped code
        self.uses = {}  # module path -> [(path, name, line)]
        self.items = {}  # module path -> set of item names defined
        self.load((), os.path.join(src, "lib.rs"), tests)

    def load(self, module, path, tests):
        with open(path, encoding="utf-8") as f:
            code = strip(f.read())
        if not tests:
            code = drop_test_items(code)
        self.files[module] = path
        uses = []
        for m in USE.finditer(code):
            public = re.search(r"\bpub\s*(\([^)]*\))?\s*$", code[max(0, m.start() - 20) : m.start()])
            for p, name in parse_use_tree(TOKEN.findall(m.group(1))):
                uses.append((p, name, line_of(code, m.start()), bool(public)))
        self.uses[module] = uses
        self.items[module] = set(ITEM.findall(code))
        # Use declarations are read above; the code's own paths are read
        # without them.
        self.code[module] = USE.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), code)
        base = os.path.basename(path)
        if base in ("lib.rs", "mod.rs"):
            folder = os.path.dirname(path)
        else:
            folder = path[: -len(".rs")]
        for name in MOD.findall(code):
            for child in (os.path.join(folder, name + ".rs"), os.path.join(folder, name, "mod.rs")):
                if os.path.exists(child):
                    self.load(module + (name,), child, tests)
                    break
            else:
                sys.exit(f"import-graph: {path}: mod {name}: no file {name}.rs or {name}/mod.rs")

    # -------------------------------------------------------- resolving

    def absolute(self, module, path, seen=()):
        """`path` as written in `module`, as a path from the crate root, or
        None when it leaves the crate."""
        if not path:
            return None
        head, rest = path[0], list(path[1:])
        if head in ("crate", "$crate"):
            return rest
        if head == "self":
            return list(module) + rest
        if head == "super":
            up = list(module)
            while path and path[0] == "super":
                if not up:
                    return None
                up.pop()
                path = path[1:]
            return up + list(path)
        if module + (head,) in self.files:
            return list(module) + list(path)
        for p, name, *_ in self.uses[module]:
            if name == head and (module, head) not in seen:
                target = self.absolute(module, p, seen + ((module, head),))
                return None if target is None else target + rest
        return None

    def defining(self, path, seen=()):
        """The module that defines what the absolute `path` names."""
        module, i = (), 0
        while i < len(path) and module + (path[i],) in self.files:
            module, i = module + (path[i],), i + 1
        if i == len(path):
            return module
        name, rest = path[i], path[i + 1 :]
        if name in self.items[module] or (module, name) in seen:
            return module
        seen = seen + ((module, name),)
        for p, alias, *_ in self.uses[module]:
            if alias == name:
                target = self.absolute(module, p, seen)
                return module if target is None else self.defining(target + rest, seen)
        for p, alias, *_ in self.uses[module]:
            if alias == "*":
                target = self.absolute(module, p, seen)
                if target is not None:
                    found = self.defining(target + [name] + rest, seen)
                    if found != tuple(target) or name in self.items.get(tuple(target), ()):
                        return found
        return module

    def edges(self):
        """{(from module, to module): (line, as written)}, first place each."""
        found = {}
        for module in self.files:
            refs = []
            for p, name, line, public in self.uses[module]:
                target = self.absolute(module, p)
                # A parent's `pub use child::Item` is its face, as `mod
                # child;` is its content: not an arrow.
                if public and target is not None and tuple(target[: len(module)]) == module:
                    continue
                refs.append((p, line, "use " + "::".join(p)))
            code = self.code[module]
            for m in PATH.finditer(code):
                p = [m.group(1)] + re.findall(r"[A-Za-z_]\w*", m.group(2))
                refs.append((p, line_of(code, m.start()), "::".join(p)))
            for p, line, text in refs:
                target = self.absolute(module, p)
                if target is None:
                    continue
                to = self.defining(target)
                # A module's own items, and a parent's `mod child;`, are not arrows.
                if to == module or to == module[: len(to)] and not self.defines(to, target):
                    continue
                found.setdefault((module, to), (line, text))
        return found

    def defines(self, module, path):
        """Whether absolute `path` names an item of `module` (not a submodule)."""
        return len(path) > len(module) and module + (path[len(module)],) not in self.files


# ---------------------------------------------------------------- graphs


def module_name(module):
    if not module:
        return "lib"
    if module[0] == "experiment" and len(module) > 1:
        return "experiment::" + module[1]
    return module[0]


def circles(nodes, edges):
    """Strongly connected sets of two or more nodes (Tarjan), each with one
    cycle through it."""
    succ = defaultdict(list)
    for a, b in edges:
        succ[a].append(b)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(succ[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on.discard(w)
                scc.append(w)
                if w == v:
                    break
            if len(scc) > 1:
                out.append(sorted(scc))

    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            visit(v)
    result = []
    for scc in sorted(out):
        inside = set(scc)
        start = scc[0]
        # Shortest cycle through `start` inside the set.
        prev, queue = {start: None}, deque([start])
        cycle = None
        while queue and cycle is None:
            v = queue.popleft()
            for w in sorted(succ[v]):
                if w not in inside:
                    continue
                if w == start:
                    path = [v]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    cycle = list(reversed(path)) + [start]
                    break
                if w not in prev:
                    prev[w] = v
                    queue.append(w)
        result.append((scc, cycle))
    return result


def dot(nodes, edges, name):
    lines = [f"digraph {name} {{", "  rankdir=BT;", "  node [shape=box, fontname=monospace];"]
    for v in sorted(nodes):
        lines.append(f'  "{v}";')
    for a, b in sorted(edges):
        lines.append(f'  "{a}" -> "{b}";')
    lines.append("}")
    return "\n".join(lines)


def self_test():
    """The reading on a small crate: the arrows it must and must not see."""
    import tempfile

    files = {
        "lib.rs": "pub mod a;\npub mod b;\npub mod c;\npub use a::A;\n",
        "a.rs": "//! `crate::b` in a doc is no arrow.\nuse crate::c::C;\npub struct A;\n"
        '#[cfg(test)]\nmod tests {\n    use crate::b::B;\n}\nconst S: &str = "crate::b::B";\n',
        "b.rs": "pub struct B;\nfn f() -> crate::A { crate::A }\n",  # b -> a through lib's re-export
        "c/mod.rs": "mod inner;\npub use inner::C;\npub(crate) fn helper() {}\n",
        "c/inner.rs": "pub struct C;\nfn g() { super::helper(); let _ = crate::b::B; }\n",
    }
    with tempfile.TemporaryDirectory() as d:
        for name, text in files.items():
            os.makedirs(os.path.dirname(os.path.join(d, name)), exist_ok=True)
            with open(os.path.join(d, name), "w") as f:
                f.write(text)
        arrows = set(Crate(d, False).edges())
        want = {(("a",), ("c", "inner")), (("b",), ("a",)), (("c", "inner"), ("c",)), (("c", "inner"), ("b",))}
        assert arrows == want, sorted(arrows)
        found = circles({"a", "b", "c"}, {("a", "b"), ("b", "a"), ("b", "c")})
        assert found == [(["a", "b"], ["a", "b", "a"])], found
        with_tests = set(Crate(d, True).edges())
        assert (("a",), ("b",)) in with_tests
    print("import-graph self-test: ok")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--src", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "src"))
    ap.add_argument("--tests", action="store_true", help="count the unit tests' imports too")
    ap.add_argument("--dot", nargs="?", const="modules", choices=["modules", "files"], help="print the graph as DOT")
    ap.add_argument("--edges", action="store_true", help="print the module graph's arrows, one a line")
    ap.add_argument("--self-test", action="store_true", help="check the reading on a small crate")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    crate = Crate(os.path.normpath(args.src), args.tests)
    file_edges = crate.edges()
    rel = lambda m: os.path.relpath(crate.files[m], os.path.dirname(crate.src))
    files = {rel(m) for m in crate.files}
    fgraph = {(rel(a), rel(b)): (rel(a), line, text) for (a, b), (line, text) in file_edges.items()}
    mnodes = {module_name(m) for m in crate.files}
    mgraph = {}
    for (a, b), (line, text) in sorted(file_edges.items(), key=lambda e: (rel(e[0][0]), e[1][0])):
        ma, mb = module_name(a), module_name(b)
        if ma != mb:
            mgraph.setdefault((ma, mb), (rel(a), line, text))
    if args.dot:
        print(dot(files, fgraph, "files") if args.dot == "files" else dot(mnodes, mgraph, "modules"))
        return 0
    if args.edges:
        for a, b in sorted(mgraph):
            print(f"{a} -> {b}")
        return 0
    bad = 0
    for kind, nodes, graph in (("file", files, fgraph), ("module", mnodes, mgraph)):
        found = circles(nodes, graph)
        print(f"{kind} graph: {len(nodes)} nodes, {len(graph)} arrows, {len(found)} circle(s)")
        for scc, cycle in found:
            bad = 1
            print(f"  circle of {len(scc)}: {', '.join(scc)}")
            print(f"    e.g. {' -> '.join(cycle)}")
            for a, b in zip(cycle, cycle[1:]):
                where, line, text = graph[(a, b)]
                print(f"      {a} -> {b}: {where}:{line}: {text}")
    if bad:
        print("import graph: circle(s) found; an arrow must point one way (docs/architecture.md)")
    else:
        print("import graph: no circle")
    return bad


if __name__ == "__main__":
    sys.exit(main())
