#!/usr/bin/env python3
"""Issue 26 item 6: spell metres per second `_m_s` and milliseconds `_millis`.

usage (from the repository root):
    python3 rename.py list  > units.txt   # scan: every identifier with `ms` as a name part
    python3 rename.py apply [units.txt]   # rename exactly the identifiers units.txt lists

`apply` reads the first four fields of each non-comment line of units.txt
(`old new kind serde:yes|no ...`) and, in every `.rs` file under src/ tests/ benches/
python/src/:

- renames `old` to `new` as a whole word in code, in format-string captures
  (`{old}` / `{old:...}` inside a string literal) and in comments, except the bare word
  `ms` in comments, which is prose ("a 1 ms step");
- leaves every other string literal alone (CSV headers, JSON keys looked up by tests,
  error texts), so no output byte changes;
- above every field named `old` of a struct deriving Serialize or Deserialize, adds
  `#[serde(rename = "old")]`, so problem-file keys and JSON keys keep their names.

The scan is lexical (comments, strings, raw strings, char literals), not a parser. After
`apply`, run `cargo fmt` (a longer name can push a line past the width) and
`cargo check --all-targets --features bench`.
"""
import os
import re
import sys

ROOTS = ['src', 'tests', 'benches', 'python/src']
# Names whose `ms` means milliseconds; every other `ms` part means metres per second.
MILLIS = {'utc_fields_ms', 'ms'}
SERDE_DERIVES = ('Serialize', 'Deserialize')

IDENT = re.compile(r'\b[A-Za-z_][A-Za-z0-9_]*\b')
MS_PART = re.compile(r'(^|_)(ms)(_|$)', re.I)
CAPTURE = re.compile(r'(?<!\{)\{([A-Za-z_][A-Za-z0-9_]*)(?=[:}])')
ITEM = re.compile(r'\b(struct|enum)\s+([A-Za-z0-9_]+)[^;{]*\{')


def regions(text):
    """The file cut into (kind, start, end), kind one of code, comment, string."""
    out = []
    i, n, code_start = 0, len(text), 0

    def push(kind, a, b):
        if b > a:
            out.append((kind, a, b))

    while i < n:
        c = text[i]
        if text.startswith('//', i):
            push('code', code_start, i)
            j = text.find('\n', i)
            j = n if j < 0 else j
            push('comment', i, j)
            i = code_start = j
            continue
        if text.startswith('/*', i):
            push('code', code_start, i)
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith('/*', j):
                    depth, j = depth + 1, j + 2
                elif text.startswith('*/', j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            push('comment', i, j)
            i = code_start = j
            continue
        m = re.match(r'b?r(#*)"', text[i:i + 10])
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == '_')):
            push('code', code_start, i)
            close = '"' + m.group(1)
            j = text.find(close, i + m.end())
            j = n if j < 0 else j + len(close)
            push('string', i, j)
            i = code_start = j
            continue
        if c == '"':
            push('code', code_start, i)
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == '\\' else 1
            j += 1
            push('string', i, j)
            i = code_start = j
            continue
        if c == "'":
            m = re.match(r"'(\\.|[^\\'])'", text[i:i + 4]) or re.match(
                r"'\\u\{[0-9a-fA-F]+\}'", text[i:i + 12])
            if m:
                i += m.end()
                continue
        i += 1
    push('code', code_start, n)
    return out


def occurrences(text):
    """(name, start, end) of every identifier the rename may touch."""
    for kind, a, b in regions(text):
        seg = text[a:b]
        if kind == 'string':
            for m in CAPTURE.finditer(seg):
                yield m.group(1), a + m.start(1), a + m.end(1), kind
        else:
            for m in IDENT.finditer(seg):
                yield m.group(0), a + m.start(), a + m.end(), kind


def blank(text):
    """Comments and strings blanked (newlines kept): braces and names counted in code only."""
    chars = list(text)
    for kind, a, b in regions(text):
        if kind != 'code':
            for k in range(a, b):
                if chars[k] != '\n':
                    chars[k] = ' '
    return ''.join(chars)


def match_brace(s, k):
    d = 0
    for j in range(k, len(s)):
        if s[j] == '{':
            d += 1
        elif s[j] == '}':
            d -= 1
            if d == 0:
                return j
    return len(s)


