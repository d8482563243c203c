#!/usr/bin/env python3
"""The project's own architecture checks, run by .ci/run: no import cycle
between files of src/, a thin src/main.rs (<= 80 lines), no function in
src/ over 100 lines, no library file over 600 lines, no public module but
the façade's (`internals`, hidden, and `farm`), no benchmark figure in a
comment (they go stale: docs/bench.md holds them), and every document the
code or the README names exists in the repository (nothing points outside
it)."""
import os, re, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "src")
problems = []

def module_of(path):
    rel = os.path.relpath(path, SRC)[:-3]
    parts = rel.split(os.sep)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return "::".join(parts)

files = {}
for d, _, fs in os.walk(SRC):
    for f in fs:
        if f.endswith(".rs"):
            p = os.path.join(d, f)
            files[module_of(p) if not p.endswith("main.rs") else "<main>"] = p
mods = set(files)

def resolve(path):
    """The longest module prefix of a crate:: path."""
    parts = path.split("::")
    for k in range(len(parts), 0, -1):
        m = "::".join(parts[:k])
        if m in mods:
            return m
    return None

# Strip #[cfg(test)] mod tests { ... } at the end of files (tests may use anything).
def code_of(text):
    i = text.find("#[cfg(test)]\nmod tests")
    return text if i < 0 else text[:i]

def without_comments(text):
    """Doc links are not imports."""
    return "\n".join(re.sub(r"//.*$", "", l) for l in text.split("\n"))

deps = {}
for m, p in files.items():
    text = without_comments(code_of(open(p, encoding="utf-8").read()))
    found = set()
    for hit in re.finditer(r"crate::((?:[a-z_0-9]+::)*[a-z_0-9]+)", text):
        r = resolve(hit.group(1))
        if r and r != m:
            found.add(r)
    for hit in re.finditer(r"\buse\s+crate::\{([^;]*)\}", text, re.S):
        for item in re.findall(r"([a-z_0-9]+(?:::[a-z_0-9]+)*)", hit.group(1)):
            r = resolve(item)
            if r and r != m:
                found.add(r)
    # A child module's `super::` is its parent.
    if "super::" in text and "::" in m:
        found.add(m.rsplit("::", 1)[0])
    # A parent that re-exports or declares a child is not a dependency on it.
    deps[m] = {d for d in found if not d.startswith(m + "::") and d != ""}

# Cycles between files (Tarjan).
index, low, stack, on, out, n = {}, {}, [], set(), [], [0]
def strong(v):
    index[v] = low[v] = n[0]; n[0] += 1; stack.append(v); on.add(v)
    for w in deps.get(v, ()):
        if w not in index:
            strong(w); low[v] = min(low[v], low[w])
        elif w in on:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        comp = []
        while True:
            w = stack.pop(); on.discard(w); comp.append(w)
            if w == v:
                break
        if len(comp) > 1:
            out.append(sorted(comp))
sys.setrecursionlimit(10000)
for v in deps:
    if v not in index:
        strong(v)
for comp in out:
    problems.append("import cycle between " + ", ".join(comp))

main = open(os.path.join(SRC, "main.rs"), encoding="utf-8").read().count("\n")
if main > 80:
    problems.append(f"src/main.rs has {main} lines (at most 80)")

# Functions over 100 lines: from `fn` to its closing brace at the same indent.
for m, p in sorted(files.items()):
    lines = code_of(open(p, encoding="utf-8").read()).split("\n")
    for i, line in enumerate(lines):
        hit = re.match(r"^(\s*)(pub(\([a-z]+\))?\s+)?(const\s+)?(unsafe\s+)?fn\s+([a-z_0-9]+)", line)
        if not hit or line.rstrip().endswith(";"):
            continue
        indent = hit.group(1)
        for j in range(i + 1, len(lines)):
            if lines[j] == indent + "}":
                if j - i + 1 > 100:
                    problems.append(f"{os.path.relpath(p, ROOT)}:{i+1}: fn {hit.group(6)} has {j-i+1} lines (at most 100)")
                break

# One idea a file: no library file (src/ but the binary's main.rs and cli/)
# over 600 lines, its unit tests included.
for m, p in sorted(files.items()):
    rel = os.path.relpath(p, ROOT)
    if m == "<main>" or m == "cli" or m.startswith("cli::"):
        continue
    n = open(p, encoding="utf-8").read().count("\n")
    if n > 600:
        problems.append(f"{rel} has {n} lines (at most 600: split it by idea)")

# The façade: the crate root declares no public module but these.
FACADE_MODULES = {"internals", "farm"}
lib = open(os.path.join(SRC, "lib.rs"), encoding="utf-8").read()
for name in re.findall(r"^\s*pub mod ([a-z_0-9]+)", lib, re.M):
    if name not in FACADE_MODULES:
        problems.append(f"src/lib.rs: public module {name} (the API is the root's re-exports; stages go in internals)")
for m in mods:
    if "::" not in m and m not in ("", "<main>", "cli", "internals") and f"mod {m};" in lib:
        problems.append(f"src/lib.rs declares {m} outside internals")

# No benchmark figure in a comment: a time (ms, µs, ns) or a speed ratio
# (2.8× slower, 5x the speed) outside docs/.
FIGURE = re.compile(r"\d(?:\.\d+)?\s?(?:ms|µs|us|ns)\b|\d(?:\.\d+)?\s?[×x]\s+(?:slower|faster|quicker|the speed|as fast)")
for d, _, fs in list(os.walk(SRC)) + list(os.walk(os.path.join(ROOT, "benches"))) + list(os.walk(os.path.join(ROOT, "tests"))):
    for f in fs:
        if not f.endswith(".rs"):
            continue
        p = os.path.join(d, f)
        for i, line in enumerate(open(p, encoding="utf-8").read().split("\n")):
            c = line.find("//")
            if c >= 0 and FIGURE.search(line[c:]):
                problems.append(f"{os.path.relpath(p, ROOT)}:{i+1}: a benchmark figure in a comment (docs/bench.md holds them)")

# Documents named by the code and the README exist; nothing points outside.
named = set()
for d, _, fs in list(os.walk(SRC)) + [(ROOT, None, ["README.md"])] + list(os.walk(os.path.join(ROOT, "docs"))):
    for f in fs:
        if not (f.endswith(".rs") or f.endswith(".md")):
            continue
        p = os.path.join(d, f)
        text = open(p, encoding="utf-8").read()
        for outside in ("../shared/docs", "../shared/reference"):
            if outside in text:
                problems.append(f"{os.path.relpath(p, ROOT)} points outside the repository ({outside})")
        for doc in re.findall(r"\b(docs/[A-Za-z0-9_./-]+\.md)\b", text):
            named.add((doc, os.path.relpath(p, ROOT)))
        for doc in re.findall(r"\b(SCIENCE|ARCHITECTURE|CONVENTIONS)\.md\b", text):
            problems.append(f"{os.path.relpath(p, ROOT)} names {doc}.md, which is not in the repository")
for doc, by in sorted(named):
    if not os.path.exists(os.path.join(ROOT, doc)):
        problems.append(f"{by} names {doc}, which does not exist")

for p in problems:
    print(p)
print(f"architecture: {len(problems)} problems")
sys.exit(1 if problems else 0)
