"""deeptam_py.geometry against the golden fixtures, PIL and the C++ op composition.

Usage: python_geometry_test.py <dir of deeptam_py> <fixtures dir>
Exact (bitwise, any NaN == any NaN) wherever the C++ tests are exact; tolerances are named.
"""
import glob
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, sys.argv[1])
FIXTURES = sys.argv[2]
del sys.argv[1:3]
import deeptam_py  # noqa: E402

g = deeptam_py.geometry


def assert_exact(tc, want, got, what):
    want = np.asarray(want, np.float32)
    got = np.asarray(got, np.float32)
    tc.assertEqual(want.shape, got.shape, what)
    both_nan = np.isnan(want) & np.isnan(got)
    same = (want.view(np.uint32) == got.view(np.uint32)) | both_nan
    bad = np.flatnonzero(~same)
    tc.assertEqual(bad.size, 0, "%s: %d mismatches, first %s want %r got %r" % (
        what, bad.size, bad[:1], want.ravel()[bad[:1]], got.ravel()[bad[:1]]))


def fixture(name):
    path = os.path.join(FIXTURES, name + ".npz")
    if not os.path.exists(path):
        raise unittest.SkipTest("fixture %s absent" % path)
    return np.load(path)


class Fixtures(unittest.TestCase):
    def test_transfer_keyframe_all_tkf2(self):
        files = sorted(glob.glob(os.path.join(FIXTURES, "tkf2_*.npz")))
        if not files:
            raise unittest.SkipTest("no fixtures")
        for f in files:
            d = np.load(f)
            for near in (True, False):
                sfx = "_near" if near else "_far"
                for b in range(d["image"].shape[0]):
                    img2, dep2 = g.transfer_keyframe(
                        d["image"][b], d["depth"][b], d["intrinsics"][b], d["rotation"][b],
                        d["translation"][b], pass_near=near,
                        inverse_depth=bool(d["attr_inverse_depth"]),
                        depth_visible_threshold=float(d["attr_depth_visible_threshold"]))
                    assert_exact(self, d["image2" + sfx][b], img2, f + sfx)
                    assert_exact(self, d["depth2" + sfx][b], dep2, f + sfx)

    def test_depth_to_flow_all_dtf(self):
        files = sorted(glob.glob(os.path.join(FIXTURES, "dtf_*.npz")))
        for f in files:
            d = np.load(f)
            depth = d["depth"].reshape(-1, d["depth"].shape[-2], d["depth"].shape[-1])
            for m in range(depth.shape[0]):
                flow = g.depth_to_flow(depth[m], d["intrinsics"][m], d["rotation"][m],
                                       d["translation"][m],
                                       inverse_depth=bool(d["attr_inverse_depth"]),
                                       normalize_flow=bool(d["attr_normalize_flow"]))
                assert_exact(self, d["flow"][m], flow, "%s map %d" % (f, m))

    def test_rotations_and_replace_nonfinite(self):
        d = fixture("rot_angle_axis_to_rotation_matrix")
        for i in range(d["aa"].shape[0]):
            assert_exact(self, d["R"][i], g.angle_axis_to_rotation_matrix(d["aa"][i]), "row %d" % i)
        d = fixture("rot_rotation_matrix_to_angle_axis")
        for i in range(d["aa"].shape[0]):
            assert_exact(self, d["aa"][i], g.rotation_matrix_to_angle_axis(d["R"][i]), "row %d" % i)
        d = fixture("replace_nonfinite")
        assert_exact(self, d["y"], g.replace_nonfinite(d["x"], float(d["attr_value"])), "y")
        assert_exact(self, d["y_b"], g.replace_nonfinite(d["x"], float(d["attr_value_b"])), "y_b")


