"""Tests of the mapping training pipeline (train/mapping_data.py, train_mapping.py).

  DEEPTAM_PY_DIR=<build>/python /usr/bin/python3 -m unittest -v train.tests.test_mapping   (in the repo root)

Needs a deeptam_py with the mapping bindings (skipped without); the round trip through `deeptam convert` runs when
DEEPTAM_CLI names the binary (ctest sets both).
"""

import math
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np
import torch

from train import mapping_data as md
from train import tracking_data as td
from train import train_mapping as tm
from train.deeptam_nets import MappingFB, MappingNB, export_npz, load_npz, tf_variables

try:
    dp = td.import_deeptam_py()
    if not hasattr(dp, 'mapping'):
        dp = None
except ImportError:
    dp = None

SIZE = (64, 48)
LABELS = 8


def render_store(frames=6, seed=3):
    src = dp.Source(scenes=1, frames=frames, seed=seed, fps=10.0)
    rgb = np.zeros((1, frames, 240, 320, 3), np.uint8)
    inv = np.zeros((1, frames, 240, 320), np.float32)
    w2c = np.zeros((1, frames, 4, 4))
    for i in range(frames):
        rb = np.zeros((240, 320, 3), np.uint8)
        db = np.zeros((240, 320), np.float32)
        c2w = np.asarray(src.render_into(0, i, rb, db)).reshape(4, 4)
        rgb[0, i] = rb
        with np.errstate(divide='ignore'):
            inv[0, i] = np.where(db > 0, 1.0 / db, np.nan)
        w2c[0, i] = np.linalg.inv(c2w)
    pairs = td.find_pairs(inv[0], w2c[0], td.canonical_intrinsics(dp), max_gap=4)
    return td.FrameStore('synthetic', 3, rgb, inv, w2c, [pairs])


class ResolutionTest(unittest.TestCase):
    def test_sizes(self):
        self.assertEqual(md.parse_resolution('128x96'), (128, 96))
        self.assertEqual(md.parse_resolution('320x240'), (320, 240))
        for bad in ('160x120', '100x96', '128', 'axb'):
            with self.assertRaises(ValueError):
                md.parse_resolution(bad)

    def test_resize_inv_keeps_pixel_centres(self):
        inv = np.arange(240 * 320, dtype=np.float32).reshape(240, 320)
        r = md.resize_inv(inv, (128, 96))
        # output pixel x covers input [2.5x, 2.5x+2.5): the input pixel under its centre is floor(2.5x + 1.25)
        self.assertEqual(r[0, 0], inv[1, 1])
        self.assertEqual(r[1, 1], inv[3, 3])
        self.assertEqual(r[95, 127], inv[238, 318])


