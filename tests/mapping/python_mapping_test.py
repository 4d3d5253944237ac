"""deeptam_py.mapping: the cost volumes that training uses, against numpy and each other.

Usage: python_mapping_test.py <dir of deeptam_py>
Layouts: images u8 HxWx3 or float32 3xHxW in [-0.5, 0.5]; volumes float32 N x h x w ("nchw",
default) or h x w x N ("nhwc"); the int8 path returns [1, h, w, cost_channel + N].
"""
import sys
import unittest

import numpy as np

sys.path.insert(0, sys.argv[1])
del sys.argv[1:2]
import deeptam_py  # noqa: E402

mp = deeptam_py.mapping
K = np.array(deeptam_py.geometry.CANONICAL_INTRINSICS, np.float32)


def random_image(rng, w, h):
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.full((h, w, 3), 128.0)
    for c in range(3):
        for _ in range(4):
            f, g, a = rng.uniform(0.2, 0.9), rng.uniform(0.2, 0.9), rng.uniform(0, 6.28)
            img[:, :, c] += 25 * np.sin(f * x + g * y + a)
    img += rng.normal(0, 12, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def rodrigues(aa):
    th = np.linalg.norm(aa)
    if th < 1e-12:
        return np.eye(3)
    u = aa / th
    ux = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.cos(th) * np.eye(3) + (1 - np.cos(th)) * np.outer(u, u) + np.sin(th) * ux


def sample(img, sx, sy):
    """tf.contrib.resampler with zero padding, img C x H x W, float64."""
    c, h, w = img.shape
    ok = (sx > -1) & (sy > -1) & (sx < w) & (sy < h)
    sx = np.where(ok, sx, 0)
    sy = np.where(ok, sy, 0)
    fx, fy = np.floor(sx), np.floor(sy)
    ax, ay = fx + 1 - sx, fy + 1 - sy

    def P(i, j):
        inside = (i >= 0) & (j >= 0) & (i <= w - 1) & (j <= h - 1)
        v = img[:, np.clip(j, 0, h - 1).astype(int), np.clip(i, 0, w - 1).astype(int)]
        return np.where(inside, v, 0)

    out = ax * ay * P(fx, fy) + (1 - ax) * (1 - ay) * P(fx + 1, fy + 1) + \
        ax * (1 - ay) * P(fx, fy + 1) + (1 - ax) * ay * P(fx + 1, fy)
    return np.where(ok, out, 0)


def naive_frame(key_u8, frame_u8, R, t, labels, narrow=False, base=None):
    """docs/design.md 7.1 in float64 numpy."""
    h, w, _ = key_u8.shape
    key = key_u8.transpose(2, 0, 1) / 255.0 - 0.5
    frame = frame_u8.transpose(2, 0, 1) / 255.0 - 0.5
    fx, fy, cx, cy = K[0] * w, K[1] * h, K[2] * w, K[3] * h
    lam = np.linspace(0.8, 1.2, labels) if narrow else np.linspace(0.01, 2.5, labels)
    B = base.astype(np.float64) if narrow else np.ones((h, w))
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    m0 = ((x >= 2) & (x <= w - 3) & (y >= 2) & (y <= h - 3)).astype(np.float64)
    stacked = np.concatenate([frame, m0[None]], 0)
    wc = np.array([5, 16, 11]) / 32.0
    rho = np.zeros((labels, h, w))
    mask = m0.copy()
    for l in range(labels):
        d = 1.0 / (B * lam[l])
        X = np.stack([d * (x + 0.5 - cx) / fx, d * (y + 0.5 - cy) / fy, d])
        Y = np.einsum("ij,jhw->ihw", R, X) + t[:, None, None]
        sx = fx * Y[0] / Y[2] + cx - 0.5
        sy = fy * Y[1] / Y[2] + cy - 0.5
        warped = sample(stacked, sx, sy)
        mask *= warped[3] != 0
        A = np.einsum("c,chw->hw", wc, np.abs(key - warped[:3]))
        Ap = np.pad(A, 1)
        rho[l] = sum(Ap[dy:dy + h, dx:dx + w] for dy in range(3) for dx in range(3)) / 9
    best = rho.min(0)
    conf = mask * (1 - (np.exp(-10 * (rho - best) ** 2).sum(0) - 1) / (labels - 1))
    return rho, conf


class Mapping(unittest.TestCase):
    def setUp(self):
        self.rng = np.random.default_rng(5)

    def test_frame_matches_numpy(self):
        w, h = 44, 32
        for labels, narrow in [(32, False), (16, True), (8, False)]:
            key, frame = random_image(self.rng, w, h), random_image(self.rng, w, h)
            aa = self.rng.uniform(-0.03, 0.03, 3)
            t = self.rng.uniform(-0.08, 0.08, 3)
            base = self.rng.uniform(0.3, 2.0, (h, w)).astype(np.float32)
            R = np.asarray(deeptam_py.geometry.angle_axis_to_rotation_matrix(aa.astype(np.float32)),
                           np.float64)
            rho, conf, Z = mp.cost_volume_frame(key, frame, aa.astype(np.float32), t, K,
                                                labels=labels,
                                                band="narrow" if narrow else "fixed",
                                                base=base if narrow else None)
            want_rho, want_conf = naive_frame(key, frame, R, t.astype(np.float32).astype(np.float64),
                                              labels, narrow, base)
            self.assertEqual(rho.shape, (labels, h, w))
            self.assertLess(np.abs(rho - want_rho).max(), 2e-5)
            self.assertLess(np.mean(np.abs(conf - want_conf) > 1e-4), 1e-3)
            lam = mp.label_scales(labels, "narrow" if narrow else "fixed")
            np.testing.assert_array_equal(Z, (base[None] * lam[:, None, None]) if narrow else
                                          np.broadcast_to(lam[:, None, None], Z.shape))
            # The same call with float 3xHxW images gives identical results.
            rho2, conf2, _ = mp.cost_volume_frame(
                (key.transpose(2, 0, 1) / np.float32(255) - np.float32(0.5)).astype(np.float32),
                (frame.transpose(2, 0, 1) / np.float32(255) - np.float32(0.5)).astype(np.float32),
                aa.astype(np.float32), t, K, labels=labels, band="narrow" if narrow else "fixed",
                base=base if narrow else None)
            np.testing.assert_array_equal(rho, rho2)
            np.testing.assert_array_equal(conf, conf2)

    def test_aggregation_layouts_and_half_resolution(self):
        w, h = 48, 36
        key = random_image(self.rng, w, h)
        frames = [random_image(self.rng, w, h) for _ in range(3)]
        rots = [self.rng.uniform(-0.02, 0.02, 3).astype(np.float32) for _ in frames]
        trans = [self.rng.uniform(-0.05, 0.05, 3).astype(np.float32) for _ in frames]
        C, Z = mp.cost_volume(key, frames, rots, trans, K, labels=16)
        num = np.zeros((16, h, w), np.float32)
        den = np.zeros((h, w), np.float32)
        for f, r, t in zip(frames, rots, trans):
            rho, conf, _ = mp.cost_volume_frame(key, f, r, t, K, labels=16)
            num += conf * rho
            den += conf
        with np.errstate(invalid="ignore", divide="ignore"):
            want = num / den
        want[~np.isfinite(want)] = 0
        np.testing.assert_array_equal(C, want)
        Cn, Zn = mp.cost_volume(key, frames, rots, trans, K, labels=16, layout="nhwc")
        np.testing.assert_array_equal(Cn, C.transpose(1, 2, 0))
        # Half resolution = full resolution on the 2x2 box-downsampled images.
        Ch, _ = mp.cost_volume(key, frames, rots, trans, K, labels=8, resolution="half")
        Cd, _ = mp.cost_volume(mp.downsample2(key), [mp.downsample2(f) for f in frames], rots,
                               trans, K, labels=8)
        self.assertEqual(Ch.shape, (8, h // 2, w // 2))
        np.testing.assert_array_equal(Ch, Cd)
        down = mp.downsample2(key).astype(np.int32)
        k4 = key.astype(np.int32)
        s = k4[0::2, 0::2] + k4[1::2, 0::2] + k4[0::2, 1::2] + k4[1::2, 1::2]
        np.testing.assert_array_equal(down, (s + 2) // 4)

    def test_s8_matches_quantized_float(self):
        w, h = 64, 48
        key = random_image(self.rng, w, h)
        frames = [random_image(self.rng, w, h) for _ in range(4)]
        rots = [self.rng.uniform(-0.02, 0.02, 3).astype(np.float32) for _ in frames]
        trans = [self.rng.uniform(-0.05, 0.05, 3).astype(np.float32) for _ in frames]
        for labels, band, res in [(32, "fixed", "full"), (8, "narrow", "half")]:
            hh, ww = (h // 2, w // 2) if res == "half" else (h, w)
            base = self.rng.uniform(0.5, 1.5, (hh, ww)).astype(np.float32)
            scales = np.concatenate([np.full(3, 1 / 255.0),
                                     self.rng.uniform(0.1, 0.4, labels) / 255]).astype(np.float32)
            zps = np.concatenate([np.zeros(3), self.rng.integers(-128, -110, labels)]).astype(np.int32)
            kw = dict(labels=labels, band=band, resolution=res,
                      base=base if band == "narrow" else None)
            q = mp.cost_volume_s8(key, frames, rots, trans, scales, zps, K, **kw)
            C, _ = mp.cost_volume(key, frames, rots, trans, K, layout="nhwc", **kw)
            self.assertEqual(q.shape, (1, hh, ww, 3 + labels))
            want = np.clip(zps[3:] + np.round(C / scales[3:]), -128, 127)
            # Σ conf of the float path: its weights are rounding noise below 1e-4.
            kd = mp.downsample2(key) if res == "half" else key
            den = np.zeros((hh, ww), np.float32)
            for f, r, t in zip(frames, rots, trans):
                fd = mp.downsample2(f) if res == "half" else f
                den += mp.cost_volume_frame(kd, fd, r, t, K, labels=labels, band=band,
                                            base=base if band == "narrow" else None)[1]
            d = np.abs(q[0, :, :, 3:].astype(np.int32) - want.astype(np.int32))
            self.assertLessEqual(d[den >= 1e-4].max(), 1)
            unit = kd.astype(np.float32) / np.float32(255) - np.float32(0.5)
            rgb = np.clip(np.round(unit / scales[:3]), -128, 127)  # quantize_s8: x / s, ties even
            np.testing.assert_array_equal(q[0, :, :, :3], rgb)
            np.testing.assert_array_equal(
                q, mp.cost_volume_s8(key, frames, rots, trans, scales, zps, K, **kw))

    def test_frame_pose_and_errors(self):
        Rk, tk = rodrigues(np.array([0.1, -0.2, 0.05])), np.array([0.3, -0.1, 0.2])
        Rf, tf = rodrigues(np.array([0.12, -0.18, 0.02])), np.array([0.25, -0.05, 0.1])
        R, t = mp.frame_pose(Rk, tk, Rf, tf)
        np.testing.assert_allclose(R, Rf @ Rk.T, atol=1e-6)
        np.testing.assert_allclose(t, tf - Rf @ Rk.T @ tk, atol=1e-6)
        img = np.zeros((24, 32, 3), np.uint8)
        with self.assertRaises(ValueError):
            mp.cost_volume(img, [img], [np.zeros(3)], [np.zeros(3)], K, labels=1)
        with self.assertRaises(ValueError):
            mp.cost_volume(img, [img], [np.zeros(3)], [np.zeros(3)], K, band="narrow")
        fast, ref = mp.scratch_bytes(32, "fixed", "full", 10)
        self.assertGreater(fast, 0)
        self.assertGreater(ref, fast)


if __name__ == "__main__":
    unittest.main()
