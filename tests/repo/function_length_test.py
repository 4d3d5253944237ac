#!/usr/bin/env python3
"""Function size and one-copy helpers (issue #24, acceptance 4), read from the source text.

  1. No function in lib/ or cli/ is longer than 120 lines, from its declaration to its closing
     brace. Data initialisers (`kTable[] = { ... }`, `x = { ... }`) inside a function do not count:
     a table is read row by row, not as control flow.
  2. The small helpers that were copied from file to file are defined once: num, JSON string
     escaping (json_str / json_string / json_escape) and meta_int in the whole host side (cli/
     bench/ quant/ host/), fail in cli/, align_up in lib/ (internal::arena_align_up is the copy).

The scanner removes comments, string and character literals (raw strings included) and
preprocessor lines, then matches braces: a '{' at namespace or class scope opens a function body
when the declaration before it ends with ')' (plus qualifiers, a trailing return type or a
constructor's initialiser list); namespace/class/struct/union bodies are scanned for member
functions; enum bodies and `= { ... }` / `name{ ... }` initialisers are data.

Usage: function_length_test.py SOURCE_DIR   (exit 0 when both rules hold; each breach is printed)
       function_length_test.py --self-test    (planted breaches and look-alikes in a scratch tree)
"""
import os
import re
import sys
import tempfile

MAX_LINES = 120
LENGTH_ROOMS = ('lib', 'cli')
# helper -> (the names it goes by, the rooms in which it may be defined at most once in all).
HOST = ('cli', 'bench', 'quant', 'host')
HELPERS = {
    'num': (('num',), HOST),
    'json_str': (('json_str', 'json_string', 'json_escape'), HOST),  # JSON string escaping
    'meta_int': (('meta_int',), HOST),
    'fail': (('fail',), ('cli',)),
    'align_up': (('align_up',), ('lib',)),
}
SOURCE_EXT = ('.h', '.hpp', '.cc', '.cpp', '.c')
SCOPE_HEAD = re.compile(r'^(?:template\s*<.*>\s*)?(?:inline\s+)?(namespace|class|struct|union|extern)\b',
                        re.S)
ENUM_HEAD = re.compile(r'^(?:typedef\s+)?enum\b')
QUALIFIERS = re.compile(
    r'\)\s*(?:(?:const|volatile|noexcept|override|final|mutable|&&|&|throw\s*\(\s*\))\s*)*'
    r'(?:noexcept\s*\(.*\)\s*)?(?:->[^{;]*)?$', re.S)
CTOR_INIT = re.compile(r'\)\s*(?:noexcept\s*)?:(?!:)')
NAME_BEFORE_PAREN = re.compile(r'([\w:~]*operator\s*(?:\(\)|[^\s(]+)|[A-Za-z_~][\w:~]*)\s*\($')


