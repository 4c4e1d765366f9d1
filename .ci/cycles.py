#!/usr/bin/env python3
"""Finds module cycles inside each crate (the crates themselves cannot form
one: cargo refuses). A reference from module A to module B (a `use` or a path
`crate::…`, `super::…`, `self::…` outside comments and test modules) is an edge
between the two siblings under their common parent that contain A and B; a
module using its own ancestor, or its descendant, adds none. Every set of
siblings must form a graph without cycles. Prints each cycle; exits 1 when
there is one."""
import pathlib, re, sys
from collections import defaultdict

def module_of(src, p):
    rel = list(p.relative_to(src).with_suffix('').parts)
    if rel[-1] in ('lib', 'main', 'mod'):
        rel = rel[:-1]
    return tuple(rel)

def code_of(text):
    lines = text.split('\n')
    for k, l in enumerate(lines):
        if l.strip() == '#[cfg(test)]' and k + 1 < len(lines) and lines[k + 1].lstrip().startswith('mod '):
            lines = lines[:k]
            break
    text = '\n'.join(l.split('//')[0] for l in lines)
    return re.sub(r'"(\\.|[^"\\])*"', '""', text)

def expand(tree):
    """`a::{b, c::{d, e as f}}` → [a::b, a::c::d, a::c::e]."""
    tree = re.sub(r'\s+as\s+[A-Za-z_0-9]+', '', tree)
    tree = re.sub(r'\s+', '', tree)
    depth, start, parts = 0, 0, []
    for i, ch in enumerate(tree):
        if ch == '{': depth += 1
        elif ch == '}': depth -= 1
        elif ch == ',' and depth == 0:
            parts.append(tree[start:i]); start = i + 1
    parts.append(tree[start:])
    out = []
    for part in parts:
        if not part:
            continue
        if '{' in part:
            head, rest = part.split('{', 1)
            out += [head + sub for sub in expand(rest[:-1])]
        else:
            out.append(part)
    return out

PATH = re.compile(r'\b(crate|super|self)((?:::(?:super|[A-Za-z_][A-Za-z0-9_]*))+)')
USE = re.compile(r'\buse\s+([^;]+);')

def references(module, text):
    paths = []
    for m in USE.finditer(text):
        paths += expand(m.group(1))
    paths += [m.group(0) for m in PATH.finditer(text)]
    for p in paths:
        segs = p.split('::')
        if segs[0] == 'crate':
            base, rest = (), segs[1:]
        elif segs[0] in ('super', 'self'):
            base = list(module)
            i = 0
            while i < len(segs) and segs[i] in ('super', 'self'):
                if segs[i] == 'super' and base:
                    base = base[:-1]
                i += 1
            base, rest = tuple(base), segs[i:]
        else:
            continue
        yield base, rest

def crate_cycles(src):
    files = {module_of(src, p): code_of(p.read_text()) for p in src.rglob('*.rs')}
    modules = set(files)
    edges = defaultdict(set)   # parent -> {(a, b)}
    for mod, text in files.items():
        for base, rest in references(mod, text):
            target = base
            for s in rest:
                if target + (s,) in modules:
                    target = target + (s,)
                else:
                    break
            n = 0
            while n < min(len(mod), len(target)) and mod[n] == target[n]:
                n += 1
            if n == len(mod) or n == len(target):
                continue  # an ancestor or a descendant
            edges[mod[:n]].add((mod[n], target[n]))
    cycles = []
    for parent, es in sorted(edges.items()):
        graph = defaultdict(set)
        for a, b in es:
            graph[a].add(b)
        for comp in sccs(graph):
            if len(comp) > 1:
                cycles.append((parent, sorted(comp)))
    return cycles

def sccs(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    nodes = set(graph) | {b for bs in graph.values() for b in bs}
    def visit(v):
        index[v] = low[v] = counter[0]; counter[0] += 1
        stack.append(v); on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w); low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop(); on.discard(w); comp.append(w)
                if w == v: break
            out.append(comp)
    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out

def main():
    report = '--report' in sys.argv
    srcs = [pathlib.Path('src')] + sorted(pathlib.Path('crates').glob('*/src'))
    found = 0
    for src in srcs:
        for parent, comp in crate_cycles(src):
            found += 1
            where = '::'.join(parent) or '(root)'
            print(f'{src}: cycle among {where} children: {", ".join(comp)}')
    print(f'{found} module cycles')
    sys.exit(0 if report or not found else 1)

main()
