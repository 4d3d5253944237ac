"""Tests of the PyTorch DeepTAM twins: TF semantics helpers, exact layer tables, params/MACs, export/import.

Run (in the repository root):  /usr/bin/python3 -m unittest -v train.tests.test_deeptam_nets
(all training tests: /usr/bin/python3 -m unittest discover -t . -s train/tests -v)

The per-layer check parses every layer table of shared/deeptam/ARCHITECTURE.md (found via $DEEPTAM_ARCH_MD,
<repo>/shared/deeptam or <repo>/../shared/deeptam) and compares every row (name, op, kernel, stride, pads,
Cin, Cout, output size, activation, kernel shape, params, MACs) and each block total; it is skipped if the
document is absent, but hand-copied rows are always checked.
"""

import io
import json
import os
import re
import sys
import tempfile
import unittest

import numpy as np
import torch
import torch.nn.functional as F

from train import deeptam_nets as D

torch.set_num_threads(2)
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXTURES = os.path.join(REPO, 'tests', 'golden', 'fixtures')


def _arch_md():
    cands = [os.environ.get('DEEPTAM_ARCH_MD', ''),
             os.path.join(REPO, 'shared', 'deeptam', 'ARCHITECTURE.md'),
             os.path.join(os.path.dirname(REPO), 'shared', 'deeptam', 'ARCHITECTURE.md')]
    for c in cands:
        if c and os.path.isfile(c):
            return c
    return None


_TABLE_CACHE = {}


def table_of(model_key):
    """Cached layer_table of a default-configured network."""
    if model_key not in _TABLE_CACHE:
        if model_key.startswith('tracking'):
            m = D.TrackingLevel(int(model_key[-1]))
        else:
            m = {'fb': D.MappingFB, 'nb': D.MappingNB, 'refine': D.MappingRefine}[model_key]()
        _TABLE_CACHE[model_key] = (m, {r['name']: r for r in D.layer_table(m)})
    return _TABLE_CACHE[model_key]


def model_key_for_prefix(prefix):
    m = re.match(r'net_[FM](\d)/', prefix)
    if m:
        return 'tracking%s' % m.group(1)
    if prefix.startswith('net_D_fb/'):
        return 'fb'
    if prefix.startswith('net_D_iter_D_refine/net_D_single_refine/'):
        return 'refine'
    if prefix.startswith('net_D_iter_D_refine/'):
        return 'nb'
    raise KeyError(prefix)


def _int(s):
    return int(s.replace(',', '').strip())


def parse_arch_tables(text):
    """-> list of tables: dict(prefix, rows=[dict], totals=dict or None)."""
    tables = []
    cur = None
    for line in text.splitlines():
        m = re.search(r'variable scope \(prefix `([^`]+)`\)', line)
        if m and line.startswith('|'):
            cur = dict(prefix=m.group(1), rows=[], totals=None)
            tables.append(cur)
            continue
        if cur is not None and re.match(r'\|\s*\d+\s*\|', line):
            cells = [c.strip() for c in line.strip().strip('|').split('|')]
            scope = re.search(r'`([^`]+)`', cells[1]).group(1)
            cur['rows'].append(dict(name=cur['prefix'] + scope, op=cells[2], kernel=cells[3], stride=cells[4],
                                    pad=cells[5], cin=_int(cells[6]), cout=_int(cells[7]), out=cells[8],
                                    act=cells[9], kernel_shape=cells[10], params=_int(cells[11]),
                                    macs=_int(cells[12])))
            continue
        m = re.match(r'\*\*Totals \(.*\)\*\*: parameters = ([\d,]+); MACs = ([\d,]+).*unused at inference: '
                     r'([\d,]+) params, ([\d,]+) MACs', line)
        if m and tables and tables[-1]['totals'] is None:
            tables[-1]['totals'] = dict(params=_int(m.group(1)), macs=_int(m.group(2)),
                                        unused_params=_int(m.group(3)), unused_macs=_int(m.group(4)))
    return tables


def fmt_row(r):
    """Our row in the document's notation, for comparison."""
    if r['op'] == 'dense':
        kernel = stride = pad = '-'
    else:
        kernel = '%dx%d' % r['kernel']
        stride = '%dx%d' % r['stride']
        if r['op'] == 'deconv':
            pad = 'SAME (crop %d,%d)' % (r['crop'][0], r['crop'][1])
            assert r['crop'][0:2] == r['crop'][2:4]
        else:
            pad = '%d,%d,%d,%d' % r['pad'] + (' (VALID)' if r['padding'] == 'VALID' else '')
    return dict(op=r['op'], kernel=kernel, stride=stride, pad=pad, cin=r['cin'], cout=r['cout'],
                out='%dx%d' % r['out'], act='lrelu0.1' if r['act'] == 'lrelu' else 'none',
                kernel_shape='[%s]' % ','.join(str(s) for s in r['kernel_shape']), params=r['params'],
                macs=r['macs'])