def serde_fields(text):
    """(field, line index, indent, item) of the fields of items deriving Serialize or
    Deserialize (struct fields, and the fields of an enum's struct variants)."""
    c = blank(text)
    lines = text.split('\n')
    for m in ITEM.finditer(c):
        open_ = m.end() - 1
        close = match_brace(c, open_)
        first = text.count('\n', 0, m.start())
        # the attributes above the item, back to the end of the previous item (in
        # the blanked text, so a doc comment's braces do not count)
        head = '\n'.join(c.split('\n')[max(0, first - 12):first + 1])
        last_item_end = max(head.rfind('}'), head.rfind(';'))
        head = head[last_item_end + 1:]
        if not any(re.search(r'\b%s\b' % d, head) for d in SERDE_DERIVES):
            continue
        body = c[open_ + 1:close]
        want = 0 if m.group(1) == 'struct' else 1
        depth = 0
        for fm in re.finditer(
                r'(?m)[{}]|^[ \t]*(?:pub(?:\([^)]*\))?\s+)?([A-Za-z_][A-Za-z0-9_]*)\s*:(?!:)',
                body):
            tok = fm.group(0)
            if tok == '{':
                depth += 1
                continue
            if tok == '}':
                depth -= 1
                continue
            if depth != want:
                continue
            off = open_ + 1 + fm.start()
            line = text.count('\n', 0, off)
            indent = re.match(r'[ \t]*', lines[line]).group(0)
            yield fm.group(1), line, indent, m.group(2)


def rust_files():
    for root in ROOTS:
        for d, dirs, fs in os.walk(root):
            dirs.sort()
            for f in sorted(fs):
                if f.endswith('.rs'):
                    yield os.path.join(d, f)


def new_name(old):
    """`ms` part to `m_s` (or `millis` for MILLIS), case kept: C_LIGHT_MS -> C_LIGHT_M_S."""
    repl = 'millis' if old in MILLIS else 'm_s'

    def sub(m):
        r = repl.upper() if m.group(2).isupper() else repl
        return m.group(1) + r + m.group(3)

    return MS_PART.sub(sub, old, count=1)


def renamed_here(name, kind):
    """Whether this occurrence is renamed: all but the prose word `ms` in comments."""
    return not (kind == 'comment' and name == 'ms')


def cmd_list():
    where, serde = {}, {}
    for p in rust_files():
        text = open(p).read()
        for name, a, _, kind in occurrences(text):
            if MS_PART.search(name) and renamed_here(name, kind):
                line = text.count('\n', 0, a) + 1
                where.setdefault(name, {}).setdefault(p, [])
                if line not in where[name][p]:
                    where[name][p].append(line)
        for field, line, _, item in serde_fields(text):
            if MS_PART.search(field):
                serde.setdefault(field, []).append(f'{p}:{line + 1} {item}.{field}')
    print('# Issue 26 item 6: identifiers with `ms` as a name part (src/ tests/ benches/ python/src/).')
    print('# old new kind(m/s|ms) serde:yes/no file:line(s)   (lines: code, comments and')
    print('# format captures that `rename.py apply` changes; string literals are never changed)')
    print('# serde:yes = a field of a Serialize/Deserialize struct, so a problem-file key or a')
    print('# JSON key: `apply` adds #[serde(rename = "old")] to each field listed at the end.')
    for name in sorted(where, key=str.lower):
        kind = 'ms' if name in MILLIS else 'm/s'
        locs = ' '.join(f'{p}:{",".join(map(str, ls))}' for p, ls in where[name].items())
        print(f'{name} {new_name(name)} {kind} serde:{"yes" if name in serde else "no"} {locs}')
    print('#')
    print('# serde fields that get #[serde(rename = "old")] (file:line Struct.field):')
    for name in sorted(serde, key=str.lower):
        for s in serde[name]:
            print(f'#   {s}')


def read_list(path):
    pairs = {}
    for ln in open(path):
        ln = ln.strip()
        if not ln or ln.startswith('#'):
            continue
        old, new, kind, serde = ln.split()[:4]
        pairs[old] = (new, serde == 'serde:yes')
    return pairs


def apply_file(text, pairs):
    # 1. serde renames, bottom up so line indices stay valid
    lines = text.split('\n')
    inserts = [(line, indent, field) for field, line, indent, _ in serde_fields(text)
               if field in pairs and pairs[field][1]]
    for line, indent, field in sorted(inserts, reverse=True):
        lines.insert(line, f'{indent}#[serde(rename = "{field}")]')
    text = '\n'.join(lines)
    # 2. the renames themselves (the attribute's "old" is a string literal, kept)
    out, last = [], 0
    for name, a, b, kind in occurrences(text):
        if name in pairs and renamed_here(name, kind):
            out.append(text[last:a])
            out.append(pairs[name][0])
            last = b
    out.append(text[last:])
    return ''.join(out), len(inserts)


def cmd_apply(path):
    pairs = read_list(path)
    files = serde_n = 0
    for p in rust_files():
        text = open(p).read()
        new, n = apply_file(text, pairs)
        if new != text:
            open(p, 'w').write(new)
            files += 1
            serde_n += n
    print(f'renamed {len(pairs)} identifiers in {files} files, {serde_n} serde renames added;'
          ' now run cargo fmt', file=sys.stderr)


if __name__ == '__main__':
    if len(sys.argv) < 2 or sys.argv[1] not in ('list', 'apply'):
        sys.exit(__doc__)
    if sys.argv[1] == 'list':
        cmd_list()
    else:
        cmd_apply(sys.argv[2] if len(sys.argv) > 2 else 'units.txt')
