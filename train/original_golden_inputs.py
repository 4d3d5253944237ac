"""Writes the inputs of the original-graph golden fixtures as .npz files named after the .dtq graph inputs.

Usage:  /usr/bin/python3 -m train.original_golden_inputs OUT_DIR [--variant K]

OUT_DIR/<arch>.npz holds, for each of tracking1..3, mapping_fb, mapping_nb and mapping_refine, the inputs that
tests/golden/original/*/generator.txt describes (regenerated with golden_values.py), concatenated and laid out
as the converted graphs take them (NHWC): what `deeptam exec` and `deeptam quantize --model X --calib` read
(docs/golden-original.md "Int8 on the original graphs"). --variant K (K >= 1) draws other values of the same
distributions (the generator's names get the suffix "#K"), e.g. held-out inputs for an int8 evaluation.
"""

import os
import sys

import numpy as np

from . import golden_values as G

FIXTURES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'tests', 'golden', 'original')

# graph input name -> the original NCHW inputs whose channels it concatenates
GRAPH_INPUTS = {
    'tracking1': {'flow_input': ['tracking1/flow_input'], 'depth_input': [('tracking1/flow_input', 9, 11)]},
    'tracking2': {'flow_input': ['tracking2/flow_input'], 'depth_input': [('tracking2/flow_input', 9, 11)]},
    'tracking3': {'flow_input': ['tracking3/flow_input'], 'depth_input': [('tracking3/flow_input', 9, 11)]},
    'mapping_fb': {'fb_input': ['mapping_fb/image', 'mapping_fb/cv']},
    'mapping_nb': {'nb_input': ['mapping_nb/image', 'mapping_nb/cv'], 'd_prev': ['mapping_nb/d_prev']},
    'mapping_refine': {'refine_input': ['mapping_refine/image', 'mapping_refine/depth', 'mapping_refine/cv']},
}


def read_inputs(variant):
    specs = {}
    for group in ('tracking', 'mapping'):
        with open(os.path.join(FIXTURES, group, 'generator.txt')) as f:
            for line in f:
                p = line.split()
                if p and p[0] == 'input':
                    dims = [int(d) for d in p[2].split('x')]
                    name = p[1] + ('#%d' % variant if variant else '')
                    specs[p[1]] = G.values(name, dims, float.fromhex(p[3]), float.fromhex(p[4]))
    return specs


def main():
    args = sys.argv[1:]
    variant = 0
    if len(args) == 3 and args[1] == '--variant':
        variant = int(args[2])
        args = args[:1]
    if len(args) != 1 or variant < 0:
        sys.exit(__doc__)
    out = args[0]
    os.makedirs(out, exist_ok=True)
    specs = read_inputs(variant)
    for arch, inputs in GRAPH_INPUTS.items():
        arrays = {}
        for name, parts in inputs.items():
            chans = []
            for p in parts:
                a = specs[p[0]][:, p[1]:p[2]] if isinstance(p, tuple) else specs[p]
                chans.append(a)
            arrays[name] = np.ascontiguousarray(np.concatenate(chans, axis=1).transpose(0, 2, 3, 1))
        np.savez(os.path.join(out, arch + '.npz'), **arrays)
        print(arch, {k: list(v.shape) for k, v in arrays.items()})


if __name__ == '__main__':
    main()
