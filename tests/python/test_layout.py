"""The architecture rules of issue 13, checked on the sources: no include cycles, public and
plugin code include only public headers, and no function in lib/, plugins/ or tools/ is longer
than 120 lines (a tool's main that only declares options may reach 200)."""
import glob
import os
import re

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def files(pattern):
    return sorted(glob.glob(os.path.join(ROOT, pattern), recursive=True))


def includes(path):
    return re.findall(r'^#include "([^"]+)"', open(path).read(), re.M)


def resolve(inc):
    for base in ("lib/include", "lib/src"):
        p = os.path.join(ROOT, base, inc)
        if os.path.exists(p):
            return os.path.normpath(p)
    return None


def test_no_include_cycles():
    headers = files("lib/include/imucal/**/*.hpp") + files("lib/src/**/*.hpp")
    graph = {os.path.normpath(h): [r for r in map(resolve, includes(h)) if r] for h in headers}
    state, cycles = {}, []

    def visit(u, stack):
        state[u] = 1
        stack.append(u)
        for v in graph.get(u, []):
            if state.get(v) == 1:
                cycles.append(stack[stack.index(v):] + [v])
            elif not state.get(v):
                visit(v, stack)
        stack.pop()
        state[u] = 2

    for h in graph:
        if not state.get(h):
            visit(h, [])
    assert not cycles, cycles


def test_public_headers_and_plugins_include_only_public_headers():
    bad = []
    for f in files("lib/include/**/*.hpp") + files("plugins/**/*.cpp") + files("plugins/**/*.hpp") + files("examples/**/*.cpp"):
        for inc in includes(f):
            if not (inc.startswith("imucal/") or inc.startswith("plugins/")):
                bad.append(f"{os.path.relpath(f, ROOT)}: {inc}")
    assert not bad, bad


START = re.compile(r'^(\s{0,2})(?!namespace|struct|class|enum|using|template|if|for|while|switch|return|else|case|do\b)'
                   r'[A-Za-z~][\w:<>,\s\*&\[\]]*\b(\w+|operator\S+)\s*\(')


def long_functions(path, limit):
    lines = open(path).read().split("\n")
    out, i = [], 0
    while i < len(lines):
        if START.match(lines[i]) and not lines[i].rstrip().endswith(";"):
            j = i
            while j < len(lines) and "{" not in lines[j] and not lines[j].rstrip().endswith(";"):
                j += 1
            if j >= len(lines) or lines[j].rstrip().endswith(";"):
                i += 1
                continue
            depth, k = 0, j
            while k < len(lines):
                depth += lines[k].count("{") - lines[k].count("}")
                if depth <= 0:
                    break
                k += 1
            n = k - i + 1
            allowed = 200 if lines[i].startswith("int main(") else limit
            if n > allowed:
                out.append(f"{os.path.relpath(path, ROOT)}:{i + 1}: {n} lines: {lines[i].strip()[:60]}")
            i = k + 1
        else:
            i += 1
    return out


def test_no_function_over_120_lines():
    found = []
    for f in files("lib/**/*.cpp") + files("lib/**/*.hpp") + files("plugins/**/*.cpp") + files("tools/**/*.cpp"):
        found += long_functions(f, 120)
    assert not found, found
