#!/usr/bin/env python3
"""Layer check (ARCHITECTURE.md): reads the #include lines of the library and
CLI sources and fails when
  1. a file includes a header of a higher layer
     (core -> elements -> models -> solver -> analysis -> cli; include/ is the
     public face and may include any library layer);
  2. a file includes a private header of another folder (a header whose first
     comment says "Private to <folder>/");
  3. the files of one folder call each other in a loop (file-level call graph
     from the function definitions; a folder's files must form a chain).
Exit status 0 when clean, 1 with one line per finding."""
import os
import re
import subprocess
import sys

ORDER = ['core', 'elements', 'models', 'solver', 'analysis', 'cli']
RANK = {d: i for i, d in enumerate(ORDER)}
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.chdir(root)
files = subprocess.run(['git', 'ls-files', '*.c', '*.h'], capture_output=True, text=True,
                       check=True).stdout.split()
findings = []


def private_owner(path):
    try:
        head = open(path, errors='replace').read(2000)
    except OSError:
        return None
    m = re.search(r'Private to (\w+)/', head.split('*/')[0])
    return m.group(1) if m else None


for f in files:
    top = f.split('/')[0]
    if top not in RANK and top != 'include':
        continue
    for ln, line in enumerate(open(f, errors='replace'), 1):
        m = re.match(r'\s*#\s*include\s+"([^"]+)"', line)
        if not m:
            continue
        inc = os.path.normpath(os.path.join(os.path.dirname(f), m.group(1)))
        if not os.path.exists(inc):
            continue
        it = inc.split('/')[0]
        if top in RANK and it in RANK and RANK[it] > RANK[top]:
            findings.append(f'{f}:{ln}: includes {inc} (layer {it} is above {top})')
        if top in RANK and it == 'include':
            findings.append(f'{f}:{ln}: includes the public header {inc} (use the layer\'s own header)')
        owner = private_owner(inc)
        if owner and owner != top:
            findings.append(f'{f}:{ln}: includes {inc}, private to {owner}/')

# 3. call loops between the files of a folder
DEF = re.compile(r'^(?:static\s+)?(?:inline\s+)?[A-Za-z_][\w \*]*?\b(\w+)\(([^;{]*?)\)\s*\{', re.M)


def functions(src):
    out = {}
    for m in DEF.finditer(src):
        i, depth = m.end(), 1
        while depth and i < len(src):
            depth += {'{': 1, '}': -1}.get(src[i], 0)
            i += 1
        out[m.group(1)] = src[m.end():i]
    return out


for folder in ORDER:
    cs = [f for f in files if f.startswith(folder + '/') and f.endswith('.c') and f.count('/') == 1]
    defs, bodies = {}, {}
    for f in cs:
        src = re.sub(r'/\*.*?\*/', '', open(f, errors='replace').read(), flags=re.S)
        for name, body in functions(src).items():
            if not name.startswith('dt_'):
                continue  # static helpers cannot cross files
            defs[name] = f
            bodies.setdefault(f, []).append(body)
    graph = {f: set() for f in cs}
    for f in cs:
        src = re.sub(r'/\*.*?\*/', '', open(f, errors='replace').read(), flags=re.S)
        for call in set(re.findall(r'\b(dt_\w+)\s*\(', src)):
            g = defs.get(call)
            if g and g != f:
                graph[f].add(g)
    # cycles by DFS
    state, stack = {}, []

    def dfs(u):
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                cyc = stack[stack.index(v):] + [v]
                findings.append('call loop: ' + ' -> '.join(cyc))
            elif not state.get(v):
                dfs(v)
        stack.pop()
        state[u] = 2

    for f in sorted(cs):
        if not state.get(f):
            dfs(f)

for x in findings:
    print(x)
if findings:
    print(f'{len(findings)} layer findings (see ARCHITECTURE.md)')
    sys.exit(1)
print('layers: clean')