def conv_ref(x, w, stride, pads):
    """Direct loops of the section 3.1 formula; x [C,H,W], w [kh,kw,Cin,Cout] (TF layout)."""
    kh, kw, cin, cout = w.shape
    pt, pb, pl, pr = pads
    H, W = x.shape[1:]
    ho = (H + pt + pb - kh) // stride[0] + 1
    wo = (W + pl + pr - kw) // stride[1] + 1
    y = np.zeros((cout, ho, wo))
    for o in range(cout):
        for i in range(ho):
            for j in range(wo):
                s = 0.0
                for c in range(cin):
                    for u in range(kh):
                        for v in range(kw):
                            yy, xx = i * stride[0] + u - pt, j * stride[1] + v - pl
                            if 0 <= yy < H and 0 <= xx < W:
                                s += w[u, v, c, o] * x[c, yy, xx]
                y[o, i, j] = s
    return y


def deconv_ref(x, w, stride, crop_before, out_hw):
    """Scatter formula of section 3.3: y[o, s*i+u-cb] += W[u,v,o,c] x[c,i,j]; w [kh,kw,Cout,Cin]."""
    kh, kw, cout, cin = w.shape
    H, W = x.shape[1:]
    y = np.zeros((cout,) + tuple(out_hw))
    for c in range(cin):
        for i in range(H):
            for j in range(W):
                for u in range(kh):
                    for v in range(kw):
                        yy, xx = stride * i + u - crop_before[0], stride * j + v - crop_before[1]
                        if 0 <= yy < out_hw[0] and 0 <= xx < out_hw[1]:
                            y[:, yy, xx] += w[u, v, :, c] * x[c, i, j]
    return y


