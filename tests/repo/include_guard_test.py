#!/usr/bin/env python3
"""Include guards of the project's headers: every header opens (after its leading comment) with

    #ifndef DEEPTAM_<PATH>_H_
    #define DEEPTAM_<PATH>_H_

and ends with `#endif  // DEEPTAM_<PATH>_H_`, where <PATH> is the path the header is included by,
upper-cased with '/' and '.' as '_': lib/core/planner.h -> DEEPTAM_LIB_CORE_PLANNER_H_. Public
headers are included as "deeptam/...", and that leading deeptam/ is the prefix itself:
lib/include/deeptam/engine.h -> DEEPTAM_ENGINE_H_. No #pragma once.

Usage: include_guard_test.py SOURCE_DIR         (exit 0 when every header follows the rule)
       include_guard_test.py SOURCE_DIR --fix   (rewrites the guards that do not)
       include_guard_test.py --self-test
"""
import os
import re
import sys
import tempfile

ROOMS = ('lib', 'ports', 'host', 'quant', 'cli', 'bench', 'examples', 'python', 'tests')
PUBLIC = 'lib/include/deeptam/'
IFNDEF = re.compile(r'^#ifndef\s+(\S+)\s*$')
DEFINE = re.compile(r'^#define\s+(\S+)\s*$')
ENDIF = re.compile(r'^#endif\b.*$')


def expected_guard(rel):
    path = rel[len(PUBLIC):] if rel.startswith(PUBLIC) else rel
    return 'DEEPTAM_' + re.sub(r'[^A-Za-z0-9]', '_', path).upper() + '_'


def headers(src):
    for room in ROOMS:
        for dirpath, dirs, files in os.walk(os.path.join(src, room)):
            dirs.sort()
            for name in sorted(files):
                if name.endswith(('.h', '.hpp')):
                    path = os.path.join(dirpath, name)
                    yield os.path.relpath(path, src).replace(os.sep, '/'), path


def first_code_line(lines):
    """Index of the first line that is not a comment or blank (the guard's #ifndef)."""
    in_block = False
    for i, line in enumerate(lines):
        s = line.strip()
        if in_block:
            in_block = '*/' not in s
            continue
        if not s or s.startswith('//'):
            continue
        if s.startswith('/*'):
            in_block = '*/' not in s
            continue
        return i
    return len(lines)


def last_code_line(lines):
    i = len(lines) - 1
    while i >= 0 and not lines[i].strip():
        i -= 1
    return i


def check_file(rel, text):
    """Returns (problem or None, fixed text)."""
    guard = expected_guard(rel)
    lines = text.split('\n')
    i = first_code_line(lines)
    j = last_code_line(lines)
    want_open = ['#ifndef ' + guard, '#define ' + guard]
    want_close = '#endif  // ' + guard
    if i < len(lines) and lines[i].strip() == '#pragma once':
        fixed = lines[:i] + want_open + lines[i + 1:j + 1] + ['', want_close, '']
        while len(fixed) > 2 and fixed[-3] == '' and fixed[-2] == '':
            del fixed[-3]
        return '#pragma once instead of the guard %s' % guard, '\n'.join(fixed)
    m1 = IFNDEF.match(lines[i]) if i < len(lines) else None
    m2 = DEFINE.match(lines[i + 1]) if m1 and i + 1 < len(lines) else None
    m3 = ENDIF.match(lines[j]) if j > i + 1 else None
    if not (m1 and m2 and m3 and m1.group(1) == m2.group(1)):
        return 'no #ifndef/#define/#endif guard around the header', text
    if m1.group(1) == guard and lines[j] == want_close:
        return None, text
    fixed = lines[:i] + want_open + lines[i + 2:j] + [want_close] + lines[j + 1:]
    return 'guard %s, expected %s' % (m1.group(1), guard), '\n'.join(fixed)


def run(src, fix):
    problems = []
    for rel, path in headers(src):
        with open(path, encoding='utf-8') as f:
            text = f.read()
        problem, fixed = check_file(rel, text)
        if problem is None:
            continue
        if fix and fixed != text:
            with open(path, 'w', encoding='utf-8') as f:
                f.write(fixed)
            print('fixed %s: %s' % (rel, problem))
        else:
            problems.append('%s: %s' % (rel, problem))
    for p in problems:
        print(p)
    return problems


def self_test():
    cases = {
        'lib/core/good.h': ('// x\n#ifndef DEEPTAM_LIB_CORE_GOOD_H_\n#define DEEPTAM_LIB_CORE_GOOD_H_\n'
                            'int a;\n#endif  // DEEPTAM_LIB_CORE_GOOD_H_\n', False),
        'lib/include/deeptam/pub.h': ('#ifndef DEEPTAM_PUB_H_\n#define DEEPTAM_PUB_H_\n'
                                      '#endif  // DEEPTAM_PUB_H_\n', False),
        'host/io/old.h': ('/* a\n b */\n#ifndef DEEPTAM_PORTS_OLD_H_\n#define DEEPTAM_PORTS_OLD_H_\n'
                          'int b;\n#endif  // DEEPTAM_PORTS_OLD_H_\n', True),
        'cli/once.h': ('// c\n#pragma once\n\nint c;\n', True),
        'ports/none.h': ('int d;\n', True),
    }
    with tempfile.TemporaryDirectory() as src:
        for rel, (text, _) in cases.items():
            os.makedirs(os.path.dirname(os.path.join(src, rel)), exist_ok=True)
            with open(os.path.join(src, rel), 'w') as f:
                f.write(text)
        found = {p.split(':')[0] for p in run(src, fix=False)}
        want = {rel for rel, (_, bad) in cases.items() if bad}
        if found != want:
            print('self-test: flagged %s, expected %s' % (sorted(found), sorted(want)))
            return 1
        run(src, fix=True)
        left = {p.split(':')[0] for p in run(src, fix=False)}
        if left != {'ports/none.h'}:  # a header without any guard is left to a person
            print('self-test: after --fix still flagged %s' % sorted(left))
            return 1
        with open(os.path.join(src, 'cli/once.h')) as f:
            once = f.read()
        if once != ('// c\n#ifndef DEEPTAM_CLI_ONCE_H_\n#define DEEPTAM_CLI_ONCE_H_\n\nint c;\n\n'
                    '#endif  // DEEPTAM_CLI_ONCE_H_\n'):
            print('self-test: --fix of #pragma once gave %r' % once)
            return 1
    print('self-test: every planted guard problem found and fixed')
    return 0


def main(argv):
    if argv[1:] == ['--self-test']:
        return self_test()
    if len(argv) not in (2, 3) or (len(argv) == 3 and argv[2] != '--fix'):
        print(__doc__)
        return 2
    problems = run(argv[1], fix=len(argv) == 3)
    if problems:
        print('%d header(s) break the include-guard rule (fix: %s SOURCE_DIR --fix)' % (
            len(problems), os.path.basename(argv[0])))
        return 1
    print('include guards: every header follows DEEPTAM_<PATH>_H_')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
