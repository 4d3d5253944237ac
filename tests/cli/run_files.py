"""Checks that what `deeptam run` left in an output folder is whole: every trajectory line
parses, summary.json is JSON, every PNG and PLY is complete. Shared by run_outputs_test.py and
tests/reliability/kill_test.py (stdlib only: CI's Python has no imaging library)."""
import json
import os
import struct
import zlib


def trajectory_lines(path):
    """The lines of a TUM trajectory; raises ValueError for a torn or unparsable line."""
    with open(path, 'rb') as f:
        data = f.read()
    if data and not data.endswith(b'\n'):
        raise ValueError('%s: the last line is not whole' % path)
    lines = data.decode('ascii').splitlines(keepends=True)
    for i, line in enumerate(lines):
        fields = line.split()
        if len(fields) != 8:
            raise ValueError('%s:%d: %d fields, expected 8' % (path, i + 1, len(fields)))
        [float(v) for v in fields]
    return lines


def check_png(path):
    """Raises ValueError unless `path` is a complete PNG whose pixel data inflates to its size."""
    with open(path, 'rb') as f:
        data = f.read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        raise ValueError('%s: no PNG signature' % path)
    pos, idat, ihdr, ended = 8, b'', None, False
    while pos < len(data):
        if pos + 8 > len(data):
            raise ValueError('%s: truncated chunk header' % path)
        n, kind = struct.unpack('>I4s', data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        crc = data[pos + 8 + n:pos + 12 + n]
        if len(body) != n or len(crc) != 4 or zlib.crc32(kind + body) != struct.unpack('>I', crc)[0]:
            raise ValueError('%s: chunk %r truncated or corrupt' % (path, kind))
        if kind == b'IHDR':
            ihdr = struct.unpack('>IIBBBBB', body)
        elif kind == b'IDAT':
            idat += body
        elif kind == b'IEND':
            ended = True
        pos += 12 + n
    if ihdr is None or not ended:
        raise ValueError('%s: no IHDR or IEND' % path)
    w, h, depth, colour = ihdr[:4]
    channels = {0: 1, 2: 3, 6: 4}[colour]
    if len(zlib.decompress(idat)) != h * (1 + w * channels * depth // 8):
        raise ValueError('%s: pixel data of the wrong size' % path)


def check_ply(path):
    """Raises ValueError unless the binary PLY holds as many vertices as its header says."""
    with open(path, 'rb') as f:
        data = f.read()
    end = data.find(b'end_header\n')
    if not data.startswith(b'ply\n') or end < 0:
        raise ValueError('%s: no PLY header' % path)
    header = data[:end].decode('ascii').splitlines()
    count = next(int(l.split()[2]) for l in header if l.startswith('element vertex'))
    sizes = {'float': 4, 'uchar': 1, 'double': 8, 'int': 4}
    stride = sum(sizes[l.split()[1]] for l in header if l.startswith('property'))
    if len(data) - end - len(b'end_header\n') != count * stride:
        raise ValueError('%s: %d vertices declared, other body size' % (path, count))


def check_folder(out):
    """Checks every file under `out`; returns (trajectory lines or None, summary or None).
    Hidden '.NAME.partial' files are writes a kill interrupted: they are allowed, and nothing
    else may be incomplete."""
    lines, summary = None, None
    for root, _, files in os.walk(out):
        for name in files:
            path = os.path.join(root, name)
            if name.startswith('.') and name.endswith('.partial'):
                continue
            if name == 'trajectory.txt':
                lines = trajectory_lines(path)
            elif name == 'summary.json':
                with open(path) as f:
                    summary = json.load(f)
            elif name.endswith('.png'):
                check_png(path)
            elif name.endswith('.ply'):
                check_ply(path)
            else:
                raise ValueError('%s: unexpected file' % path)
    return lines, summary