class LossTest(unittest.TestCase):
    def test_hand_case(self):
        pred = torch.tensor([[[[1.0, 2.0], [1.0, 1.0]]]])
        gt = torch.tensor([[[[1.0, 1.0], [1.0, float('nan')]]]])
        # L1 over the 3 pixels with a GT: (0 + 1 + 0) / 3
        self.assertAlmostEqual(tm.l1_inverse_depth(pred, gt).item(), 1.0 / 3.0, places=6)
        # h = 1 only (h = 2, 4 do not fit 2x2); at (0,0): g_pred = (0, (2-1)/(2+1)), g_gt = (0, 0)
        self.assertAlmostEqual(tm.sc_inv_gradient(pred, gt).item(), 1.0 / 3.0, places=5)
        loss, parts = tm.depth_loss(pred, gt, 2.0, 3.0)
        self.assertAlmostEqual(parts['loss'], 2.0 / 3.0 + 1.0, places=5)
        # a missing GT at (0,1) removes the only gradient position and that pixel from L1
        gt2 = torch.tensor([[[[1.0, float('nan')], [1.0, 1.0]]]])
        self.assertAlmostEqual(tm.l1_inverse_depth(pred, gt2).item(), 0.0, places=6)
        self.assertAlmostEqual(tm.sc_inv_gradient(pred, gt2).item(), 0.0, places=6)

    def test_gradient_term_is_scale_invariant_and_multiscale(self):
        g = torch.Generator().manual_seed(0)
        gt = torch.rand(2, 1, 16, 16, generator=g) + 0.2
        pred = gt * (1 + 0.2 * torch.rand(2, 1, 16, 16, generator=g))
        a = tm.sc_inv_gradient(pred, gt).item()
        self.assertGreater(a, 0.01)
        self.assertAlmostEqual(tm.sc_inv_gradient(3 * pred, 3 * gt).item(), a, places=4)
        self.assertLess(tm.sc_inv_gradient(pred, gt, scales=(1,)).item(), a)
        self.assertAlmostEqual(tm.sc_inv_gradient(gt, gt).item(), 0.0, places=5)

    def test_depth_metrics_hand_case(self):
        inv_pred = np.array([0.5, 0.25, np.nan, 1.0])      # depths 2, 4, -, 1
        inv_gt = np.array([1.0, 0.25, 0.5, np.nan])        # depths 1, 4, 2, -
        m = md.depth_metrics(inv_pred, inv_gt)
        self.assertEqual(m['n'], 2)
        self.assertAlmostEqual(m['l1_rel'], 0.5)                       # (|2-1|/1 + 0) / 2
        self.assertAlmostEqual(m['sc_inv'], math.log(2.0) / 2.0)       # E = (log 2, 0)
        self.assertAlmostEqual(m['l1_inv'], 0.25)                      # (|0.5-1| + 0) / 2
        self.assertAlmostEqual(m['coverage'], 2.0 / 3.0)
        # L1-rel normalises by the GT (the reference example swaps the arguments; 10.2)
        self.assertAlmostEqual(md.depth_metrics(inv_gt[:2], inv_pred[:2])['l1_rel'], 0.25)


@unittest.skipIf(dp is None, 'deeptam_py with mapping bindings not built')
class CacheTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.manual_seed(0)
        cls.tmp = tempfile.mkdtemp(prefix='test_mapping_')
        cls.store = render_store()
        cls.path = md.build_cache(cls.tmp, SIZE, LABELS, frames=3, samples=6, seed=5, real_fraction=0.0,
                                  workers=1, stores=[cls.store], dp=dp, log=lambda *_: None)
        cls.fb = MappingFB(0.25, LABELS, SIZE)
        cls.fb_npz = os.path.join(cls.tmp, 'fb.npz')
        export_npz(cls.fb, cls.fb_npz)
        cls.tag = md.build_nb_cache(cls.path, cls.fb, cls.fb_npz, workers=1, log=lambda *_: None)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_shapes_and_contents(self):
        c = md.MappingCache(self.path, 'r', nb=self.tag)
        self.assertTrue(c.complete())
        W, H = SIZE
        self.assertEqual(c.key.shape, (6, H, W, 3))
        self.assertEqual(c.cv_fb.shape, (6, LABELS, H, W))
        self.assertEqual(c.frames.shape, (6, 3, H, W, 3))
        for s in range(c.S):
            si, q, i, js = c.meta['samples'][s]
            self.assertTrue(1 <= len(js) <= 3 and i not in js)
            key, gt, frames, Rs, ts = md.frame_set_inputs(self.store, q, i, js, SIZE)
            C, Z = md.cost_volume(dp, key, frames, Rs, ts, LABELS)
            self.assertTrue(np.array_equal(c.key[s], key))
            self.assertTrue(np.array_equal(c.cv_fb[s], C.astype(np.float16)))
            self.assertTrue(np.array_equal(c.gt[s], gt.astype(np.float16), equal_nan=True))
            self.assertGreater(np.isfinite(gt).mean(), 0.5)
            self.assertAlmostEqual(float(Z[0, 0, 0]), 0.01, places=6)
            # narrow band: around the frozen FB's output
            with torch.no_grad():
                d = self.fb(torch.from_numpy(md.unit_image(key[None])),
                            torch.from_numpy(np.asarray(c.cv_fb[s:s + 1], np.float32)))['predict_depth'][0, 0]
            self.assertLess(np.abs(np.asarray(c.dprev[s], np.float32) - d.numpy()).max(), 2e-3)
            Cn, _ = md.cost_volume(dp, key, frames, Rs, ts, LABELS, 'narrow', base=np.asarray(c.dprev[s], np.float32))
            self.assertTrue(np.array_equal(c.cv_nb[s], Cn.astype(np.float16)))
        b = next(md.CacheBatches(c, 4, seed=0))
        self.assertEqual(b['image'].shape, (4, 3, H, W))
        self.assertEqual(b['cv_nb'].shape, (4, LABELS, H, W))
        self.assertEqual(b['dprev'].shape, (4, 1, H, W))
        self.assertTrue(-0.5 <= b['image'].min() and b['image'].max() <= 0.5)

    def test_flip_is_the_cost_volume_of_the_mirrored_scene(self):
        c = md.MappingCache(self.path, 'r')
        si, q, i, js = c.meta['samples'][0]
        key, gt, frames, Rs, ts = md.frame_set_inputs(self.store, q, i, js, SIZE)
        S = np.diag([-1.0, 1.0, 1.0]).astype(np.float32)
        C, _ = md.cost_volume(dp, key, frames, Rs, ts, LABELS)
        Cm, _ = md.cost_volume(dp, key[:, ::-1], [f[:, ::-1] for f in frames], [S @ R @ S for R in Rs],
                               [S @ t for t in ts], LABELS)
        err = np.abs(Cm - C[..., ::-1])
        self.assertLess(np.median(err), 1e-5)
        self.assertLess(np.mean(err > 1e-3), 0.01)       # a few samples can land on the other side of a border
        b = md.CacheBatches(c, 1).get(np.array([0]), flips=np.array([True]))
        self.assertTrue(np.array_equal(b['cv_fb'][0], np.asarray(c.cv_fb[0], np.float32)[..., ::-1]))


