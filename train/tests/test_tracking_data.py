"""Tests of the tracking training data pipeline (train/tracking_data.py) and of the training losses.

  /usr/bin/python3 -m unittest -v train.tests.test_tracking_data   (in the repository root)

Needs the deeptam_py module (docs/training.md has the build command); skipped without it. The 7-Scenes
tests are skipped when shared/data is missing.
"""

import os
import unittest

import numpy as np

from train import tracking_data as td

try:
    dp = td.import_deeptam_py()
except ImportError:
    dp = None

HAVE_7SCENES = os.path.isdir(os.path.join(td.SEVEN_SCENES_DIR, 'frames'))


def random_pose(rng, rs=0.3, ts=0.3):
    return td.rot(rng.normal(0, rs, 3)), rng.normal(0, ts, 3)


@unittest.skipIf(dp is None, 'deeptam_py not built')
class TargetIncrementTest(unittest.TestCase):
    def test_composes_back_to_truth(self):
        rng = np.random.default_rng(0)
        for _ in range(200):
            R_true, t_true = random_pose(rng)
            r_g, t_g, _ = td.sample_guess(rng, R_true, t_true, td.GUESS_NOISE[1])
            r_g, t_g = r_g.astype(np.float32), t_g.astype(np.float32)
            dr, dt = td.target_increment(r_g.astype(np.float64), t_g.astype(np.float64), R_true, t_true)
            # the shipped composition (float32, C++)
            r, t = dp.geometry.compose_increment(r_g, t_g, dr.astype(np.float32), dt.astype(np.float32))
            R = np.asarray(dp.geometry.angle_axis_to_rotation_matrix(np.asarray(r, np.float32)), np.float64)
            self.assertLess(np.abs(R.reshape(3, 3) - R_true).max(), 2e-6)
            self.assertLess(np.abs(np.asarray(t, np.float64) - t_true).max(), 2e-6)
            # and the float64 twin
            r64, t64 = td.compose(r_g, t_g, dr, dt)
            self.assertLess(np.abs(td.rot(r64) - R_true).max(), 1e-9)
            self.assertLess(np.abs(t64 - t_true).max(), 1e-9)

    def test_guess_noise_is_around_truth(self):
        rng = np.random.default_rng(1)
        R_true, t_true = random_pose(rng)
        errs = []
        for _ in range(2000):
            r_g, t_g, s = td.sample_guess(rng, R_true, t_true, td.GUESS_NOISE[1])
            dr, dt = td.target_increment(r_g, t_g, R_true, t_true)
            errs.append(np.concatenate([dr, dt]))
        errs = np.asarray(errs)
        self.assertLess(np.abs(errs.mean(0)).max(), 0.01)        # centred on the truth
        self.assertGreater(errs[:, 3:].std(), 0.02)


@unittest.skipIf(dp is None, 'deeptam_py not built')
class PipelineInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        src = dp.Source(scenes=1, frames=6, seed=3, fps=10.0)
        rgb = np.zeros((1, 6, 240, 320, 3), np.uint8)
        inv = np.zeros((1, 6, 240, 320), np.float32)
        w2c = np.zeros((1, 6, 4, 4))
        for i in range(6):
            rb = np.zeros((240, 320, 3), np.uint8)
            db = np.zeros((240, 320), np.float32)
            c2w = np.asarray(src.render_into(0, i, rb, db)).reshape(4, 4)
            rgb[0, i] = rb
            with np.errstate(divide='ignore'):
                inv[0, i] = np.where(db > 0, 1.0 / db, np.nan)
            w2c[0, i] = np.linalg.inv(c2w)
        cls.rgb, cls.inv, cls.w2c = rgb, inv, w2c
        cls.k = td.canonical_intrinsics(dp)

    def store(self, level):
        return td.FrameStore('test', level, self.rgb, self.inv, self.w2c, [[(0, 3)]])

    def test_inputs_equal_build_tracking_input(self):
        for level in (1, 2, 3):
            st = self.store(level)
            s = td.make_sample(dp, st, 0, 0, 3, np.random.default_rng(7), td.GUESS_NOISE[level], self.k)
            g = s['guess']
            fi, di = dp.geometry.build_tracking_input(self.rgb[0, 0], self.inv[0, 0], self.rgb[0, 3], self.k,
                                                      g[:3], g[3:], level)
            fi, di = np.asarray(fi)[0], np.asarray(di)[0]
            h, w = 240 >> td.LEVEL_STEPS[level], 320 >> td.LEVEL_STEPS[level]
            self.assertEqual(s['flow_input'].shape, (h, w, 14))
            self.assertTrue(np.array_equal(s['flow_input'], fi), 'level %d flow_input' % level)
            self.assertTrue(np.array_equal(s['depth_input'], di), 'level %d depth_input' % level)
            self.assertTrue(np.array_equal(s['depth_input'], s['flow_input'][:, :, 9:11]))

    def test_sample_target_composes_to_truth(self):
        st = self.store(1)
        s = td.make_sample(dp, st, 0, 0, 3, np.random.default_rng(8), td.GUESS_NOISE[1], self.k)
        g, d = s['guess'], s['target']
        r, t = dp.geometry.compose_increment(g[:3], g[3:], d[:3], d[3:])
        R_true, t_true = td.relative_pose(self.w2c[0, 0][:3, :3], self.w2c[0, 0][:3, 3],
                                          self.w2c[0, 3][:3, :3], self.w2c[0, 3][:3, 3])
        R = np.asarray(dp.geometry.angle_axis_to_rotation_matrix(np.asarray(r, np.float32))).reshape(3, 3)
        self.assertLess(np.abs(R - R_true).max(), 2e-6)
        self.assertLess(np.abs(np.asarray(t) - t_true).max(), 2e-6)

    def test_flow_target_maps_rendering_onto_current_image(self):
        """Sampling the current image along the near flow target reproduces the near rendering."""
        st = self.store(3)
        s = td.make_sample(dp, st, 0, 0, 3, np.random.default_rng(9), td.GUESS_NOISE[1], self.k)
        near = s['flow_input'][:, :, 0:3].transpose(2, 0, 1)
        cur = s['flow_input'][:, :, 11:14].transpose(2, 0, 1)
        flow_px = s['flow_near'] * np.array([320.0, 240.0], np.float32)[:, None, None]
        ok = np.isfinite(flow_px).all(0) & (s['depth_input'][:, :, 0] > 0)
        warped = np.asarray(dp.geometry.warp(np.ascontiguousarray(cur), np.nan_to_num(flow_px).astype(np.float32)))
        with_flow = np.abs(warped - near)[:, ok].mean()
        without = np.abs(cur - near)[:, ok].mean()
        self.assertLess(with_flow, 0.5 * without)
        self.assertLess(with_flow, 0.06)