class Composition(unittest.TestCase):
    def setUp(self):
        rng = np.random.default_rng(3)
        self.key = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
        self.cur = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
        self.inv = (0.3 + 0.5 * rng.random((240, 320))).astype(np.float32)
        self.inv[rng.random((240, 320)) < 0.05] = np.nan
        self.k = np.array(g.CANONICAL_INTRINSICS, np.float32)
        self.r = np.array([0.01, -0.02, 0.004], np.float32)
        self.t = np.array([0.03, -0.01, 0.05], np.float32)

    def test_tracking_input_equals_op_composition(self):
        to_f = lambda u8: (u8.astype(np.float32) / np.float32(255) - np.float32(0.5)).transpose(2, 0, 1).copy()
        for level in (1, 2, 3):
            fi, di = g.build_tracking_input(self.key, self.inv, self.cur, self.k, self.r, self.t, level)
            steps = 3 - level
            h, w = 240 >> steps, 320 >> steps
            self.assertEqual(fi.shape, (1, h, w, 14))
            self.assertEqual(di.shape, (1, h, w, 2))
            ki = g.decimate(to_f(self.key), steps)
            ci = g.decimate(to_f(self.cur), steps)
            kd = g.decimate(self.inv, steps)
            self.assertTrue(np.array_equal(kd, self.inv[::1 << steps, ::1 << steps], equal_nan=True))
            near = g.transfer_keyframe(ki, kd, self.k, self.r, self.t, pass_near=True)
            far = g.transfer_keyframe(ki, kd, self.k, self.r, self.t, pass_near=False)
            near2 = g.transfer_keyframe(ki, (kd * np.float32(1.2)).astype(np.float32), self.k, self.r, self.t)
            want = np.concatenate([near[0], far[0], near2[0], near[1], far[1], ci], axis=0)
            want = g.replace_nonfinite(want, 0.0).transpose(1, 2, 0)[None]
            assert_exact(self, want, fi, "flow_input level %d" % level)
            assert_exact(self, fi[..., 9:11], di, "depth_input level %d" % level)
            # float CHW images give the same tensors
            fi2, _ = g.build_tracking_input(to_f(self.key), self.inv, to_f(self.cur), self.k, self.r, self.t, level)
            assert_exact(self, fi, fi2, "float input level %d" % level)

    def test_warp_matches_numpy_resampler(self):
        rng = np.random.default_rng(4)
        img = rng.random((3, 30, 40)).astype(np.float32)
        flow = (rng.random((2, 30, 40)) * 6 - 3).astype(np.float32)
        out = g.warp(img, flow)
        ys, xs = np.mgrid[0:30, 0:40].astype(np.float32)
        sx, sy = xs + flow[0], ys + flow[1]
        inside = (sx > -1) & (sy > -1) & (sx < 40) & (sy < 30)
        fx, fy = np.floor(sx).astype(int), np.floor(sy).astype(int)
        ax, ay = (fx + 1) - sx, (fy + 1) - sy

        def P(i, j):
            ok = (i >= 0) & (i < 40) & (j >= 0) & (j < 30)
            return np.where(ok, img[:, np.clip(j, 0, 29), np.clip(i, 0, 39)], 0)
        want = ax * ay * P(fx, fy) + (1 - ax) * (1 - ay) * P(fx + 1, fy + 1) + \
            ax * (1 - ay) * P(fx, fy + 1) + (1 - ax) * ay * P(fx + 1, fy)
        want = np.where(inside, want, 0)
        self.assertLess(np.abs(want - out).max(), 1e-6)

    def test_compose_increment_is_left_multiplication(self):
        def rot(aa):
            th = np.linalg.norm(aa)
            u = aa / th
            K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
            return np.cos(th) * np.eye(3) + (1 - np.cos(th)) * np.outer(u, u) + np.sin(th) * K
        rp, tp = np.array([0.02, -0.01, 0.03]), np.array([0.1, -0.05, 0.02])
        dr, dt = np.array([-0.004, 0.006, 0.002]), np.array([0.003, 0.001, -0.002])
        r, t = g.compose_increment(rp, tp, dr, dt)
        R = rot(dr) @ rot(rp)
        self.assertLess(np.abs(g.angle_axis_to_rotation_matrix(r) - R).max(), 1e-6)
        self.assertLess(np.abs(t - (dt + rot(dr) @ tp)).max(), 1e-6)


class CanonicalResample(unittest.TestCase):
    CAMERAS = {"freiburg1": (517.3, 516.5, 318.6, 255.3), "tum_525": (525.0, 525.0, 319.5, 239.5),
               "7scenes": (585.0, 585.0, 320.0, 240.0),
               "sun3d": (570.342205, 570.342205, 320.0, 240.0)}

    def test_rgb_equals_pil_resize_and_crop(self):
        try:
            from PIL import Image
        except ImportError:
            raise unittest.SkipTest("PIL absent")
        rng = np.random.default_rng(7)
        base = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
        # smooth content too, where Lanczos ringing is small and rounding matters
        ys, xs = np.mgrid[0:480, 0:640]
        smooth = np.stack([(127 + 120 * np.sin(xs / 17.0 + c) * np.cos(ys / 23.0)) for c in range(3)], -1).astype(np.uint8)
        for img in (base, smooth):
            for name, (fx, fy, cx, cy) in self.CAMERAS.items():
                plan = g.canonical_resample_plan(fx, fy, cx, cy, 640, 480)
                rw, rh, x0, y0 = plan["resized_width"], plan["resized_height"], plan["x0"], plan["y0"]
                pil = np.asarray(Image.fromarray(img).resize(
                    (rw, rh), Image.BILINEAR if plan["sx"] > 1 else Image.LANCZOS))
                want = np.full((240, 320, 3), 127, np.uint8)
                sx0, sy0 = max(0, x0), max(0, y0)
                sx1, sy1 = min(rw, x0 + 320), min(rh, y0 + 240)
                want[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0] = pil[sy0:sy1, sx0:sx1]
                got, _ = g.canonical_resample(img, None, fx, fy, cx, cy)
                diff = np.flatnonzero(want != got)
                self.assertEqual(diff.size, 0, "%s: %d bytes differ from PIL" % (name, diff.size))

    def test_depth_nearest_matches_skimage_order0_formula(self):
        rng = np.random.default_rng(8)
        depth = (0.5 + 3 * rng.random((480, 640))).astype(np.float32)
        depth[rng.random((480, 640)) < 0.1] = 0
        img = np.zeros((480, 640, 3), np.uint8)
        for name, (fx, fy, cx, cy) in self.CAMERAS.items():
            plan = g.canonical_resample_plan(fx, fy, cx, cy, 640, 480)
            rw, rh, x0, y0 = plan["resized_width"], plan["resized_height"], plan["x0"], plan["y0"]

            def src(i, n, m):
                r = (i + 0.5) * (n / m) - 0.5
                return np.where(r > 0, np.trunc(r + 0.5), np.trunc(r - 0.5)).astype(int)
            cols, rows = np.arange(320) + x0, np.arange(240) + y0
            sc, sr = src(cols, 640, rw), src(rows, 480, rh)
            okc, okr = (cols >= 0) & (cols < rw), (rows >= 0) & (rows < rh)
            want = depth[np.clip(sr, 0, 479)][:, np.clip(sc, 0, 639)]
            want = np.where(okr[:, None] & okc[None, :], want, 0)
            want = np.where(want > 0, want, np.nan).astype(np.float32)
            _, got = g.canonical_resample(img, depth, fx, fy, cx, cy)
            assert_exact(self, want, got, name)


if __name__ == "__main__":
    unittest.main(verbosity=2)