@unittest.skipIf(dp is None, 'deeptam_py with mapping bindings not built')
class SplitTest(unittest.TestCase):
    def test_forbidden_frames_refused_when_drawn(self):
        n = 4
        st = td.FrameStore('7scenes_train', 3, np.zeros((1, n, 16, 16, 3), np.uint8),
                           np.ones((1, n, 16, 16), np.float32), np.tile(np.eye(4), (1, n, 1, 1)),
                           [[(0, 1), (1, 0), (0, 2)]], frame_ids=np.array([[396, 397, 398, 399]]),
                           forbidden=td.FORBIDDEN_FOR_TRAINING)
        pl = md.partner_lists(st)
        self.assertEqual(pl[(0, 0)], [1, 2])
        md.draw_frame_set(st, pl, sorted(pl), np.random.default_rng(0), 2)
        st.frame_ids = np.array([[396, 450, 451, 399]])        # sneaked in after construction
        with self.assertRaises(AssertionError):
            for s in range(20):
                md.draw_frame_set(st, pl, [(0, 0)], np.random.default_rng(s), 2)

    def test_validation_takes_only_selection_frames(self):
        n = 3
        data = dict(rgb=np.zeros((n, 48, 64, 3), np.uint8), inv_depth=np.ones((n, 48, 64), np.float32),
                    w2c=np.tile(np.eye(4), (n, 1, 1)), frame_ids=np.array([398, 399, 400]))
        with self.assertRaises(AssertionError):
            md.validation_sets(data, [(0, 1)], SIZE)
        data['frame_ids'] = np.array([400, 401, 402])
        v = md.validation_sets(data, [(0, 1), (0, 2), (1, 0)], SIZE, every=1)
        self.assertEqual([s['frame'] for s in v], [400, 401])
        self.assertEqual(v[0]['frame_ids'], [401, 402])

    @unittest.skipIf(not os.path.exists(os.path.join(td.DEFAULT_CACHE, '7scenes_train_0-399.npz')),
                     'no 7-Scenes training cache')
    def test_default_real_store_is_the_training_split(self):
        st = td.seven_scenes_store(3, 'train', td.DEFAULT_CACHE, dp=dp)
        self.assertLessEqual(int(np.max(st.frame_ids)), 399)
        self.assertEqual(st.forbidden, td.FORBIDDEN_FOR_TRAINING)


