#!/usr/bin/env python3
"""Checks the source layout's rules (README "Source tree"): no source folder holds more than 12
concepts (a header/source pair is one) or 3000 lines directly; every #include "..." goes down the
layers, never up:

    core <- io <- commands (common <- each command) <- cli
    core <- optimizer <- uq, cluster <- commands
    commands <- python (the Python module, beside cli)

and neither the folders nor the files include each other in a cycle (a command may build on
another, as reproduce runs studies, but not the other way round as well). tests/, fuzz/ and docs/
are not source folders. Prints every violation and exits 1 if any.
Usage: scripts/check_layout.py [REPO_ROOT]
"""
import os
import re
import sys

MAX_CONCEPTS = 12
MAX_LINES = 3000
SKIP = {"tests", "fuzz", "docs", "build", "results", "studies", "scripts", "examples", ".git", ".ci"}

# Which top-level folders each folder may include from (its own always allowed).
ALLOWED = {
    "core": {"core"},
    "optimizer": {"core", "optimizer"},
    "uq": {"core", "optimizer", "uq"},
    "cluster": {"core", "optimizer", "cluster"},
    "io": {"core", "io"},
    "commands": {"core", "optimizer", "uq", "cluster", "io", "commands"},
    "cli": {"core", "optimizer", "uq", "cluster", "io", "commands", "cli"},
    "python": {"core", "optimizer", "uq", "cluster", "io", "commands", "python"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def source_folders(root):
    for top, dirs, files in os.walk(root):
        rel = os.path.relpath(top, root)
        first = rel.split(os.sep)[0]
        if first in SKIP or first.startswith("build"):
            dirs[:] = []
            continue
        sources = [f for f in files if f.endswith((".h", ".cpp"))]
        if sources and rel != ".":
            yield rel, sources


def check_folder(root, rel, sources, problems):
    concepts = {os.path.splitext(f)[0] for f in sources}
    lines = sum(sum(1 for _ in open(os.path.join(root, rel, f), encoding="utf-8")) for f in sources)
    if len(concepts) > MAX_CONCEPTS:
        problems.append(f"{rel}/: {len(concepts)} concepts (at most {MAX_CONCEPTS})")
    if lines > MAX_LINES:
        problems.append(f"{rel}/: {lines} lines directly (at most {MAX_LINES})")
    return len(concepts), lines


def check_includes(root, rel, sources, problems, edges, file_edges):
    parts = rel.split(os.sep)
    top = parts[0]
    for f in sources:
        for n, line in enumerate(open(os.path.join(root, rel, f), encoding="utf-8"), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = m.group(1).split("/")
            if target[0] not in ALLOWED:
                continue
            where = f"{rel}/{f}:{n}: includes {m.group(1)}"
            if target[0] not in ALLOWED.get(top, set()):
                problems.append(f"{where}: {top}/ may not depend on {target[0]}/")
            elif top == "commands" and target[0] == "commands" and len(parts) > 1 and len(target) > 2:
                if parts[1] == "common" and target[1] != "common":
                    problems.append(f"{where}: commands/common may not depend on a command")
            folder = "/".join(target[:-1])
            # A folder and its subfolders are one layer (core/simulator.cpp runs core/hybrid/, which
            # uses core/simulator.h's types); cycles are looked for between layers and between files.
            if not (folder + "/").startswith(rel + "/") and not (rel + "/").startswith(folder + "/"):
                edges.setdefault(rel, set()).add(folder)
            file_edges.setdefault(f"{rel}/{f}", set()).add(m.group(1))


def find_cycle(edges):
    """One cycle of the directed graph edges (node -> set of nodes) as a list of nodes, or None."""
    state = {}

    def visit(node, path):
        state[node] = "open"
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if nxt == node:
                continue
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt, path)
                if found:
                    return found
        path.pop()
        state[node] = "done"
        return None

    for node in sorted(edges):
        if node not in state:
            found = visit(node, [])
            if found:
                return found
    return None


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), ".."))
    problems, edges, file_edges = [], {}, {}
    for rel, sources in sorted(source_folders(root)):
        concepts, lines = check_folder(root, rel, sources, problems)
        check_includes(root, rel, sources, problems, edges, file_edges)
        print(f"{rel + '/':22s} {concepts:3d} concepts {lines:6d} lines")
    for name, graph in (("folders", edges), ("files", file_edges)):
        cycle = find_cycle(graph)
        if cycle:
            problems.append(f"include cycle between {name}: " + " -> ".join(cycle))
    for p in problems:
        print("VIOLATION " + p)
    print(f"{len(problems)} violation(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