@unittest.skipIf(dp is None or not HAVE_7SCENES, 'deeptam_py or shared/data 7-Scenes missing')
class SplitTest(unittest.TestCase):
    def test_validation_frames_never_in_training(self):
        with self.assertRaises(AssertionError):
            td.check_training_frames([10, 450])
        with self.assertRaises(AssertionError):
            td.check_training_frames([599])
        with self.assertRaises(AssertionError):
            td.load_7scenes('train', dp=dp, frames=[398, 399, 400])
        with self.assertRaises(ValueError):
            td.load_7scenes('accept', dp=dp)
        with self.assertRaises(AssertionError):
            td.FrameStore('x', 1, np.zeros((1, 2, 8, 8, 3), np.uint8), np.zeros((1, 2, 8, 8), np.float32),
                          np.tile(np.eye(4), (1, 2, 1, 1)), [[(0, 1)]], frame_ids=np.array([[399, 400]]),
                          forbidden=td.FORBIDDEN_FOR_TRAINING)

    def test_training_store_holds_only_train_frames(self):
        ids = [0, 5, 10, 15, 20, 390, 395, 399]
        d = td.load_7scenes('train', dp=dp, frames=ids)
        self.assertEqual(list(d['frame_ids']), ids)
        st = td.seven_scenes_store(1, 'train', cache_dir=None, dp=dp, data=d, max_gap=2)
        self.assertTrue((st.frame_ids <= 399).all())
        self.assertGreater(len(st), 0)
        # the store refuses a forbidden frame even if it sneaked into the arrays
        st.frame_ids = st.frame_ids.copy()
        st.frame_ids[0, 1] = 450
        with self.assertRaises(AssertionError):
            st.check_pair(0, 1, 0)

    def test_training_cache_when_present(self):
        cache = os.path.join(td.DEFAULT_CACHE, '7scenes_train_0-399.npz')
        if not os.path.exists(cache):
            self.skipTest('no 7-Scenes training cache yet')
        with np.load(cache) as z:
            ids = z['frame_ids']
        self.assertEqual(int(ids.max()), 399)
        self.assertEqual(int(ids.min()), 0)


class LossTest(unittest.TestCase):
    def test_log_bessel_k2(self):
        import torch
        from train.train_tracking import log_bessel_k2
        z = torch.tensor([1e-3, 0.1, 1.0, 5.0, 50.0], dtype=torch.float64, requires_grad=True)
        self.assertTrue(torch.autograd.gradcheck(log_bessel_k2, (z,)))
        t = np.linspace(0, 30, 300001)
        for zz in (0.1, 1.0, 5.0):
            ref = np.log(np.trapz(np.exp(-zz * np.cosh(t)) * np.cosh(2 * t), t))
            self.assertAlmostEqual(log_bessel_k2(torch.tensor([zz], dtype=torch.float64)).item(), ref, places=6)

    def test_sgdr(self):
        from train.train_tracking import sgdr_factor
        total = 7000
        f = [sgdr_factor(s, total, cycles=3, warmup=100) for s in range(total)]
        self.assertAlmostEqual(f[99], 1.0)
        self.assertLess(f[999], 0.05)            # end of the first cycle (T0 = 1000)
        self.assertGreater(f[1000], 0.65)        # restart
        self.assertLess(f[-1], 0.05)