class TFSemanticsTest(unittest.TestCase):
    def test_same_pad_table(self):
        # section 3.1 table
        for k, p in ((3, (1, 1)), (5, (2, 2)), (7, (3, 3)), (9, (4, 4))):
            self.assertEqual(D.tf_same_pads(60, k, 1), p)
            self.assertEqual(D.tf_same_pads(15, k, 1), p)
        for k, p in ((3, (0, 1)), (5, (1, 2)), (7, (2, 3)), (9, (3, 4))):
            self.assertEqual(D.tf_same_pads(240, k, 2), p)
            self.assertEqual(D.tf_same_pads(4, k, 2), p)
        self.assertEqual(D.tf_same_pads(15, 3, 2), (1, 1))
        self.assertEqual(D.tf_same_out(15, 2), 8)
        self.assertEqual(D.tf_valid_out(60, 3, 2), 29)
        self.assertEqual(D.tf_valid_out(240, 5, 4), 59)

    def test_same_conv_stride2_even_hand_case(self):
        # 1 channel 4x4 input 0..15, 3x3 all-ones kernel, stride 2, SAME: pad top/left 0, bottom/right 1,
        # so y[i,j] = sum of x[2i:2i+3, 2j:2j+3] (clipped at the bottom/right).
        x = np.arange(16, dtype=np.float64).reshape(4, 4)
        hand = np.array([[x[0:3, 0:3].sum(), x[0:3, 2:4].sum()],
                         [x[2:4, 0:3].sum(), x[2:4, 2:4].sum()]])
        self.assertEqual(hand.tolist(), [[45.0, 39.0], [66.0, 50.0]])
        layer = D.Conv2dTF('t/conv', 1, 1, (3, 3), (2, 2), 'SAME', act=None).double()
        with torch.no_grad():
            layer.set_tf_kernel(torch.ones(3, 3, 1, 1, dtype=torch.float64))
            layer.bias.zero_()
        self.assertEqual(layer.pads(4, 4), (0, 1, 0, 1))
        y = layer(torch.from_numpy(x)[None, None])[0, 0].detach().numpy()
        np.testing.assert_array_equal(y, hand)
        # PyTorch's symmetric padding=1 would give a different answer (sanity of the test itself)
        sym = torch.nn.functional.conv2d(torch.from_numpy(x)[None, None], torch.ones(1, 1, 3, 3, dtype=torch.float64),
                                         stride=2, padding=1)[0, 0].numpy()
        self.assertFalse(np.array_equal(sym, hand))

    def test_conv_random_vs_loops(self):
        g = torch.Generator().manual_seed(1)
        for (k, s, pad, H, W) in (((3, 1), (2, 1), 'SAME', 6, 5), ((1, 5), (1, 2), 'SAME', 3, 8),
                                  ((5, 1), (4, 1), 'VALID', 13, 3), ((3, 3), (1, 1), 'SAME', 4, 5)):
            layer = D.Conv2dTF('t/c', 2, 3, k, s, pad, act='lrelu').double()
            with torch.no_grad():
                layer.weight.copy_(torch.randn(layer.weight.shape, generator=g, dtype=torch.float64))
                layer.bias.copy_(torch.randn(3, generator=g, dtype=torch.float64))
            x = torch.randn(1, 2, H, W, generator=g, dtype=torch.float64)
            ref = conv_ref(x[0].numpy(), layer.tf_kernel().numpy(), s, layer.pads(H, W))
            ref += layer.bias.detach().numpy()[:, None, None]
            ref = np.where(ref > 0, ref, 0.1 * ref)
            np.testing.assert_allclose(layer(x)[0].detach().numpy(), ref, rtol=1e-12, atol=1e-12)

    def test_deconv_crop(self):
        self.assertEqual(D.tf_deconv_same(8, 4, 2), (16, 1, 1))
        self.assertEqual(D.tf_deconv_same(15, 4, 2), (30, 1, 1))
        self.assertEqual(D.tf_deconv_same(5, 3, 2), (10, 0, 1))   # asymmetric: extra crop at the end
        # hand case: one input pixel of value 1 at (0,0), kernel W[u,v] = 10u+v; SAME crop 1 -> y[Y,X] =
        # W[Y+1, X+1] for Y, X in {0,1,2}; output 2x2 of a 1x1 input, i.e. y = [[11,12],[21,22]].
        layer = D.Deconv2dTF('t/upconv', 1, 1, act=None).double()
        w = np.array([[10 * u + v for v in range(4)] for u in range(4)], dtype=np.float64)
        with torch.no_grad():
            layer.set_tf_kernel(torch.from_numpy(w)[:, :, None, None])
            layer.bias.zero_()
        y = layer(torch.ones(1, 1, 1, 1, dtype=torch.float64))[0, 0].detach().numpy()
        np.testing.assert_array_equal(y, [[11.0, 12.0], [21.0, 22.0]])

    def test_deconv_random_vs_scatter(self):
        g = torch.Generator().manual_seed(2)
        for k, H, W in ((4, 3, 4), (4, 2, 5), (3, 3, 2)):
            layer = D.Deconv2dTF('t/up', 2, 3, act='lrelu', kernel=k).double()
            with torch.no_grad():
                layer.weight.copy_(torch.randn(layer.weight.shape, generator=g, dtype=torch.float64))
                layer.bias.copy_(torch.randn(3, generator=g, dtype=torch.float64))
            x = torch.randn(1, 2, H, W, generator=g, dtype=torch.float64)
            ct, cb, cl, cr = layer.crops(H, W)
            ref = deconv_ref(x[0].numpy(), layer.tf_kernel().numpy(), 2, (ct, cl), (2 * H, 2 * W))
            ref += layer.bias.detach().numpy()[:, None, None]
            ref = np.where(ref > 0, ref, 0.1 * ref)
            np.testing.assert_allclose(layer(x)[0].detach().numpy(), ref, rtol=1e-12, atol=1e-12)

    def test_deconv_subpixel_matches_conv_transpose(self):
        # values and all three gradients of the stride-1 conv + pixel-shuffle form vs F.conv_transpose2d
        g = torch.Generator().manual_seed(3)
        for cin, cout, H, W, k in ((3, 5, 4, 7, 4), (2, 1, 1, 1, 4), (6, 4, 9, 5, 4), (2, 3, 3, 3, 2)):
            ins = [torch.randn(2, cin, H, W, generator=g, dtype=torch.float64, requires_grad=True),
                   torch.randn(cin, cout, k, k, generator=g, dtype=torch.float64, requires_grad=True),
                   torch.randn(cout, generator=g, dtype=torch.float64, requires_grad=True)]
            gy = torch.randn(2, cout, 2 * (H - 1) + k, 2 * (W - 1) + k, generator=g, dtype=torch.float64)
            outs = []
            for f in (lambda x, w, b: F.conv_transpose2d(x, w, b, 2),
                      lambda x, w, b: D.conv_transpose_subpixel(x, w, b, (2, 2))):
                y = f(*ins)
                grads = torch.autograd.grad(y, ins, gy)
                outs.append([y] + list(grads))
            for a, b in zip(*outs):
                np.testing.assert_allclose(b.detach().numpy(), a.detach().numpy(), rtol=1e-12, atol=1e-12)

    def test_dense_channel_major(self):
        layer = D.DenseTF('t/fc', 2 * 2 * 3, 1, act=None).double()
        x = torch.arange(12, dtype=torch.float64).reshape(1, 2, 2, 3)   # value = c*6 + h*3 + w
        w = np.zeros((12, 1))
        w[7, 0] = 1.0                       # row 7 = channel 1, h 0, w 1
        with torch.no_grad():
            layer.set_tf_kernel(torch.from_numpy(w))
            layer.bias.zero_()
        self.assertEqual(layer(x).item(), float(x[0, 1, 0, 1]))

    def test_tracking_crop_concat(self):
        a = torch.arange(16 * 20, dtype=torch.float32).reshape(1, 1, 16, 20)
        b = torch.zeros(1, 2, 15, 20)
        c = D.crop_concat([a, b])
        self.assertEqual(tuple(c.shape), (1, 3, 15, 20))
        self.assertTrue(torch.equal(c[:, 0:1], a[:, :, 0:15]))     # top 15 rows kept

    def test_lrelu_slope(self):
        self.assertEqual(D.lrelu(torch.tensor([-2.0, 3.0], dtype=torch.float64)).tolist(), [-0.2, 3.0])

    def test_width_rounding(self):
        self.assertEqual(D.scaled_channels(24, 1.0), 24)
        self.assertEqual(D.scaled_channels(24, 0.5), 12)
        self.assertEqual(D.scaled_channels(3, 0.5), 2)      # 1.5 -> 2 (half up)
        self.assertEqual(D.scaled_channels(5, 0.5), 3)      # 2.5 -> 3 (half up, not to even)
        self.assertEqual(D.scaled_channels(24, 0.3), 7)
        self.assertEqual(D.scaled_channels(16, 0.01), 1)    # never below 1


