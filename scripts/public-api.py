#!/usr/bin/env python3
"""The library's public surface, one line per item, from rustdoc's HTML
(`cargo doc --no-deps --lib` first). Items, their fields or variants, their
inherent methods and the traits they implement; `internals` is hidden and
not listed. `.ci/run` diffs this against docs/public-api.txt, so a change
of the surface shows in review:

    scripts/public-api.py > docs/public-api.txt
"""
import html, os, re, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOC = os.path.join(ROOT, "target", "doc", "eyetone")

def section(text, start, ends):
    i = text.find(f'id="{start}"')
    if i < 0:
        return ""
    j = min([k for k in (text.find(f'id="{e}"', i + 1) for e in ends) if k > 0] or [len(text)])
    return text[i:j]

def members(page):
    text = open(os.path.join(DOC, page), encoding="utf-8").read()
    out = []
    for kind in ("structfield", "variant"):
        names = re.findall(rf'id="{kind}\.(\w+)"', text)
        if names:
            out.append(f"  {'fields' if kind == 'structfield' else 'variants'}: {', '.join(names)}")
    inherent = section(text, "implementations-list", ["trait-implementations", "synthetic-implementations", "blanket-implementations"])
    methods = sorted(set(re.findall(r'id="(?:method|associatedconstant)\.(\w+)"', inherent)))
    if methods:
        out.append(f"  methods: {', '.join(methods)}")
    traits = section(text, "trait-implementations-list", ["synthetic-implementations", "blanket-implementations"])
    impls = sorted(set(re.findall(r'id="impl-([A-Za-z]+)(?:%3C[^"]*)?-for-', traits)))
    if impls:
        out.append(f"  traits: {', '.join(impls)}")
    return out

index = open(os.path.join(DOC, "all.html"), encoding="utf-8").read()
items = re.findall(r'<li><a href="([^"]+)">([^<]+)</a></li>', index)
if not items:
    sys.exit("public-api: no items in target/doc/eyetone/all.html (run `cargo doc --no-deps --lib`)")
lines = []
for href, name in sorted(items, key=lambda x: html.unescape(x[1])):
    kind = os.path.basename(href).split(".")[0]
    lines.append(f"{kind} eyetone::{html.unescape(name)}")
    lines += members(href)
print(f"# eyetone's public API: {len(items)} items (scripts/public-api.py)")
print("\n".join(lines))
