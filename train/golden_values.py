"""The deterministic value generator of the original-graph golden fixtures (docs/golden-original.md).

Every weight and every input of tests/golden/original is a pure function of (name, element index, scale,
offset), so the fixtures store no values: the C++ twin (tests/support/original_golden.h) regenerates them bit for bit.

  key      = FNV-1a 64 of the UTF-8 name
  z        = key + (i + 1) * 0x9E3779B97F4A7C15            (mod 2^64; i = element index, row-major)
  z        = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9; z = (z ^ (z >> 27)) * 0x94D049BB133111EB; z ^= z >> 31
  t        = ((z >> 40) + 0.5) * 2^-23 - 1                 (float64, exact; uniform in (-1, 1), symmetric)
  value    = float32(float32(scale * t) + float32(offset)) (scale * t in float64, rounded once to float32)

Only this file and tests/support/original_golden.cc implement it. OriginalGolden.GeneratorMatchesPython
(tests/golden/original_golden_test.cc) holds the C++ side to values printed by this one, and the test's shard
rebuild checks every regenerated tensor against the CRC32C that TensorFlow stored.
"""

import numpy as np

GAMMA = np.uint64(0x9E3779B97F4A7C15)
MIX1 = np.uint64(0xBF58476D1CE4E5B9)
MIX2 = np.uint64(0x94D049BB133111EB)


def name_key(name):
    h = 0xCBF29CE484222325
    for b in name.encode('utf-8'):
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def values(name, shape, scale, offset=0.0):
    """float32 array of `shape` for variable/input `name` (see the module docstring)."""
    n = int(np.prod(shape, dtype=np.int64)) if len(shape) else 1
    with np.errstate(over='ignore'):
        i = np.arange(1, n + 1, dtype=np.uint64)
        z = np.uint64(name_key(name)) + i * GAMMA
        z = (z ^ (z >> np.uint64(30))) * MIX1
        z = (z ^ (z >> np.uint64(27))) * MIX2
        z = z ^ (z >> np.uint64(31))
    t = ((z >> np.uint64(40)).astype(np.float64) + 0.5) * 2.0 ** -23 - 1.0
    v = (float(scale) * t).astype(np.float32) + np.float32(offset)
    return v.astype(np.float32).reshape(shape)