EXPECTED = {
    # name: (params, macs_all, macs_needed)  -- docs/design.md section 1
    'tracking1': (3327122, 274788096, 212580096),
    'tracking2': (3333330, 976361856, 727529856),
    'tracking3': (5197082, 3864905472, 2869577472),
    'fb': (7320273, 13109452800, 13109452800),
    'nb': (2709824, 10452172800, 9980313600),
    'refine': (8291537, 13435084800, 13435084800),
}


class CountsTest(unittest.TestCase):
    def test_totals_match_architecture(self):
        lines = []
        tot = [0, 0, 0]
        for key in ('tracking1', 'tracking2', 'tracking3', 'fb', 'nb', 'refine'):
            model, rows = table_of(key)
            params = sum(r['params'] for r in rows.values())
            macs = sum(r['macs'] for r in rows.values())
            needed = sum(r['macs'] for r in rows.values() if r['used'])
            self.assertEqual(params, D.count_params(model), key)
            got = (params, macs, needed)
            lines.append('%-10s params %11s  MACs %15s  needed %15s   expected %s' % (
                key, format(params, ','), format(macs, ','), format(needed, ','),
                ' / '.join(format(v, ',') for v in EXPECTED[key])))
            self.assertEqual(got, EXPECTED[key], key)
            if key.startswith('tracking'):
                tot = [t + v for t, v in zip(tot, got)]
        lines.append('%-10s params %11s  MACs %15s  needed %15s   expected 11,857,534 / 5,116,055,424 / '
                     '3,809,687,424' % ('tracking', format(tot[0], ','), format(tot[1], ','), format(tot[2], ',')))
        self.assertEqual(tuple(tot), (11857534, 5116055424, 3809687424))
        stack = D.TrackingStack()
        self.assertEqual(D.count_params(stack), 11857534)
        sys.stderr.write('\n' + '\n'.join(lines) + '\n')

    def test_reduced_labels_and_width(self):
        # 16 labels: FB/NB input 19 channels, NB cost volume 16; width 0.5 halves the hidden channels
        nb = D.MappingNB(width=0.5, labels=16, resolution=(128, 96))
        rows = {r['name']: r for r in D.layer_table(nb)}
        p = 'net_D_iter_D_refine/'
        self.assertEqual(rows[p + 'depth_encoder/conv0y']['kernel_shape'], (7, 1, 19, 16))
        self.assertEqual(rows[p + 'cv_encoder/conv0y']['kernel_shape'], (3, 1, 16, 16))
        self.assertEqual(rows[p + 'decoder/refine1/costvolumex']['kernel_shape'], (1, 3, 16, 16))
        self.assertEqual(rows[p + 'decoder/refine1/costvolumey']['kernel_shape'], (3, 1, 16, 16))
        rf = {r['name']: r for r in D.layer_table(D.MappingRefine(width=0.5, labels=8, resolution=(64, 48)))}
        self.assertEqual(rf['net_D_iter_D_refine/net_D_single_refine/depth_org_reso/conv0y']['kernel_shape'],
                         (9, 1, 12, 16))
        t = D.TrackingLevel(3, width=0.5)
        self.assertEqual(t.values_per_hypothesis, 16)          # 128*2*4 // 64
        self.assertEqual(t.motion_fc1.tf_kernel().shape, (1024, 1024))
        with self.assertRaises(ValueError):
            D.MappingFB(resolution=(100, 60))
        with self.assertRaises(ValueError):
            D.TrackingLevel(3, resolution=(160, 120))          # motion_conv5 would be empty


