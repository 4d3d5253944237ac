"""fakequant.py against the C++ quantizer and int8 executor, bit for bit, on the golden fixtures.

For every fixture (tests/golden/fixtures: tracking level 1, mapping fb / nb / refine) the C++ side
(deeptam_py.quant.int8_trace) builds the float graph from the fixture's weights, calibrates on the fixture's
inputs, quantizes and runs the int8 model. For every conv / deconv / dense layer, fakequant recomputes the
tables from the twin's own float weights and the activation scales of the int8 model, and the int8 output from
the C++ input codes, in the twin's geometry. Both must equal the C++ tables and output codes exactly. The graph
inputs are re-quantized with quantize_input and compared with the C++ quantize op's codes.

Run:  DEEPTAM_PY_DIR=<build>/python /usr/bin/python3 -m unittest -v train.tests.test_fakequant   (in the repo root)
"""

import json
import os
import unittest

import numpy as np
import torch

from train import deeptam_nets as D
from train import fakequant as FQ
from train import tracking_data as td

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXTURES = os.path.join(REPO, 'tests', 'golden', 'fixtures')

try:
    deeptam_py = td.import_deeptam_py()
except ImportError:  # pragma: no cover
    if os.environ.get('DEEPTAM_PY_DIR'):  # ctest names the module: it must load
        raise
    deeptam_py = None


def nhwc(*parts):
    """NCHW [1, C, H, W] arrays -> one NHWC float32 buffer with the channels concatenated in order."""
    return np.ascontiguousarray(np.concatenate([p.transpose(0, 2, 3, 1) for p in parts], axis=3), np.float32)


def load(name):
    z = np.load(os.path.join(FIXTURES, name + '.npz'))
    meta = json.loads(bytes(z['meta/config_json']).decode())
    cfg = dict(meta['config'])
    if 'resolution' in cfg:
        cfg['resolution'] = tuple(cfg['resolution'])
    if meta['kind'] == 'tracking':
        model, arch = D.TrackingLevel(**cfg), 'tracking%d' % cfg['level']
        inputs = dict(flow_input=nhwc(z['inputs/flow_input']), depth_input=nhwc(z['inputs/depth_input']))
        labels = 32   # ignored by the tracking builder
    else:
        cls = dict(mapping_fb=D.MappingFB, mapping_nb=D.MappingNB, mapping_refine=D.MappingRefine)[meta['kind']]
        model, arch, labels = cls(**cfg), meta['kind'], cfg['labels']
        if arch == 'mapping_fb':
            inputs = dict(fb_input=nhwc(z['inputs/image'], z['inputs/cv']))
        elif arch == 'mapping_nb':
            d_prev = z['inputs/depth_labels'][:, :1] / np.float32(0.8)   # labels = D_prev * linspace(0.8, 1.2)
            inputs = dict(nb_input=nhwc(z['inputs/image'], z['inputs/cv']), d_prev=nhwc(d_prev.astype(np.float32)))
        else:
            inputs = dict(refine_input=nhwc(z['inputs/image'], z['inputs/depth'], z['inputs/cv']))
    D.load_npz(model, os.path.join(FIXTURES, name + '.npz'))
    w, h = cfg.get('resolution', (0, 0))
    return model, arch, cfg['width'], labels, w, h, inputs


def codes_nchw(t):
    c = torch.as_tensor(t['codes'].astype(np.int64))
    return c.permute(0, 3, 1, 2) if c.dim() == 4 else c


