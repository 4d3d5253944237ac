#!/usr/bin/env python3
"""The rooms' dependency rules (docs/architecture.md), read from the include lines and the CMake
link lines of the source tree.

  lib/       the embedded library: includes only lib/ (and its public deeptam/ headers)
  ports/     board code (SIMD kernels, cpu detection, cameras): lib/ and ports/ only
  host/      host-side helpers (may allocate, throw, use threads): no cli/, bench/, examples/
  quant/     converters and quantization: no cli/, bench/, examples/
  examples/  programs a user copies: never cli/ (nor bench/)

Usage: layering_test.py SOURCE_DIR   (exit 0 when every rule holds; each breach is printed)
       layering_test.py --self-test    (plants one breach of each kind in a scratch tree)
"""
import os
import re
import sys

ROOMS = ('lib', 'ports', 'host', 'quant', 'cli', 'bench', 'examples', 'python', 'tests', 'train')
# room -> rooms its files may include (besides itself). 'deeptam' is lib's public include root.
ALLOWED = {
    'lib': {'deeptam'},
    'ports': {'deeptam', 'lib'},
    'host': {'deeptam', 'lib', 'ports'},
    'quant': {'deeptam', 'lib', 'ports', 'host'},
    'examples': {'deeptam', 'lib', 'ports', 'host', 'quant'},
}
# Targets defined in each room (their CMake link lines must respect the same rules).
TARGETS = {
    'ports': ('deeptam_capture_v4l2', 'deeptam_capture_libcamera', 'deeptam_opencv'),
    'host': ('deeptam_io', 'deeptam_json', 'deeptam_synthetic', 'deeptam_dataset', 'deeptam_eval',
             'deeptam_perf_model', 'deeptam_capture_v4l2_sim'),
    'quant': ('deeptam_quant',),
    'cli': ('deeptam_cli',),
    'bench': ('deeptam_bench_layers',),
}
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')
LINK = re.compile(r'target_link_libraries\s*\(([^)]*)\)', re.S)


def room_of_include(path):
    head = path.split('/', 1)[0]
    if head == 'deeptam':
        return 'deeptam'
    return head if head in ROOMS else None


def check_includes(src, room, breaches):
    allowed = ALLOWED[room] | {room}
    for dirpath, _, files in os.walk(os.path.join(src, room)):
        for name in files:
            if not name.endswith(('.h', '.cc', '.c', '.hpp', '.cpp')):
                continue
            path = os.path.join(dirpath, name)
            with open(path, encoding='utf-8', errors='replace') as f:
                for lineno, line in enumerate(f, 1):
                    m = INCLUDE.match(line)
                    if not m:
                        continue
                    target = room_of_include(m.group(1))
                    if target is not None and target not in allowed:
                        breaches.append('%s:%d: %s/ includes %s (%s/ may use only %s)' % (
                            os.path.relpath(path, src), lineno, room, m.group(1), room,
                            ', '.join(sorted(allowed))))


def check_links(src, room, breaches):
    allowed = ALLOWED[room] | {room}
    forbidden = {t: r for r, ts in TARGETS.items() if r not in allowed for t in ts}
    for dirpath, _, files in os.walk(os.path.join(src, room)):
        if 'CMakeLists.txt' not in files:
            continue
        path = os.path.join(dirpath, 'CMakeLists.txt')
        text = open(path, encoding='utf-8').read()
        for m in LINK.finditer(text):
            for word in m.group(1).split():
                if word in forbidden:
                    breaches.append('%s: %s/ links %s (a %s/ target)' % (
                        os.path.relpath(path, src), room, word, forbidden[word]))


def self_test():
    """Each rule must catch a planted breach, and a clean tree must pass."""
    import tempfile
    with tempfile.TemporaryDirectory() as src:
        for room in ALLOWED:
            os.makedirs(os.path.join(src, room))
        plants = [('lib/a.cc', '#include "ports/cpu/x.h"\n'),
                  ('lib/b.h', '#include "quant/quantize.h"\n'),
                  ('ports/c.cc', '#include "host/io/durable_file.h"\n'),
                  ('examples/d.cc', '#include "cli/commands.h"\n'),
                  ('lib/CMakeLists.txt', 'target_link_libraries(deeptam PRIVATE deeptam_io)\n')]
        clean = []
        check_all(src, clean)
        for rel, text in plants:
            with open(os.path.join(src, rel), 'w') as f:
                f.write(text)
        found = []
        check_all(src, found)
    ok = not clean and len(found) == len(plants)
    print('self-test: clean tree %d breach(es), %d planted, %d found: %s' % (
        len(clean), len(plants), len(found), 'ok' if ok else 'FAILED'))
    return 0 if ok else 1


def check_all(src, breaches):
    for room in ALLOWED:
        if not os.path.isdir(os.path.join(src, room)):
            breaches.append('%s/: missing (wrong SOURCE_DIR?)' % room)
            continue
        check_includes(src, room, breaches)
        check_links(src, room, breaches)


def main():
    if sys.argv[1:] == ['--self-test']:
        return self_test()
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[-1])
        return 2
    src = sys.argv[1]
    breaches = []
    check_all(src, breaches)
    for b in breaches:
        print(b)
    print('layering: %d breach(es) in %s' % (len(breaches), ', '.join(ALLOWED)))
    return 1 if breaches else 0


if __name__ == '__main__':
    sys.exit(main())
