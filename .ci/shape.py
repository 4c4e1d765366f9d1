#!/usr/bin/env python3
"""Checks the shape of the code: no function longer than MAX_FN_LINES (brace
to brace), no file with more than MAX_FILE_LINES lines before its test module.
Prints each offender; exits 1 when there is one. `--report` lists them and exits 0."""
import pathlib, re, sys

MAX_FN_LINES = 80
MAX_FILE_LINES = 400
ROOTS = ["src", "crates"]
FN = re.compile(r'^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+"[^"]*"\s+)?fn\s+([A-Za-z_0-9]+)')

def strip(line):
    """The line without string/char literals and comments (enough for brace counting)."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return line.split('//')[0]

def functions(lines):
    i = 0
    while i < len(lines):
        m = FN.match(lines[i])
        if not m:
            i += 1; continue
        depth, start, opened = 0, i, False
        j = i
        while j < len(lines):
            s = strip(lines[j])
            if not opened and ';' in s and '{' not in s:
                break  # a declaration without a body
            depth += s.count('{') - s.count('}')
            opened = opened or '{' in s
            if opened and depth <= 0:
                yield m.group(7), start + 1, j - start + 1
                break
            j += 1
        i += 1

def non_test_lines(lines):
    for k, l in enumerate(lines):
        if l.strip() == '#[cfg(test)]' and k + 1 < len(lines) and lines[k + 1].lstrip().startswith('mod '):
            return k
    return len(lines)

def main():
    report = '--report' in sys.argv
    bad = []
    for root in ROOTS:
        for p in sorted(pathlib.Path(root).rglob('*.rs')):
            if p.name == 'tests.rs' or '/tests/' in str(p):
                continue
            lines = p.read_text().split('\n')
            n = non_test_lines(lines)
            if n > MAX_FILE_LINES:
                bad.append(f'{p}: {n} lines before its tests (at most {MAX_FILE_LINES})')
            for name, line, length in functions(lines[:n]):
                if length > MAX_FN_LINES:
                    bad.append(f'{p}:{line}: fn {name} is {length} lines (at most {MAX_FN_LINES})')
    for b in bad:
        print(b)
    print(f'{len(bad)} shape problems')
    sys.exit(0 if report or not bad else 1)

main()
