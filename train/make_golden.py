"""Regenerate the golden fixtures tests/golden/fixtures/<net>.npz from the PyTorch twins.

Usage (in the repository root):  /usr/bin/python3 -m train.make_golden [--out DIR]

Each fixture is one uncompressed .npz (fixed seeds, deterministic):
  <TF variable name>        weights, float32, TF layouts (conv [kh,kw,Cin,Cout], deconv [4,4,Cout,Cin],
                            dense [Nin,Nout]) -- exactly what export_npz writes
  inputs/<name>             float32 network inputs, NCHW as in the original graph, batch 1
  outputs/<name>            float32 outputs, NCHW (tracking motion outputs: [1,6,64] samples, [1,6] mean,
                            [1,6,6] covariance), computed in float64 from the float32 weights and inputs
  meta/config_json          uint8 bytes of a JSON object: net, config (width, labels, resolution, level),
                            inputs / outputs (names in forward order), description
Readers that feed the weights to a converter take only the keys that start with 'net_'.
"""

import argparse
import json
import os

import numpy as np
import torch

from . import deeptam_nets as D

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, 'tests', 'golden', 'fixtures')
# The generator label stored in every fixture's meta: the fixture bytes include it, so it stays as written.
GENERATOR = 'tools/train/make_golden.py'

# Reduced widths/resolutions that keep every code path: tracking level 1 at its native 80x60 (16->15 row
# crop in refine2); mapping at 64x48, whose stride-2 inputs have the same parities as at 320x240
# (all even; deepest map 3x4 like 15x20) and whose sizes divide by 16.
FIXTURES = [
    dict(net='tracking_level1', kind='tracking', config=dict(level=1, width=0.125, resolution=[80, 60]),
         seed=101,
         outputs=['predict_flow3_near', 'predict_flow3_far', 'predict_flow0_near', 'predict_flow0_far',
                  'concat2', 'motion_fc1', 'predict_motion_samples', 'predict_motion', 'predict_motion_sigma']),
    dict(net='mapping_fb', kind='mapping_fb', config=dict(width=0.0625, labels=8, resolution=[64, 48]),
         seed=102, outputs=['predict_depth0_raw', 'predict_depth']),
    dict(net='mapping_nb', kind='mapping_nb', config=dict(width=0.125, labels=8, resolution=[64, 48]),
         seed=103, outputs=['cost', 'predict_depth']),
    dict(net='mapping_refine', kind='mapping_refine', config=dict(width=0.0625, labels=8, resolution=[64, 48]),
         seed=104, outputs=['predict_depth']),
]

DESCRIPTION = {
    'tracking': 'TrackingLevel: flow_input [1,14,H,W] = img_near, img_far, img_near2 (RGB each), dep_near, '
                'dep_far, current RGB; depth_input [1,2,H,W] = [dep_near, dep_far]. Flows are 0.01*head; '
                'predict_motion_samples[:, :, j] = 0.1*motion_predict of hypothesis j (which receives '
                'motion_fc1[c*64+j]); predict_motion = mean over j; sigma = cov (1/64) + 0.1 I. concat2 is '
                'the refine2 concat [upconv, conv2_1, upsample_flow3to2] after the top-left crop.',
    'mapping_fb': 'MappingFB: input concat [image, cv] (3+L ch); predict_depth0_raw = r; predict_depth = '
                  '(1-|tanh r|)*Z_0 + |tanh r|*Z_{L-1} with Z = depth_labels.',
    'mapping_nb': 'MappingNB: input concat [image, cv]; cv also feeds the dead cv_encoder/conv0 (not computed); '
                  'cost = learned cost L; predict_depth = sum_l softmax(-L)_l * depth_labels_l.',
    'mapping_refine': 'MappingRefine: input concat [image, depth, cv] (4+L ch); predict_depth linear output.',
}


def build(meta):
    cfg = dict(meta['config'])
    if 'resolution' in cfg:
        cfg['resolution'] = tuple(cfg['resolution'])
    kind = meta['kind']
    if kind == 'tracking':
        return D.TrackingLevel(**cfg)
    return {'mapping_fb': D.MappingFB, 'mapping_nb': D.MappingNB, 'mapping_refine': D.MappingRefine}[kind](**cfg)


def run(model, inputs):
    """Outputs in float64 arithmetic from the (float32-valued) weights and inputs, returned as float32."""
    m = model.double()
    try:
        with torch.no_grad():
            out = m(*[x.double() for x in inputs])
    finally:
        model.float()
    return {k: v.float() for k, v in out.items()}


def randomize(model, seed):
    """He-normal kernels, N(0, 0.1^2) biases (non-zero so that a dropped bias is detected)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for l in model.tf_layers():
            l.reset_parameters(g)
            l.bias.copy_(0.1 * torch.randn(l.bias.shape, generator=g))
    return model


def make(spec, out_dir):
    meta = dict(net=spec['net'], kind=spec['kind'], config=spec['config'], seed=spec['seed'])
    model = randomize(build(meta), spec['seed'])
    g = torch.Generator().manual_seed(spec['seed'] + 1000)
    inputs = model.example_inputs(batch=1, generator=g)
    names = list(model.input_names())
    out = run(model, inputs)
    meta.update(inputs=names, outputs=spec['outputs'], description=DESCRIPTION[spec['kind']],
                layout='NCHW, batch 1, float32; weights under TF variable names in TF layouts',
                generator=GENERATOR)
    arrays = dict(D.tf_variables(model))
    for n, x in zip(names, inputs):
        arrays['inputs/' + n] = np.ascontiguousarray(x.numpy().astype(np.float32))
    for n in spec['outputs']:
        arrays['outputs/' + n] = np.ascontiguousarray(out[n].numpy().astype(np.float32))
    arrays['meta/config_json'] = np.frombuffer(json.dumps(meta, sort_keys=True).encode('utf-8'), dtype=np.uint8)
    path = os.path.join(out_dir, spec['net'] + '.npz')
    np.savez(path, **arrays)
    stats = ', '.join('%s %s |max| %.3g' % (n, list(out[n].shape), float(out[n].abs().max()))
                      for n in spec['outputs'])
    return path, os.path.getsize(path), D.count_params(model), stats


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--out', default=DEFAULT_OUT)
    args = ap.parse_args()
    torch.set_num_threads(2)
    os.makedirs(args.out, exist_ok=True)
    total = 0
    for spec in FIXTURES:
        path, size, params, stats = make(spec, args.out)
        total += size
        print('%-60s %9d bytes  %7d params  %s' % (os.path.relpath(path), size, params, stats))
    print('total %d bytes' % total)


if __name__ == '__main__':
    main()
