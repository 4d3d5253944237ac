#!/usr/bin/env python3
"""The layering rule at symbol level: no object of lib/ needs a symbol that only ports/ defines,
except the dispatch entry points lib/include/deeptam/dispatch.h declares (how the kernel table
and CPU detection reach lib). Reads the compiled objects of a build tree (BUILD_DIR/lib and
BUILD_DIR/ports CMakeFiles) with nm: undefined and defined external symbols.

Usage: symbols_test.py NM BUILD_DIR        (exit 0 when the rule holds; each breach is printed)
       symbols_test.py --self-test NM CXX  (plants one breach in two scratch objects)
"""
import glob
import os
import re
import subprocess
import sys
import tempfile

# Demangled-name prefixes lib/ may take from ports/: the declarations of deeptam/dispatch.h.
ALLOWED = ('deeptam::host_isa(', 'deeptam::compiled_isa(', 'deeptam::default_kernels(',
           'deeptam::isa_options_from_env(')

# nm -A: 'file.o:<address> T name' or 'file.o:<spaces> U name'.
LINE = re.compile(r'^(.*?\.o):\s*(?:[0-9a-fA-F]+\s+)?(\S)\s+(.*)$')


def symbols(nm, objects):
    """(defined, undefined) demangled external symbols of the objects."""
    defined, undefined = set(), {}
    for i in range(0, len(objects), 200):
        chunk = objects[i:i + 200]
        out = subprocess.run([nm, '-C', '-g', '-A'] + chunk, check=True,
                             capture_output=True, text=True).stdout
        for line in out.splitlines():
            m = LINE.match(line)
            if not m:
                continue
            path, kind, name = m.groups()
            if kind == 'U':
                undefined.setdefault(name, set()).add(os.path.basename(path))
            elif kind not in ('w', 'v'):
                defined.add(name)
    return defined, undefined


def objects_of(build, room):
    return sorted(glob.glob(os.path.join(build, room, 'CMakeFiles', 'deeptam*.dir', '**', '*.o'),
                            recursive=True))


def breaches(nm, lib_objs, port_objs):
    lib_def, lib_undef = symbols(nm, lib_objs)
    port_def, _ = symbols(nm, port_objs)
    out = []
    for name, users in sorted(lib_undef.items()):
        if name in lib_def or name not in port_def or name.startswith(ALLOWED):
            continue
        out.append('%s: lib/ needs %s, defined only in ports/' % (', '.join(sorted(users)), name))
    return out


def self_test(nm, cxx):
    with tempfile.TemporaryDirectory() as d:
        def obj(name, code):
            src = os.path.join(d, name + '.cc')
            with open(src, 'w') as f:
                f.write(code)
            o = os.path.join(d, name + '.o')
            subprocess.run([cxx, '-c', src, '-o', o], check=True)
            return o
        lib = obj('lib', 'namespace deeptam { int port_only(); int default_kernels();\n'
                  'int use() { return port_only() + default_kernels(); } }\n')
        port = obj('port', 'namespace deeptam { int port_only() { return 1; }\n'
                   'int default_kernels() { return 2; } }\n')
        found = breaches(nm, [lib], [port])
        if len(found) != 1 or 'port_only' not in found[0]:
            print('self-test: expected one breach (port_only), got %r' % found)
            return 1
        print('self-test: the planted breach was found, the allowed entry point was not')
        return 0


def main(argv):
    if len(argv) == 4 and argv[1] == '--self-test':
        return self_test(argv[2], argv[3])
    if len(argv) != 3:
        print(__doc__)
        return 2
    nm, build = argv[1], argv[2]
    lib_objs, port_objs = objects_of(build, 'lib'), objects_of(build, 'ports')
    if not lib_objs or not port_objs:
        print('no objects under %s/lib or %s/ports: build the deeptam target first' %
              (build, build))
        return 1
    found = breaches(nm, lib_objs, port_objs)
    for b in found:
        print(b)
    print('symbols: %d breach(es); %d lib objects, %d ports objects' % (
        len(found), len(lib_objs), len(port_objs)))
    return 1 if found else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
