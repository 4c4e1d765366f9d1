#!/usr/bin/env python3
"""Checks the workspace's layering (ARCHITECTURE.md): each crate depends only
on crates of lower layers, and the geometry and engine crates pull no async
runtime, HTTP server, SQL engine or viewer, however deep."""
import json, subprocess, sys

# Lower layers first; a crate may use crates of lower layers only.
LAYERS = [
    ["scan2twin-geom", "scan2twin-sql"],
    ["scan2twin-engine", "scan2twin-library", "scan2twin-store"],
    ["scan2twin-twin", "scan2twin-export", "scan2twin-sim"],
    ["scan2twin-viz"],
    ["scan2twin-service"],
    ["scan2twin"],
]
PURE = ["scan2twin-geom", "scan2twin-engine"]
FORBIDDEN = ["tokio", "axum", "hyper", "rusqlite", "libsqlite3-sys", "rerun", "re_sdk", "reqwest"]

def main():
    meta = json.loads(subprocess.run(
        ["cargo", "metadata", "--no-deps", "--format-version", "1"],
        check=True, capture_output=True, text=True).stdout)
    layer = {name: i for i, names in enumerate(LAYERS) for name in names}
    problems = []
    for pkg in meta["packages"]:
        name = pkg["name"]
        if name not in layer:
            problems.append(f"{name}: not in a layer of .ci/layers.py (add it, and to ARCHITECTURE.md)")
            continue
        for dep in pkg["dependencies"]:
            d = dep["name"]
            if d in layer and dep["kind"] is None and layer[d] >= layer[name]:
                problems.append(f"{name} depends on {d}, which is not below it")
    for name in PURE:
        tree = subprocess.run(
            ["cargo", "tree", "-p", name, "-e", "normal", "--prefix", "none", "--all-features"],
            check=True, capture_output=True, text=True).stdout
        pulled = {line.split()[0] for line in tree.splitlines() if line.strip()}
        for bad in FORBIDDEN:
            if bad in pulled:
                problems.append(f"{name} pulls {bad} (cargo tree -p {name} -i {bad})")
    for p in problems:
        print(p)
    print(f"layers: {len(meta['packages'])} crates, {len(problems)} problems")
    sys.exit(1 if problems else 0)

main()
