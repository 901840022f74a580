#!/usr/bin/env python3
"""Module cycles inside each workspace crate: exits 1 and names them when there is one.

A crate's modules are its top-level files and folders under src/ (`src/wave/` is one module,
`wave`); module A depends on B when A's code (outside `#[cfg(test)]` blocks, comments and doc
comments) names `crate::B` or `super::B` at the top level. The crate root (lib.rs, main.rs) is
left out: it declares every module. ARCHITECTURE.md's invariant "no cycle between modules" is
checked by this script in .ci/run.
"""
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "crates")


def code_of(path):
    text = open(path, encoding="utf-8").read()
    # Drop everything from the first top-level `#[cfg(test)]` on, and comments.
    m = re.search(r"^#\[cfg\(test\)\]", text, re.M)
    if m:
        text = text[: m.start()]
    text = re.sub(r"//[^\n]*", "", text)
    return text


def modules_of(src):
    mods = {}
    for name in sorted(os.listdir(src)):
        p = os.path.join(src, name)
        if name.endswith(".rs") and name not in ("lib.rs", "main.rs"):
            mods[name[:-3]] = [p]
        elif os.path.isdir(p) and name != "bin":
            files = []
            for r, _, fs in os.walk(p):
                files += [os.path.join(r, f) for f in fs if f.endswith(".rs") and f != "tests.rs"]
            mods[name] = files
    return mods


def sccs(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


found = []
for crate in sorted(os.listdir(root)):
    src = os.path.join(root, crate, "src")
    if not os.path.isdir(src):
        continue
    mods = modules_of(src)
    graph = {m: set() for m in mods}
    for m, files in mods.items():
        for f in files:
            code = code_of(f)
            for other in mods:
                if other == m:
                    continue
                if re.search(r"\bcrate::(\{[^}]*\b)?" + re.escape(other) + r"\b", code) or (
                    f.endswith(m + ".rs") and re.search(r"\bsuper::" + re.escape(other) + r"\b", code)
                ):
                    graph[m].add(other)
    for comp in sccs(graph):
        if len(comp) > 1:
            found.append(f"{crate}: {' <-> '.join(comp)}")

if found:
    print("module cycles (a module naming another that names it back):")
    for f in found:
        print("  " + f)
    sys.exit(1)
print("no module cycles in", root)