# rows copied by hand from the ARCHITECTURE.md layer tables (checked even without the document)
HAND_ROWS = [
    ('tracking1', 'net_F1/flowdepth/conv1y', dict(pad='0,1,0,0', out='30x80', macs=4147200)),
    ('tracking1', 'net_F1/flowdepth/conv3y', dict(pad='1,1,0,0', out='8x20', macs=2949120)),
    ('tracking1', 'net_F1/flowdepth/refine2/upconv', dict(pad='SAME (crop 1,1)', out='16x20',
                                                          kernel_shape='[4,4,64,128]')),
    ('tracking1', 'net_F1/flowdepth/refine1/upconv', dict(cin=132, out='30x40', macs=30412800)),
    ('tracking1', 'net_M1/motion/motion_conv5x', dict(out='2x3', pad='0,0,0,0 (VALID)')),
    ('tracking1', 'net_M1/motion/motion_fc1', dict(kernel_shape='[1536,1536]', params=2360832)),
    ('tracking1', 'net_M1/motion/motion_conv6', dict(out='64x1', macs=36864)),
    ('tracking3', 'net_M3/motion/motion_conv3y', dict(kernel_shape='[5,1,48,96]', out='14x77')),
    ('tracking3', 'net_M3/motion/motion_fc1', dict(kernel_shape='[2048,2048]')),
    ('fb', 'net_D_fb/depth_encoder/conv1y', dict(pad='2,3,0,0', out='120x320', macs=825753600)),
    ('fb', 'net_D_fb/depth_encoder/conv2x', dict(pad='0,0,1,2', out='60x80')),
    ('fb', 'net_D_fb/decoder/refine3/upconv', dict(kernel_shape='[4,4,128,512]', out='60x80')),
    ('fb', 'net_D_fb/decoder/refine1/conv2', dict(act='none', kernel_shape='[3,3,24,1]')),
    ('nb', 'net_D_iter_D_refine/cv_encoder/conv0_1y', dict(cin=32, kernel_shape='[3,1,32,32]')),
    ('nb', 'net_D_iter_D_refine/decoder/refine3/upconv', dict(kernel_shape='[4,4,128,256]')),
    ('refine', 'net_D_iter_D_refine/net_D_single_refine/depth_org_reso/conv1y', dict(pad='3,4,0,0')),
    ('refine', 'net_D_iter_D_refine/net_D_single_refine/depth_org_reso/predict_depth0/conv1',
     dict(cin=64, macs=1061683200)),
]


class LayerTableTest(unittest.TestCase):
    def test_hand_rows(self):
        for key, name, want in HAND_ROWS:
            _, rows = table_of(key)
            got = fmt_row(rows[name])
            for k, v in want.items():
                self.assertEqual(got[k], v, '%s %s' % (name, k))

    def test_every_row_of_architecture_md(self):
        path = _arch_md()
        if path is None:
            self.skipTest('ARCHITECTURE.md not found')
        with open(path, encoding='utf-8') as f:
            tables = parse_arch_tables(f.read())
        self.assertEqual(len(tables), 9)
        seen = {}
        n_rows = 0
        for t in tables:
            key = model_key_for_prefix(t['prefix'])
            _, rows = table_of(key)
            for doc in t['rows']:
                self.assertIn(doc['name'], rows, 'layer of the document missing in the twin')
                got = fmt_row(rows[doc['name']])
                for k in ('op', 'kernel', 'stride', 'pad', 'cin', 'cout', 'out', 'act', 'kernel_shape', 'params',
                          'macs'):
                    self.assertEqual(got[k], doc[k], '%s: %s' % (doc['name'], k))
                seen.setdefault(key, set()).add(doc['name'])
                n_rows += 1
            tot = t['totals']
            self.assertIsNotNone(tot)
            names = [d['name'] for d in t['rows']]
            self.assertEqual(sum(rows[n]['params'] for n in names), tot['params'])
            self.assertEqual(sum(rows[n]['macs'] for n in names), tot['macs'])
            self.assertEqual(sum(rows[n]['params'] for n in names if not rows[n]['used']), tot['unused_params'])
            self.assertEqual(sum(rows[n]['macs'] for n in names if not rows[n]['used']), tot['unused_macs'])
        for key, names in seen.items():
            _, rows = table_of(key)
            self.assertEqual(set(rows), names, 'twin layers not in the document for %s' % key)
        self.assertEqual(n_rows, 3 * (24 + 18) + 28 + 38 + 26)


def _randomize(model, seed):
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for l in model.tf_layers():
            l.reset_parameters(g)
            l.bias.copy_(0.1 * torch.randn(l.bias.shape, generator=g))
    return model


