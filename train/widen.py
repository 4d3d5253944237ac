"""Function-preserving widening of a trained network (Net2WiderNet, Chen et al. 2016), width 0.5 -> 1.0.

  /usr/bin/python3 -m train.widen --arch tracking1|tracking2|tracking3|mapping_fb --npz IN.npz --out OUT.npz
           [--from-width 0.5] [--to-width 1.0] [--split 0.05] [--seed 0]

How deeptam-full gets its starting point (docs/training.md, session 9): the CPU budget cannot train the
width-1.0 networks from scratch (about 4x the compute of width 0.5, which took hours per level), so they
start from the trained width-0.5 networks and are fine-tuned from there.

Every hidden channel c of the narrow network becomes the two channels 2c and 2c+1 of the wide one, with
the same incoming weights and bias, so both carry exactly the activation of c. A consumer's weight w on c
becomes w/2 + d on 2c and w/2 - d on 2c+1: their sum is w, so the wide network computes exactly the
function of the narrow one, for any d. The random d (--split, relative to the layer's weight spread)
gives the two copies different gradients, so fine-tuning can make them differ. The input, flow, depth
and motion channels keep their fixed counts. Interleaving the copies keeps concatenation intact: a
layer's input is a widened prefix (all hidden channels, in order) followed by fixed channels (the
4-channel flow of concat2). Dense layers work on blocks: motion_fc1 reads channel-major [C, h5, w5]
blocks and writes [V, 64] hypothesis blocks (section 5.4), which the 1x1 convolutions after it read as V
channels.

OUT.npz is fp16 (TF names), like the trainer's exports; --check (default on) runs both networks on
random inputs and fails if any output differs by more than fp16 rounding explains.
"""
import argparse
import json
import os

import numpy as np
import torch

from .deeptam_nets import NETWORKS, NUM_HYPOTHESES, DenseTF, load_npz, scaled_channels, tf_variables

ARCHS = ('tracking1', 'tracking2', 'tracking3', 'mapping_fb')   # the networks deeptam-full ships


def channel_map(n_old, n_new):
    """New index -> (old index, sign): a widened prefix of 2P interleaved copies, then F fixed channels."""
    p, f = n_new - n_old, 2 * n_old - n_new
    if p < 0 or f < 0:
        raise ValueError('cannot widen %d channels to %d (need n_old <= n_new <= 2 n_old)' % (n_old, n_new))
    old = np.concatenate([np.arange(2 * p) // 2, p + np.arange(f)])
    sign = np.concatenate([1 - 2 * (np.arange(2 * p) % 2), np.zeros(f)])
    return old, sign


def block_map(n_old, n_new, block):
    """Channel map over blocks of `block` consecutive elements (dense layers on flattened maps)."""
    old, sign = channel_map(n_old // block, n_new // block)
    j = np.arange(block)
    return (old[:, None] * block + j).reshape(-1), np.repeat(sign, block)


def widen_layer(narrow, wide, in_block, out_block, split, gen):
    """Set wide's parameters from narrow's (torch layouts; see the module docstring)."""
    w = narrow.weight.detach().double()
    if narrow.op == 'deconv':                     # [Cin, Cout, kh, kw] -> [Cout, Cin, kh, kw]
        w = w.transpose(0, 1)
    out_old, _ = block_map(narrow.cout, wide.cout, out_block)
    in_old, in_sign = block_map(narrow.cin, wide.cin, in_block)
    delta = torch.randn(w.shape, generator=gen, dtype=torch.float64) * (split * float(w.std()) / 2)
    mult = torch.as_tensor(np.where(in_sign != 0, 2.0, 1.0))
    shape = (1, -1) + (1,) * (w.dim() - 2)
    ww = (w[out_old][:, in_old] / mult.view(shape)
          + delta[out_old][:, in_old] * torch.as_tensor(in_sign).view(shape))
    if narrow.op == 'deconv':
        ww = ww.transpose(0, 1)
    with torch.no_grad():
        wide.weight.copy_(ww.to(wide.weight.dtype))
        wide.bias.copy_(narrow.bias.detach()[torch.as_tensor(out_old)])


def widen(narrow, wide, split=0.05, seed=0):
    gen = torch.Generator().manual_seed(seed)
    layers_n, layers_w = narrow.tf_layers(), wide.tf_layers()
    assert [l.tf_name for l in layers_n] == [l.tf_name for l in layers_w]
    for n, w in zip(layers_n, layers_w):
        in_block = out_block = 1
        if isinstance(n, DenseTF):
            # input: the channel-major flatten of motion_conv5 ([C, h5, w5] blocks of h5*w5 values)
            in_block = n.cin // scaled_channels(256, narrow.width)
            out_block = NUM_HYPOTHESES     # output: [V, 64], hypothesis j of channel c at c*64 + j
        widen_layer(n, w, in_block, out_block, split, gen)


def max_output_difference(narrow, wide, batch=2, seed=1):
    """Largest |narrow - wide| over every output, relative to the output's spread."""
    gen = torch.Generator().manual_seed(seed)
    inputs = narrow.example_inputs(batch=batch, generator=gen)
    with torch.no_grad():
        a, b = narrow(*inputs), wide(*inputs)
    worst = {}
    for k in a:
        if k.startswith('concat') or k == 'motion_fc1':    # features: widened by design
            continue
        scale = float(a[k].abs().max()) + 1e-12
        worst[k] = float((a[k] - b[k]).abs().max()) / scale
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--arch', required=True, choices=ARCHS)
    ap.add_argument('--npz', required=True, help='trained weights of the narrow network (TF names)')
    ap.add_argument('--out', required=True, help='widened weights (.npz, fp16) and a .json beside them')
    ap.add_argument('--from-width', type=float, default=0.5)
    ap.add_argument('--to-width', type=float, default=1.0)
    ap.add_argument('--split', type=float, default=0.05,
                    help='copy-split noise d relative to a layer weight spread (symmetry breaking)')
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    narrow, wide = NETWORKS[args.arch](width=args.from_width), NETWORKS[args.arch](width=args.to_width)
    load_npz(narrow, args.npz, allow_unknown=True)
    widen(narrow, wide, args.split, args.seed)
    v = {k: a.astype(np.float16) for k, a in tf_variables(wide).items()}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    np.savez(args.out, **v)
    load_npz(wide, args.out)                       # check what was written, fp16 included
    worst = max_output_difference(narrow, wide)
    info = dict(arch=args.arch, source=args.npz, from_width=args.from_width, to_width=args.to_width,
                split=args.split, seed=args.seed, max_relative_output_difference=worst)
    with open(os.path.splitext(args.out)[0] + '.json', 'w') as f:
        json.dump(info, f, indent=1, sort_keys=True)
    print(json.dumps(info, indent=1, sort_keys=True))
    bad = {k: d for k, d in worst.items() if d > 2e-2}
    if bad:
        raise SystemExit('widen.py: the widened network does not reproduce the narrow one: %s' % bad)


if __name__ == '__main__':
    main()
