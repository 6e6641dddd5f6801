#!/usr/bin/env python3
"""Lists functions longer than a limit in src/, infer/ and train/, and in the Python of blender/,
tests/ and scripts/ (the project's limit: 120 lines).

    scripts/function_lengths.py [LIMIT]      default 120; exits 1 when any function is longer

A function is a brace block opened on a line that ends a signature (a ')' before the '{', not
if/for/while/switch/catch or a lambda) and is not inside another function. Its length counts from
the first line of its signature (the lines above the brace up to a blank line, a ';', '{' or '}')
to the closing brace. Comments, strings and character literals are skipped, so braces in them do
not count. A Python function counts from its `def` (or first decorator) to its last line.
"""
import ast
import glob
import re
import sys

limit = int(sys.argv[1]) if len(sys.argv) > 1 else 120
files = sorted(f for d in ("src", "infer", "train") for ext in ("cpp", "h") for f in glob.glob(f"{d}/**/*.{ext}", recursive=True))
signature = re.compile(r"\)\s*(const)?\s*(noexcept)?\s*(override)?\s*(->\s*[\w:<>]+)?\s*\{")
control = re.compile(r"^\s*(if|for|while|switch|else|do|catch|try)\b|\b(if|for|while|switch|catch)\s*\(")
found = 0
for path in files:
    lines = open(path, encoding="utf-8", errors="replace").read().split("\n")
    stack = []  # (line of the '{', whether it opens a function)
    for i, line in enumerate(lines):
        code = re.sub(r"//.*", "", line)
        code = re.sub(r'"(\\.|[^"\\])*"', '""', code)
        code = re.sub(r"'(\\.|[^'\\])'", "''", code)
        for ch in code:
            if ch == "{":
                opens = signature.search(code) is not None or (code.strip() == "{" and i > 0 and lines[i - 1].rstrip().endswith(")"))
                lam = "](" in code.replace(" ", "")
                stack.append((i, opens and not control.search(code) and not lam))
            elif ch == "}" and stack:
                start, is_function = stack.pop()
                if is_function and not any(f for _, f in stack):
                    first = start
                    while first > 0 and lines[first - 1].strip() and not lines[first - 1].strip().endswith((";", "}", "{")) \
                            and not lines[first - 1].strip().startswith(("//", "#")):
                        first -= 1
                    length = i - first + 1
                    if length > limit:
                        found += 1
                        print(f"{path}:{first + 1}: {length} lines: {lines[first].strip()[:90]}")
python = sorted(f for d in ("blender", "tests", "scripts") for f in glob.glob(f"{d}/**/*.py", recursive=True))
for path in python:
    for node in ast.walk(ast.parse(open(path, encoding="utf-8").read(), path)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            length = node.end_lineno - first + 1
            if length > limit:
                found += 1
                print(f"{path}:{first}: {length} lines: def {node.name}")
files += python
print(f"{found} functions over {limit} lines in {len(files)} files")
sys.exit(1 if found else 0)
