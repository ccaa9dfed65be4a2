#!/usr/bin/env python3
"""Checks that docs/ARCHITECTURE.md's crate map names each workspace crate's normal
dependencies exactly (as `cargo metadata` reports them), so the map cannot drift."""
import json
import re
import subprocess
import sys

def documented(path):
    """crate directory -> set of dependency names from the crate map's third column."""
    rows = {}
    in_map = False
    for line in open(path, encoding="utf-8"):
        if line.startswith("## Crate map"):
            in_map = True
            continue
        if in_map and line.startswith("## "):
            break
        m = re.match(r"\| `([^`]+)`(?: \(root\))? \|.*\| ([^|]+) \|\s*$", line)
        if in_map and m:
            deps = re.sub(r"\([^)]*\)", "", m.group(2)).replace(" only", "").strip()
            rows[m.group(1)] = {d.strip() for d in deps.split(",") if d.strip()}
    return rows

def actual():
    meta = json.loads(subprocess.run(
        ["cargo", "metadata", "--no-deps", "--format-version", "1"],
        check=True, capture_output=True, text=True).stdout)
    root = meta["workspace_root"]
    out = {}
    for p in meta["packages"]:
        rel = p["manifest_path"][len(root) + 1:].rsplit("/Cargo.toml", 1)[0]
        key = "rcsa" if rel == "Cargo.toml" else rel
        out[key] = {d["name"] for d in p["dependencies"] if d["kind"] is None}
    return out

def main():
    doc = documented("docs/ARCHITECTURE.md")
    problems = []
    for crate, deps in sorted(actual().items()):
        if crate not in doc:
            problems.append(f"{crate}: not in the crate map")
            continue
        named = doc[crate]
        if named != deps:
            problems.append(f"{crate}: the map names {sorted(named - deps)} that Cargo.toml lacks "
                            f"and lacks {sorted(deps - named)}")
    for p in problems:
        print(f"docs/ARCHITECTURE.md: {p}", file=sys.stderr)
    if problems:
        return 1
    print("the crate map matches cargo metadata for every workspace crate")
    return 0

sys.exit(main())