def strip_code(text):
    """Text with comments, literals and preprocessor lines blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if line_start and c in ' \t':
            out.append(c)
            i += 1
            continue
        if line_start and c == '#':  # preprocessor line, with continuations
            while i < n and text[i] != '\n':
                if text[i] == '\\' and i + 1 < n and text[i + 1] == '\n':
                    out.append('\n')
                    i += 2
                    continue
                i += 1
            continue
        line_start = False
        if c == '\n':
            out.append(c)
            line_start = True
            i += 1
        elif text.startswith('//', i):
            while i < n and text[i] != '\n':
                i += 1
        elif text.startswith('/*', i):
            j = text.find('*/', i + 2)
            j = n if j < 0 else j + 2
            out.append('\n' * text.count('\n', i, j) + ' ')
            i = j
        elif c == 'R' and i + 1 < n and text[i + 1] == '"' and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == '_')):
            m = re.match(r'R"([^()\\ ]{0,16})\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = text.find(')' + m.group(1) + '"', i)
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""' + '\n' * text.count('\n', i, j))
            i = j
        elif c in '"\'':
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(' ')  # digit separator: 1'000'000
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != '\n':
                j += 2 if text[j] == '\\' else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return ''.join(out)


def matching(code, i):
    """Index of the '}' matching the '{' at i."""
    depth = 0
    for j in range(i, len(code)):
        if code[j] == '{':
            depth += 1
        elif code[j] == '}':
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def line_of(code, i):
    return code.count('\n', 0, i) + 1


def head_start(code, i, floor):
    """Start of the declaration that ends at i: after the last ; { } (or the scope's start)."""
    j = i - 1
    while j >= floor and code[j] not in ';{}':
        j -= 1
    k = j + 1
    while k < i and code[k].isspace():
        k += 1
    return k


def top_level(head):
    """The declaration without its parenthesised parts and comparison operators: a '=' left in it
    is an initialiser's (default arguments are inside the parentheses)."""
    out, depth = [], 0
    for ch in re.sub(r'operator\s*[=!<>+\-*/%^&|]*=|[=!<>]=', '', head):
        depth += ch == '('
        if depth == 0:
            out.append(ch)
        depth -= ch == ')' and depth > 0
    return ''.join(out)


def table_lines(code, start, end):
    """Lines of data initialisers (`= {`, `return {`) inside the body code[start:end]."""
    lines = 0
    i = start + 1
    while i < end:
        if code[i] == '{':
            h = code[head_start(code, i, start + 1):i].rstrip()
            if h.endswith('=') or h.endswith('return') or h.endswith(','):
                j = matching(code, i)
                lines += line_of(code, j) - line_of(code, i)
                i = j + 1
                continue
        i += 1
    return lines


def functions(code):
    """(name, first line, length in lines without tables) of every function body."""
    found = []

    def scan(start, end):
        i = start
        while i < end:
            if code[i] != '{':
                i += 1
                continue
            h0 = head_start(code, i, start)
            head = ' '.join(code[h0:i].split())
            close = matching(code, i)
            if SCOPE_HEAD.match(head) and '(' not in head.split('{')[0].split(':')[0]:
                scan(i + 1, close)
            elif ENUM_HEAD.match(head) or '=' in top_level(head):
                pass  # data
            elif CTOR_INIT.search(head) and re.search(r'[\w>]$', head):
                # brace initialiser of a member in a constructor's initialiser list: the body
                # comes later, so keep reading the same declaration.
                j = close + 1
                while j < end and code[j] not in '{;':
                    if code[j] == '}':
                        break
                    j += 1
                if j < end and code[j] == '{':
                    close = matching(code, j)
                    body_open = j
                    m = NAME_BEFORE_PAREN.search(head[:head.index(')')].rsplit('(', 1)[0] + '(')
                    first = line_of(code, h0)
                    length = line_of(code, close) - first + 1 - table_lines(code, body_open, close)
                    found.append((m.group(1) if m else '?', first, length))
            elif QUALIFIERS.search(head) or CTOR_INIT.search(head):
                depth, k = 0, None
                for p in range(len(head) - 1, -1, -1):  # the parameter list's '('
                    if head[p] == ')':
                        depth += 1
                    elif head[p] == '(':
                        depth -= 1
                        if depth == 0:
                            k = p
                            if not CTOR_INIT.search(head[p:]):
                                break  # else: an initialiser's '(': go on to the parameters
                m = NAME_BEFORE_PAREN.search(head[:k + 1]) if k is not None else None
                first = line_of(code, h0)
                length = line_of(code, close) - first + 1 - table_lines(code, i, close)
                found.append((m.group(1) if m else '?', first, length))
            # else: a braced initialiser (`Type name{...}`) or something else that is not code
            i = close + 1

    scan(0, len(code))
    return found


def sources(src, rooms):
    for room in rooms:
        for dirpath, dirs, files in os.walk(os.path.join(src, room)):
            dirs.sort()
            for name in sorted(files):
                if name.endswith(SOURCE_EXT):
                    path = os.path.join(dirpath, name)
                    yield room, os.path.relpath(path, src).replace(os.sep, '/'), path


def check(src):
    breaches = []
    parsed = {}
    rooms = sorted(set(LENGTH_ROOMS) | {r for _, rs in HELPERS.values() for r in rs})
    for room, rel, path in sources(src, rooms):
        with open(path, encoding='utf-8', errors='replace') as f:
            parsed[rel] = (room, functions(strip_code(f.read())))
    for rel, (room, funcs) in parsed.items():
        if room not in LENGTH_ROOMS:
            continue
        for name, line, length in funcs:
            if length > MAX_LINES:
                breaches.append('%s:%d: %s is %d lines (at most %d)' % (rel, line, name, length,
                                                                        MAX_LINES))
    for helper, (names, rooms) in HELPERS.items():
        defs = ['%s:%d' % (rel, line) for rel, (room, funcs) in sorted(parsed.items())
                if room in rooms for name, line, _ in funcs if name.split('::')[-1] in names]
        # Overloads side by side in one file are one definition place.
        if len({d.rsplit(':', 1)[0] for d in defs}) > 1:
            breaches.append('%s() is defined %d times in %s/: %s' % (
                '() / '.join(names), len(defs), '/, '.join(rooms), ', '.join(defs)))
    return breaches


def body(n):
    return ''.join('  x += %d;\n' % k for k in range(n))


def self_test():
    long_fn = 'int long_one(int x) {\n' + body(119) + '}\n'          # 121 lines
    ok_fn = 'int fits(int x) const {\n' + body(118) + '}\n'           # 120 lines
    table_fn = ('const int* table() {\n  static const int kT[] = {\n' + '    1, 2,\n' * 300 +
                '  };\n  return kT;\n}\n')
    tricky = ('// } { unbalanced braces in a comment\nconst char* s = "}}{";\nchar c = \'{\';\n'
              'const char* r = R"x(}})x";\n#define X {\n'
              'namespace a {\nstruct S : Base {\n  S(int v) : v_{v}, w_(v) {\n' + body(130) + '  }\n'
              '  int v_{0};\n  int w_;\n};\nenum class E : int {\n' + '  k,\n' * 200 + '};\n'
              'constexpr int kTable[] = {\n' + '  1,\n' * 200 + '};\n}  // namespace a\n')
    files = {
        'lib/h.cc': 'std::string fmt(double v, const char* f = "%g") {\n' + body(130) + '}\n',
        'lib/a.cc': long_fn + ok_fn + table_fn,
        'lib/b.h': tricky + 'inline size_t align_up(size_t v) { return v; }\n',
        'lib/c.cc': 'namespace {\nsize_t align_up(size_t v) { return v; }\n}\n',
        'cli/d.cc': ('std::string num(double v) { return ""; }\nint fail(int) { return 1; }\n'
                     'std::string json_escape(const char* s) { return s; }\n'),
        'quant/j.cc': 'std::string json_str(const std::string& s) { return s; }\n',
        'bench/e.cc': 'std::string num(double v) {\n  return "";\n}\n',
        'quant/f.cc': 'Status fail(std::string* e) { return Status::kOk; }\n',  # fail: cli/ only
        'ports/g.cc': 'size_t align_up(size_t v) { return v; }\n',  # not a lib/ copy
    }
    expected = [
        'lib/a.cc:1: long_one is 121 lines',
        'lib/h.cc:1: fmt is 132 lines',
        'lib/b.h:8: S is 132 lines',
        'num() is defined 2 times',
        'json_escape() is defined 2 times',
        'align_up() is defined 2 times',
    ]
    with tempfile.TemporaryDirectory() as src:
        for rel, text in files.items():
            os.makedirs(os.path.dirname(os.path.join(src, rel)), exist_ok=True)
            with open(os.path.join(src, rel), 'w') as f:
                f.write(text)
        breaches = check(src)
    missing = [e for e in expected if not any(b.startswith(e) or e in b for b in breaches)]
    extra = [b for b in breaches if not any(b.startswith(e) or e in b for e in expected)]
    for b in breaches:
        print('self-test found: ' + b)
    if missing or extra:
        print('self-test: missing %s, unexpected %s' % (missing, extra))
        return 1
    print('self-test: each planted breach found, no look-alike flagged')
    return 0


def main(argv):
    if argv[1:] == ['--self-test']:
        return self_test()
    if len(argv) != 2:
        print(__doc__)
        return 2
    breaches = check(argv[1])
    for b in breaches:
        print(b)
    if breaches:
        print('%d breach(es) of the function-size / one-copy rules' % len(breaches))
        return 1
    print('functions: none over %d lines in %s/; helpers defined once' % (
        MAX_LINES, '/, '.join(LENGTH_ROOMS)))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