class TrainStepTest(unittest.TestCase):
    """20 Adam steps on one fixed batch reduce each stage's loss (the networks can fit their targets)."""

    def batch(self):
        g = torch.Generator().manual_seed(1)
        W, H = SIZE
        yy, xx = torch.meshgrid(torch.linspace(0, 1, H), torch.linspace(0, 1, W), indexing='ij')
        gt = (0.3 + 0.5 * xx + 0.2 * (yy > 0.5).float())[None, None].repeat(2, 1, 1, 1)
        # the narrow band can only reach 0.8-1.2 x dprev: gt / dprev = 0.9 + 0.2 y
        dprev = gt / (0.9 + 0.2 * yy)
        gt[:, :, :4, :4] = float('nan')
        return dict(image=torch.rand(2, 3, H, W, generator=g) - 0.5, cv_fb=torch.rand(2, LABELS, H, W, generator=g),
                    cv_nb=torch.rand(2, LABELS, H, W, generator=g), dprev=dprev, gt=gt)

    def overfit(self, stage, frozen_nb=None):
        torch.manual_seed(2)
        model = tm.STAGES[stage][1](0.25, LABELS, SIZE)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        b = self.batch()
        losses = []
        for _ in range(20):
            loss, parts = tm.depth_loss(tm.stage_forward(stage, model, b, frozen_nb), b['gt'])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(parts['loss'])
        self.assertTrue(all(math.isfinite(v) for v in losses))
        self.assertLess(losses[-1], 0.75 * losses[0], '%s: %s' % (stage, losses))
        return model

    def test_fb(self):
        self.overfit('fb')

    def test_nb(self):
        self.overfit('nb')

    def test_refine(self):
        nb = MappingNB(0.25, LABELS, SIZE).eval()
        before = [p.clone() for p in nb.parameters()]
        self.overfit('refine', nb)
        self.assertTrue(all(torch.equal(a, p) for a, p in zip(before, nb.parameters())), 'frozen NB changed')


class ExportTest(unittest.TestCase):
    def test_fp16_round_trip_and_convert(self):
        from train.train_tracking import export_fp16
        tmp = tempfile.mkdtemp(prefix='test_mapping_export_')
        try:
            prefix = {'mapping_fb': ('net_D_fb/',), 'mapping_nb': ('net_D_iter_D_refine/',),
                      'mapping_refine': ('net_D_iter_D_refine/net_D_single_refine/',)}
            for stage, (arch, cls) in tm.STAGES.items():
                torch.manual_seed(3)
                m = cls(0.25, LABELS, SIZE)
                path = os.path.join(tmp, arch + '.npz')
                export_fp16(m, path, dict(stage=stage))
                with np.load(path) as z:
                    self.assertTrue(all(z[k].dtype == np.float16 for k in z.files))
                    names = set(z.files)
                self.assertEqual(names, set(tf_variables(m)))
                for n in names:                 # the scopes `deeptam convert --arch` reads (weight_sources.cc)
                    self.assertTrue(n.startswith(prefix[arch]), n)
                    if arch == 'mapping_nb':
                        self.assertFalse(n.startswith(prefix['mapping_refine']), n)
                m2 = cls(0.25, LABELS, SIZE)
                load_npz(m2, path)
                for (k, a), b in zip(tf_variables(m).items(), tf_variables(m2).values()):
                    self.assertTrue(np.array_equal(a.astype(np.float16).astype(np.float32), b), k)
                    self.assertLess(np.abs(a - b).max(), 1e-3 * max(1.0, np.abs(a).max()), k)
                with torch.no_grad():
                    x = m.example_inputs(1, generator=torch.Generator().manual_seed(4))
                    y1, y2 = m(*x)['predict_depth'], m2(*x)['predict_depth']
                self.assertLess((y1 - y2).abs().max().item(), 0.05 * max(1e-3, y1.abs().max().item()))
                cli = os.environ.get('DEEPTAM_CLI')
                if cli:
                    # the converter reads float32 npz (the trainer's per-run <arch>.npz)
                    f32 = os.path.join(tmp, arch + '_f32.npz')
                    export_npz(m2, f32)
                    r = subprocess.run([cli, 'convert', f32, '--arch', arch, '--width', '0.25', '--labels',
                                        str(LABELS), '--resolution', '%dx%d' % SIZE, '--out',
                                        os.path.join(tmp, arch + '.dtq')], capture_output=True, text=True)
                    self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == '__main__':
    unittest.main()
