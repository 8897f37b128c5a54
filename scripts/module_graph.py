#!/usr/bin/env python3
"""The module dependency graph of src/vigil, drawn from the #include lines, and its checks.

A module is a folder under src/vigil/; module A depends on B when a non-test file of A
(*.h, *.cc, not *_test.cc or test helpers) includes "vigil/B/...". Checked:
  * no cycle between modules;
  * every module belongs to a library (LIBRARIES below), and a library's modules include only
    modules of the same or a lower library (core < backend < io < vision);
  * the rules of issue 15: estimator includes nothing of eval, pipeline or io; pipeline nothing
    of imaging, render, frontend or map;
  * the core library's files include no header that does file I/O or starts threads.

usage: module_graph.py [--check] [--markdown] [SRC_DIR]   (default SRC_DIR: src/vigil)
  --check     exit 1 and name every violation
  --markdown  print the graph as a Markdown table (for docs/architecture.md)
"""
import os
import re
import sys

LIBRARIES = {  # library -> (rank, modules)
    "vigil_core": (0, ["core", "sensors", "geodesy", "estimator", "triangulation", "integrity",
                       "navigator", "sim", "eval", "vision_options", "pipeline"]),
    "vigil_backend": (1, ["backend"]),
    "vigil_io": (2, ["io", "runtime", "mavlink", "link"]),
    "vigil_vision": (3, ["render", "frontend", "imaging", "map"]),
}
FORBIDDEN = {"estimator": {"eval", "pipeline", "io"}, "pipeline": {"imaging", "render", "frontend", "map"}}
CORE_FORBIDDEN_HEADERS = {"fstream", "thread", "future", "filesystem"}
CORE_FORBIDDEN_CALLS = re.compile(r"\b(fopen|freopen|std::thread|std::jthread|std::async)\b")
INCLUDE = re.compile(r'^\s*#\s*include\s+[<"]([^">]+)[">]')


def is_test_file(name):
    return name.endswith("_test.cc") or name.endswith("_test_util.h") or name == "test_scene.h"


def scan(src):
    deps, headers = {}, {}
    for module in sorted(os.listdir(src)):
        folder = os.path.join(src, module)
        if not os.path.isdir(folder):
            continue
        deps[module] = {}
        headers[module] = []
        for name in sorted(os.listdir(folder)):
            if not name.endswith((".h", ".cc")) or is_test_file(name):
                continue
            path = os.path.join(folder, name)
            with open(path, encoding="utf-8") as f:
                for number, line in enumerate(f, 1):
                    call = CORE_FORBIDDEN_CALLS.search(line.split("//")[0])
                    if call:
                        headers[module].append((call.group(1), f"{module}/{name}:{number}"))
                    m = INCLUDE.match(line)
                    if not m:
                        continue
                    target = m.group(1)
                    where = f"{module}/{name}:{number}"
                    if target.startswith("vigil/"):
                        other = target.split("/")[1]
                        if other != module:
                            deps[module].setdefault(other, where)
                    else:
                        headers[module].append((target, where))
    return deps, headers


def library_of(module):
    for lib, (rank, modules) in LIBRARIES.items():
        if module in modules:
            return lib, rank
    return None, None


def cycles(deps):
    found, state = [], {}

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(deps.get(node, {})):
            if state.get(nxt) == 1:
                found.append(stack[stack.index(nxt):] + [nxt])
            elif state.get(nxt) is None:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(deps):
        if state.get(node) is None:
            visit(node, [node])
    return found


def violations(deps, headers):
    out = []
    for cycle in cycles(deps):
        out.append("cycle: " + " -> ".join(cycle))
    for module, targets in deps.items():
        lib, rank = library_of(module)
        if lib is None:
            out.append(f"module {module} belongs to no library (scripts/module_graph.py LIBRARIES)")
            continue
        for other, where in targets.items():
            other_lib, other_rank = library_of(other)
            if other_lib is None:
                out.append(f"{where}: includes vigil/{other}/, which is not a module")
            elif other_rank > rank:
                out.append(f"{where}: {module} ({lib}) includes {other} ({other_lib}), a higher library")
            if other in FORBIDDEN.get(module, ()):
                out.append(f"{where}: {module} must not include {other}")
        if lib == "vigil_core":
            for header, where in headers[module]:
                if header in CORE_FORBIDDEN_HEADERS or CORE_FORBIDDEN_CALLS.fullmatch(header):
                    out.append(f"{where}: the core library does no file I/O and starts no threads "
                               f"({header})")
    return out


def markdown(deps):
    """One row per module, in dependency order: every module after the ones it includes."""
    lines = ["| module | library | includes |", "|---|---|---|"]
    placed, order = set(), []
    while len(order) < len(deps):
        ready = [m for m in deps if m not in placed and set(deps[m]) <= placed]
        if not ready:  # a cycle: --check names it; list the rest as they are
            ready = [m for m in deps if m not in placed]
        rank = lambda m: library_of(m)[1] if library_of(m)[1] is not None else 9
        nxt = min(ready, key=lambda m: (rank(m), m))
        placed.add(nxt)
        order.append(nxt)
    for module in order:
        lib, _ = library_of(module)
        lines.append(f"| `{module}` | {lib} | {', '.join(sorted(deps[module])) or '—'} |")
    return "\n".join(lines)


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    src = args[0] if args else os.path.join(os.path.dirname(__file__), "..", "src", "vigil")
    deps, headers = scan(src)
    if "--markdown" in argv:
        print(markdown(deps))
    if "--check" in argv:
        problems = violations(deps, headers)
        for p in problems:
            print("module_graph:", p)
        if problems:
            return 1
        print(f"module_graph: {len(deps)} modules, one-way, no violations")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