class ForwardTest(unittest.TestCase):
    def test_tracking_level1_80x60(self):
        m = _randomize(D.TrackingLevel(1, width=0.5), 3)
        g = torch.Generator().manual_seed(4)
        fi, di = m.example_inputs(generator=g)
        with torch.no_grad():
            out = m(fi, di)
        self.assertEqual(tuple(out['concat2'].shape), (1, 32 + 32 + 4, 15, 20))   # 16->15 row crop
        self.assertEqual(tuple(out['concat0'].shape), (1, 28, 60, 80))
        self.assertEqual(tuple(out['predict_flow3_near'].shape), (1, 2, 8, 10))
        self.assertEqual(tuple(out['predict_flow0_far'].shape), (1, 2, 60, 80))
        self.assertEqual(tuple(out['predict_motion_samples'].shape), (1, 6, 64))
        # hypothesis j = strided sub-vector f[c*64 + j] through the shared 1x1 convs (section 5.4)
        f = out['motion_fc1'][0].double().numpy()
        V = m.values_per_hypothesis
        def tfk(layer):
            return layer.tf_kernel().double().numpy()[0, 0], layer.bias.detach().double().numpy()
        (w6, b6), (w7, b7), (w8, b8) = tfk(m.motion_conv6), tfk(m.motion_conv7), tfk(m.motion_predict)
        lr = lambda v: np.where(v > 0, v, 0.1 * v)
        for j in (0, 1, 37, 63):
            h = np.array([f[c * 64 + j] for c in range(V)])
            o = 0.1 * ((lr(lr(h @ w6 + b6) @ w7 + b7)) @ w8 + b8)
            np.testing.assert_allclose(out['predict_motion_samples'][0, :, j].numpy(), o, rtol=1e-4, atol=1e-6)
        s = out['predict_motion_samples'][0].double()
        np.testing.assert_allclose(out['predict_motion'][0].numpy(), s.mean(1).numpy(), rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(out['predict_motion_sigma'][0].numpy(),
                                   (np.cov(s.numpy(), bias=True) + 0.1 * np.eye(6)), rtol=1e-4, atol=1e-6)
        self.assertTrue(torch.equal(out['predict_rotation'], out['predict_motion'][:, 0:3]))
        with self.assertRaises(ValueError):
            m(fi[:, :, :, :40], di[:, :, :, :40])

    def test_motion_predict_bias_shifts_the_increment_exactly(self):
        # train/debias_tracking.py removes an output offset through motion_predict's bias
        m = _randomize(D.TrackingLevel(1, width=0.5), 5)
        fi, di = m.example_inputs(generator=torch.Generator().manual_seed(6))
        delta = torch.tensor([0.3, -0.2, 0.1, 0.05, -0.4, 0.25])
        with torch.no_grad():
            before = m(fi, di)['predict_motion'][0].double()
            m.motion_predict.bias += delta
            after = m(fi, di)['predict_motion'][0].double()
        np.testing.assert_allclose((after - before).numpy(), D.MOTION_SCALE * delta.double().numpy(), atol=1e-6)

    def test_tracking_level3_full_resolution_forward(self):
        # one real forward at 320x240 and full width (about 3.9 GMAC)
        m = D.TrackingLevel(3)
        fi, di = m.example_inputs(generator=torch.Generator().manual_seed(5))
        with torch.no_grad():
            out = m(fi, di, with_aux=False)
        self.assertEqual(tuple(out['concat0'].shape), (1, 56, 240, 320))
        self.assertEqual(tuple(out['concat2'].shape), (1, 132, 60, 80))
        self.assertEqual(tuple(out['motion_fc1'].shape), (1, 2048))
        self.assertNotIn('predict_flow0_near', out)
        self.assertTrue(torch.isfinite(out['predict_motion']).all())

    def test_mapping_outputs(self):
        fb = _randomize(D.MappingFB(width=0.25, resolution=(64, 48)), 6)
        img, cv, z = fb.example_inputs(generator=torch.Generator().manual_seed(7))
        with torch.no_grad():
            o = fb(img, cv, z)
            o2 = fb(img, cv)
        r = o['predict_depth0_raw']
        torch.testing.assert_close(o['predict_depth'], 0.01 + 2.49 * torch.tanh(r).abs(), rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(o['predict_depth'], o2['predict_depth'], rtol=1e-5, atol=1e-6)

        nb = _randomize(D.MappingNB(width=0.25, labels=8, resolution=(64, 48)), 8)
        img, cv, z = nb.example_inputs(generator=torch.Generator().manual_seed(9))
        with torch.no_grad():
            o = nb(img, cv, z)
            p = torch.softmax(-o['cost'], 1)
            torch.testing.assert_close(o['predict_depth'], (p * z).sum(1, keepdim=True))
            self.assertEqual(tuple(o['cost'].shape), (1, 8, 48, 64))
            # the dead cv_encoder/conv0 does not influence anything
            for l in (nb.cv_conv0.y, nb.cv_conv0.x):
                l.weight.mul_(3.0)
            o3 = nb(img, cv, z, run_dead=True)
        self.assertTrue(torch.equal(o['predict_depth'], o3['predict_depth']))
        self.assertEqual(tuple(o3['cv_encoder_conv0'].shape), (1, 8, 48, 64))

        rf = _randomize(D.MappingRefine(width=0.25, labels=8, resolution=(64, 48)), 10)
        with torch.no_grad():
            o = rf(*rf.example_inputs(generator=torch.Generator().manual_seed(11)))
        self.assertEqual(tuple(o['predict_depth'].shape), (1, 1, 48, 64))


def _small_models():
    return [_randomize(D.TrackingLevel(1, width=0.25), 20),
            _randomize(D.MappingFB(width=0.125, labels=8, resolution=(64, 48)), 21),
            _randomize(D.MappingNB(width=0.125, labels=8, resolution=(64, 48)), 22),
            _randomize(D.MappingRefine(width=0.125, labels=8, resolution=(64, 48)), 23)]


class ExportImportTest(unittest.TestCase):
    def _run(self, m, inputs):
        with torch.no_grad():
            return m(*inputs)

    def test_round_trip_identical_outputs(self):
        with tempfile.TemporaryDirectory() as d:
            for i, m in enumerate(_small_models()):
                path = os.path.join(d, 'w%d.npz' % i)
                D.export_npz(m, path)
                with np.load(path) as z:
                    exp = D.expected_variables(m)
                    self.assertEqual(sorted(z.files), sorted(exp))
                    for n, s in exp.items():
                        self.assertEqual(z[n].shape, s)
                        self.assertEqual(z[n].dtype, np.float32)
                fresh = _randomize(type(m)(**m.config) if not isinstance(m, D.TrackingLevel)
                                   else D.TrackingLevel(**m.config), 99)
                inputs = m.example_inputs(generator=torch.Generator().manual_seed(30 + i))
                a, b = self._run(m, inputs), self._run(fresh, inputs)
                self.assertFalse(torch.equal(list(a.values())[-1], list(b.values())[-1]))
                D.load_npz(fresh, path)
                b = self._run(fresh, inputs)
                for k in a:
                    self.assertTrue(torch.equal(a[k], b[k]), '%s %s' % (type(m).__name__, k))

    def test_tf_layouts(self):
        m = D.TrackingLevel(1)
        v = D.tf_variables(m)
        self.assertEqual(v['net_F1/flowdepth/conv0y/kernel'].shape, (3, 1, 14, 24))
        self.assertEqual(v['net_F1/flowdepth/upsample_flow3to2/upconv/kernel'].shape, (4, 4, 4, 4))
        self.assertEqual(v['net_F1/flowdepth/refine1/upconv/kernel'].shape, (4, 4, 48, 132))
        self.assertEqual(v['net_M1/motion/motion_conv1_by/kernel'].shape, (3, 1, 2, 16))
        self.assertEqual(v['net_M1/motion/motion_predict/kernel'].shape, (1, 1, 16, 6))
        self.assertEqual(v['net_M1/motion/motion_fc1/kernel'].shape, (1536, 1536))
        self.assertEqual(v['net_M1/motion/motion_fc1/bias'].shape, (1536,))
        # layout: TF kernel[u, v, c, o] == torch weight[o, c, u, v]; deconv TF [u,v,o,c] == torch [c,o,u,v]
        w = m.conv0.y.weight.detach().numpy()
        self.assertEqual(v['net_F1/flowdepth/conv0y/kernel'][2, 0, 5, 7], w[7, 5, 2, 0])
        w = m.refine1.weight.detach().numpy()
        self.assertEqual(v['net_F1/flowdepth/refine1/upconv/kernel'][1, 3, 7, 100], w[100, 7, 1, 3])
        w = m.motion_fc1.weight.detach().numpy()
        self.assertEqual(v['net_M1/motion/motion_fc1/kernel'][10, 20], w[20, 10])

    def test_load_errors(self):
        m = D.TrackingLevel(1, width=0.25)
        good = dict(D.tf_variables(m))
        bad = dict(good)
        del bad['net_F1/flowdepth/conv0y/bias']
        bad['net_M1/motion/motion_fc1/kernel'] = np.zeros((3, 4), np.float32)
        bad['net_F1/flowdepth/bogus/kernel'] = np.zeros(1, np.float32)
        bad['net_F9/x/bias'] = np.zeros(1, np.float32)
        with self.assertRaises(D.NpzLoadError) as cm:
            D.load_tf_variables(m, bad)
        msg = str(cm.exception)
        self.assertIn('missing variable(s) (1): net_F1/flowdepth/conv0y/bias', msg)
        fc = good['net_M1/motion/motion_fc1/kernel'].shape
        self.assertIn('net_M1/motion/motion_fc1/kernel: model expects %s, file has [3, 4]' % list(fc), msg)
        self.assertIn('unknown variable(s) (2): net_F1/flowdepth/bogus/kernel, net_F9/x/bias', msg)
        # unknown variables may be allowed (e.g. one level out of a full tracker file)
        extra = dict(good)
        extra['net_F2/flowdepth/conv0y/kernel'] = np.zeros(1, np.float32)
        D.load_tf_variables(m, extra, allow_unknown=True)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, 'stack.npz')
            stack = D.TrackingStack(width=0.25)
            D.export_npz(stack, path)
            with self.assertRaises(D.NpzLoadError):
                D.load_npz(m, path)
            D.load_npz(m, path, allow_unknown=True)
            self.assertTrue(torch.equal(m.motion_fc1.weight, stack.levels[0].motion_fc1.weight))


class MiscTest(unittest.TestCase):
    def test_backward(self):
        m = D.TrackingLevel(1, width=0.25)
        out = m(*m.example_inputs(generator=torch.Generator().manual_seed(40)))
        loss = out['predict_motion'].abs().sum() + out['predict_flow0_near'].abs().mean()
        loss.backward()
        self.assertTrue(all(p.grad is not None for p in m.parameters()))

    def test_cli(self):
        buf = io.StringIO()
        old, sys.stdout = sys.stdout, buf
        try:
            self.assertEqual(D.main(['--arch', 'mapping_refine']), 0)
        finally:
            sys.stdout = old
        info = json.loads(buf.getvalue())
        self.assertEqual((info['params'], info['macs_needed']), (8291537, 13435084800))


class WidenTest(unittest.TestCase):
    """train/widen.py: the widened network computes the narrow one's function, in float32."""

    def _check(self, narrow, wide):
        from train import widen
        torch.manual_seed(3)
        for l in narrow.tf_layers():            # non-zero biases, so that bias copying is exercised
            with torch.no_grad():
                l.bias.normal_(0.0, 0.1)
        widen.widen(narrow, wide, split=0.3, seed=5)
        worst = widen.max_output_difference(narrow, wide)
        self.assertTrue(worst)
        for k, d in worst.items():
            self.assertLess(d, 2e-5, k)
        # the split gives the two copies of a channel different outgoing weights
        w = wide.tf_layers()[1].weight.detach()          # consumer of the first widened layer
        self.assertGreater(float((w[:, 0] - w[:, 1]).abs().max()), 0.0)
        self.assertTrue(torch.allclose(w[::2, 0] + w[::2, 1], narrow.tf_layers()[1].weight.detach()[:, 0],
                                       atol=1e-6))

    def test_tracking_level1(self):
        self._check(D.TrackingLevel(1, 0.5), D.TrackingLevel(1, 1.0))

    def test_tracking_level2(self):
        self._check(D.TrackingLevel(2, 0.5), D.TrackingLevel(2, 1.0))

    def test_mapping_fb(self):
        self._check(D.MappingFB(0.5, 8, (64, 48)), D.MappingFB(1.0, 8, (64, 48)))

    def test_channel_map(self):
        from train import widen
        old, sign = widen.channel_map(3, 5)       # 2 widened channels, 1 fixed
        self.assertEqual(old.tolist(), [0, 0, 1, 1, 2])
        self.assertEqual(sign.tolist(), [1, -1, 1, -1, 0])
        with self.assertRaises(ValueError):
            widen.channel_map(3, 7)


class GoldenFixtureTest(unittest.TestCase):
    """The stored fixtures are reproduced by the current code (make_golden.py regenerates them)."""

    def test_fixtures(self):
        if not os.path.isdir(FIXTURES):
            self.skipTest('no fixtures')
        from train import make_golden
        files = sorted(f for f in os.listdir(FIXTURES) if f.endswith('.npz'))
        self.assertEqual(len(files), 4)
        total = 0
        for f in files:
            path = os.path.join(FIXTURES, f)
            total += os.path.getsize(path)
            with np.load(path) as z:
                meta = json.loads(bytes(z['meta/config_json']).decode('utf-8'))
                model = make_golden.build(meta)
                D.load_npz(model, path)
                inputs = [torch.from_numpy(z['inputs/' + n]) for n in meta['inputs']]
                with torch.no_grad():
                    out = make_golden.run(model, inputs)
                for n in meta['outputs']:
                    ref = z['outputs/' + n]
                    got = out[n].numpy()
                    scale = max(float(np.abs(ref).max()), 1e-30)
                    self.assertLess(float(np.abs(got - ref).max()) / scale, 1e-5, '%s %s' % (f, n))
        self.assertLess(total, 2.2e6)


if __name__ == '__main__':
    unittest.main()
