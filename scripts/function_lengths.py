#!/usr/bin/env python3
"""Lists the functions of C++ sources longer than a limit (issue 26: io/, cli/ and python/ hold no
function over 120 lines).

usage: function_lengths.py [--max N] DIR...   exit 1 when a function is longer than N lines

A function is a definition that starts at the left margin (or a member defined two spaces in),
has a parameter list and a body in braces; its length counts from its first line to its closing
brace. Braces inside string and character literals and after // are ignored. A text scanner, not a
parser: good enough for this code's clang-format layout.
"""
import os
import re
import sys

_SKIP = ("namespace", "using", "#", "struct", "class", "enum", "template", "typedef",
         "static_assert", "constexpr", "inline constexpr", "//", "extern")


def _strip(line):
    line = re.sub(r'"([^"\\]|\\.)*"', '""', line)
    line = re.sub(r"'([^'\\]|\\.)*'", "''", line)
    return line.split("//")[0]


def functions(path):
    """(length, first line, header) of every function definition in `path`."""
    lines = open(path, encoding="utf-8").read().split("\n")
    out, i, n = [], 0, len(lines)
    while i < n:
        line = lines[i]
        top = re.match(r"^[A-Za-z].*\(", line) and not line.startswith(_SKIP)
        member = re.match(r"^  [A-Za-z].*\)\s*(const)?\s*(override)?\s*\{$", line)
        if top or member:
            j = i
            while j < n and "{" not in lines[j] and ";" not in lines[j]:
                j += 1
            if j < n and "{" in lines[j] and ";" not in lines[j].split("{")[0]:
                depth, k, started = 0, j, False
                while k < n:
                    for ch in _strip(lines[k]):
                        if ch == "{":
                            depth += 1
                            started = True
                        elif ch == "}":
                            depth -= 1
                    if started and depth <= 0:
                        break
                    k += 1
                out.append((k - i + 1, i + 1, re.sub(r"\s+", " ", line.strip())[:100]))
                i = k + 1
                continue
        i += 1
    return out


def main(argv):
    limit, dirs = 120, []
    it = iter(argv)
    for a in it:
        if a == "--max":
            limit = int(next(it))
        else:
            dirs.append(a)
    if not dirs:
        print(__doc__, file=sys.stderr)
        return 2
    long_ones = []
    for d in dirs:
        for name in sorted(os.listdir(d)):
            if name.endswith((".cpp", ".h")):
                path = os.path.join(d, name)
                long_ones += [(ln, path, at, h) for ln, at, h in functions(path) if ln > limit]
    for ln, path, at, h in sorted(long_ones, reverse=True):
        print(f"{path}:{at}: {ln} lines (more than {limit}): {h}")
    if long_ones:
        return 1
    print(f"no function over {limit} lines in {', '.join(dirs)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