@unittest.skipIf(deeptam_py is None, 'deeptam_py not found (set DEEPTAM_PY_DIR to <build>/python)')
class FakeQuantBitExactTest(unittest.TestCase):
    def check_fixture(self, name, method='minmax'):
        model, arch, width, labels, w, h, inputs = load(name)
        trace = deeptam_py.quant.int8_trace(os.path.join(FIXTURES, name + '.npz'), arch, width, labels, w, h,
                                            inputs, method)
        layers = {l.tf_name: l for l in model.tf_layers()}
        tensors = trace['tensors']
        self.assertGreater(len(trace['layers']), 5)
        checked = 0
        for L in trace['layers']:
            self.assertTrue(L['name'] in layers, 'no twin layer for %s' % L['name'])
            layer = layers[L['name']]
            x, y = tensors[L['input']], tensors[L['output']]
            if L['type'] == 'fully_connected' and np.asarray(x['codes']).ndim == 4 and L['attrs'][0] == 0:
                self.fail('%s: NHWC flatten of a spatial input is not a twin layout' % L['name'])
            alpha = float(L['alpha']) if L['activation'] == 'leaky_relu' else 1.0
            if layer.act == 'lrelu':
                self.assertEqual(np.float32(L['alpha']), np.float32(D.LEAK), L['name'])
            t = FQ.quantize_layer(layer, x['scale'], y['scale'][0], alpha)
            order = FQ.core_neuron_order(layer)       # twin channel of each .dtq output channel
            if order is None:
                order = np.arange(layer.cout)
            for k in ('weights', 'weight_scale', 'bias', 'requant'):
                ref = np.asarray(L[k])
                got = t[k][order].reshape(ref.shape)
                self.assertTrue(np.array_equal(got, ref), '%s %s: %d values differ' % (
                    L['name'], k, int(np.sum(np.asarray(got) != ref))))
            q = FQ.layer_int8(layer, codes_nchw(x), x['zero_point'], t, int(y['zero_point'][0]), L['activation'])
            q = q[:, torch.as_tensor(order)]
            ref = codes_nchw(y).to(torch.int8).reshape(q.shape)
            diff = int((q != ref).sum())
            self.assertEqual(diff, 0, '%s: %d of %d output codes differ' % (L['name'], diff, q.numel()))
            checked += 1
        # The graph inputs' quantize ops (NB's d_prev only feeds the float soft-argmin: no quantize op).
        quantized = [n for n in inputs if n + '/quantized' in tensors]
        self.assertTrue(quantized and set(quantized) >= set(inputs) - {'d_prev'}, quantized)
        for n in quantized:
            t = tensors[n + '/quantized']
            x = torch.as_tensor(inputs[n]).permute(0, 3, 1, 2)
            q = FQ.quantize_input(x, t['scale'], t['zero_point'])
            self.assertTrue(torch.equal(q, codes_nchw(t).to(torch.int8)), n)
        return checked

    def test_tracking_level1(self):
        self.assertGreaterEqual(self.check_fixture('tracking_level1'), 20)

    def test_mapping_fb(self):
        self.assertGreaterEqual(self.check_fixture('mapping_fb', 'mse'), 10)

    def test_mapping_nb(self):
        self.assertGreaterEqual(self.check_fixture('mapping_nb', 'percentile'), 10)

    def test_mapping_refine(self):
        self.assertGreaterEqual(self.check_fixture('mapping_refine'), 10)


class FakeQuantRulesTest(unittest.TestCase):
    """The rounding rules on their edge cases (independent of C++)."""

    def test_requant_rounds_half_up_once(self):
        # M = 0.5: mult 2^30, shift 0 -> acc * 0.5 rounded half toward +inf: 5 -> 3, -5 -> -2, -3 -> -1.
        rq = np.array([[1 << 30, 0, 1 << 30, 0]], np.int32)
        acc = torch.tensor([[5], [-5], [-3], [4]], dtype=torch.int64)
        self.assertEqual(FQ.requant(acc, rq, 0).view(-1).tolist(), [3, -2, -1, 2])

    def test_multiplier(self):
        self.assertEqual(FQ.quantize_multiplier(0.5), (1 << 30, 0))
        self.assertEqual(FQ.quantize_multiplier(1.0), (1 << 30, 1))
        self.assertEqual(FQ.quantize_multiplier(2.0 ** -40), (0, 0))      # dead channel
        m, s = FQ.quantize_multiplier(1.0 - 2.0 ** -40)                    # rounds to 2^31 -> 2^30, shift + 1
        self.assertEqual((m, s), (1 << 30, 1))

    def test_lround_is_half_away(self):
        self.assertEqual(FQ.lround([2.5, -2.5, 0.49999999999999994, -1.5]).tolist(), [3, -3, 0, -2])

    def test_leaky_relu_uses_the_negative_pair(self):
        l = D.Conv2dTF('c', 1, 1, (1, 1))
        with torch.no_grad():
            l.weight.fill_(1.0)
            l.bias.zero_()
        t = FQ.quantize_layer(l, [0.1], 0.1)
        q = FQ.layer_int8(l, torch.tensor([[[[-100, 100]]]]), [0], t, 0)
        self.assertEqual(q.view(-1).tolist(), [-10, 100])


if __name__ == '__main__':
    unittest.main()