if __name__ == '__main__':
    unittest.main()


class MixTest(unittest.TestCase):
    """The generalization mix: every sensor with every motion; the default cache keeps its old settings."""

    def cfg(self, sensors=None, motions=None):
        return dict(scenes_per_variant=3, frames=5, seed=1, textures='', fps=10.0, sensors=sensors, motions=motions)

    def test_default_variants_unchanged(self):
        c = self.cfg()
        self.assertEqual(td._synthetic_settings(c, 0)['trajectory'], 'mixed')
        self.assertNotIn('depth_noise', td._synthetic_settings(c, 0))
        self.assertTrue(td._synthetic_settings(c, 1)['depth_noise'])

    def test_every_sensor_with_every_motion(self):
        sensors, motions = ['exact', 'tof'], ['fast', 'rotation', 'still']
        c = self.cfg(sensors, motions)
        seen = set()
        for v in range(len(sensors) * len(motions)):
            s = td._synthetic_settings(c, v)
            motion = [m for m in motions if all(s.get(k) == x for k, x in td.MOTIONS[m].items())]
            self.assertEqual(len(motion), 1, s)
            seen.add((s['sensor'], motion[0]))
            self.assertEqual(s['seed'], 1 + 1000 * v)
        self.assertEqual(seen, {(a, b) for a in sensors for b in motions})
        self.assertEqual(td._synthetic_settings(c, 0)['fps'], 30.0)

    def test_sensors_only_as_before(self):
        c = self.cfg(['structured-light', 'tof', 'active-stereo'])
        self.assertEqual([td._synthetic_settings(c, v)['sensor'] for v in range(3)],
                         ['structured-light', 'tof', 'active-stereo'])

    def test_never_renders_over_another_finished_cache(self):
        import json
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, 'synth_meta.json'), 'w') as f:
                json.dump(dict(config=dict(scenes=1, frames=2, seed=3, fps=10.0, max_gap=12), complete=True), f)
            with self.assertRaisesRegex(RuntimeError, 'another configuration'):
                td.build_synthetic_cache(d, scenes=2, frames=2, motions=['still'])
            self.assertFalse(os.path.exists(os.path.join(d, 'synth_rgb.u8')))

    def test_unknown_motion_named(self):
        with self.assertRaisesRegex(AssertionError, 'unknown motion profiles'):
            td.build_synthetic_cache('/nonexistent/never-written', motions=['sideways'])


@unittest.skipIf(dp is None, 'deeptam_py not built')
class ExactDepthTest(unittest.TestCase):
    """Mapping targets: a cache rendered with depth sensor models gives the exact depth of the same frames."""

    def test_sensor_cache_gives_exact_depth(self):
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            td.build_synthetic_cache(d, scenes=2, frames=3, seed=9, workers=1, sensors=['exact', 'tof'],
                                     log=lambda *_: None)
            store = td.synthetic_store(3, d)
            exact_scene, tof_scene = 0, 1          # one scene per variant: exact, then tof
            # the exact sensor: the same depth where the cached frame has any (it may carry blob dropouts)
            e0, c0 = store.exact_depth(exact_scene, 2), np.asarray(store.inv[exact_scene, 2])
            self.assertTrue(np.array_equal(e0[np.isfinite(c0)], c0[np.isfinite(c0)]))
            self.assertTrue(np.isfinite(e0).all())
            e1, c1 = store.exact_depth(tof_scene, 1), np.asarray(store.inv[tof_scene, 1])
            both = np.isfinite(e1) & np.isfinite(c1)
            self.assertGreater(np.isfinite(e1).mean(), np.isfinite(c1).mean())   # no sensor holes
            self.assertFalse(np.array_equal(e1[both], c1[both]))                  # no bias, noise
            self.assertLess(np.median(np.abs(c1[both] / e1[both] - 1)), 0.05)     # the same surfaces
            # the same scene and camera path: the colour of the exact render is the cached colour
            _, rgb = td.synthetic_exact_depth(d, tof_scene, [1])
            self.assertTrue(np.array_equal(rgb, store.rgb[tof_scene, 1]))

    def test_stored_depth_when_it_is_exact(self):
        store = td.FrameStore('synthetic', 3, np.zeros((1, 2, 4, 4, 3), np.uint8),
                              np.full((1, 2, 4, 4), 0.5, np.float32), np.tile(np.eye(4), (1, 2, 1, 1)), [[]])
        self.assertTrue(np.array_equal(store.exact_depth(0, 1), np.full((4, 4), 0.5, np.float32)))
