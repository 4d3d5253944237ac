"""Training data for the DeepTAM tracking levels (docs/design.md 5, 6, 9.1).

A sample is what one tracking level of the shipped C++ tracker sees, plus its targets:

  flow_input  [h, w, 14]  float32  deeptam_py.geometry.build_tracking_input, NHWC as the C++ builds it
                                   (non-finite -> 0); the trainer views it as NCHW channels_last (no copy)
  depth_input [h, w, 2]   float32  its channels 9-10 (dep_near, dep_far)
  target      [6]         float32  delta_xi_gt = (r, t) with compose_increment(guess, delta_xi_gt) = truth
  flow_near   [2, h, w]   float32  ground-truth flow of the near rendering (normalised, NaN = no target)
  flow_far    [2, h, w]   float32  the same for the far rendering
  guess       [6]         float32  the virtual-keyframe pose (r, t), keyframe -> virtual camera

(h, w) = (60, 80), (120, 160), (240, 320) for levels 1, 2, 3.

Frames come from two stores, both in the canonical camera (320x240, intrinsics
CANONICAL_INTRINSICS = [0.89115971, 1.18821287, 0.5, 0.5]):
  * a pre-rendered cache of synthetic sequences (deeptam_py.Source, rendered in worker processes into
    memory-mapped files under train_runs/cache/), and
  * 7-Scenes redkitchen frames 0-399 (the training split), canonical-resampled with
    deeptam_py.geometry.canonical_resample exactly like the C++ dataset loader (65535 and 0 = invalid).
    Frames 400-599 are NEVER loadable for training: load_7scenes(split='train') asserts it, and so does
    every 7-Scenes pair when it is drawn (FrameStore.forbidden).

Pose conventions (docs/design.md 2.4): world-to-camera (R, t); the relative pose keyframe -> current is
T_KC = T_C o T_K^-1. The guess T_V (keyframe -> virtual camera) is sampled around the truth:
T_V = Exp(eps) o T_KC with eps = (eps_r, eps_t) ~ N(0, (s*sigma_r)^2 I, (s*sigma_t)^2 I) per axis and a per-sample
scale s log-uniform in [scale_min, scale_max] (mixture of small and large errors). The increment the level must
predict follows from 4.6 (T_next = dT o T_prev):  dT = T_KC o T_V^-1, i.e.
    dR = R_KC R_V^T,   dt = t_KC - dR t_V,   target = (AngleAxis(dR), dt).
tests/test_tracking_data.py checks compose_increment(guess, target) == truth with deeptam_py.geometry.

Flow targets (ambiguous in the paper, 9.1 / 12): the near head is trained on the optical flow of the near-rendered
virtual keyframe to the current image, the far head on that of the far rendering: depth_to_flow(dep_near or
dep_far, K, dR, dt) with the true residual motion dT (virtual camera -> current camera), where the rendering
has a depth (holes -> NaN -> no loss). The flow is NORMALISED by the image size (u/W, v/H): the graph
scales the raw regressor by 0.01, so pixel flow of ~5 px at 80x60 would need raw outputs of ~500, while
normalised flow (~0.05) needs raw outputs of ~5 -- the natural range, and the same at every level.
"""

import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_PY_BUILD = os.path.join(ROOT, 'build', 'train', 'python')
SHARED = os.path.join(os.path.dirname(ROOT), 'shared')
SEVEN_SCENES_DIR = os.path.join(SHARED, 'data', 'rgbd', '7scenes_redkitchen_0000-0599')
TEXTURES_DIR = os.path.join(SHARED, 'data', 'textures')
DEFAULT_CACHE = os.path.join(ROOT, 'train_runs', 'cache')

W_FULL, H_FULL = 320, 240
LEVEL_STEPS = {1: 2, 2: 1, 3: 0}          # decimation steps from 320x240 (2.5)

# 7-Scenes splits (docs/design.md §9): frame ranges inclusive, index the rgb.txt order
SPLITS = {'train': (0, 399), 'select': (400, 499)}
FORBIDDEN_FOR_TRAINING = (400, 599)       # selection + acceptance frames

# virtual-keyframe guess noise per level: per-axis sigma of the rotation (rad) and translation (m), multiplied
# by a per-sample scale drawn log-uniformly in [scale_min, scale_max]
GUESS_NOISE = {
    1: dict(sigma_r=0.05, sigma_t=0.06, scale_min=0.1, scale_max=2.0),
    2: dict(sigma_r=0.02, sigma_t=0.025, scale_min=0.1, scale_max=2.0),
    3: dict(sigma_r=0.01, sigma_t=0.012, scale_min=0.1, scale_max=2.0),
}

# pair selection (9.1: SUN3D baselines up to 40 cm, pairs with < 50 % overlap rejected)
MAX_BASELINE = 0.40
MAX_ANGLE_DEG = 30.0
MIN_OVERLAP = 0.5


def import_deeptam_py(path=None):
    """Import the project's Python module (build it with the command in docs/training.md)."""
    p = path or os.environ.get('DEEPTAM_PY_DIR') or DEFAULT_PY_BUILD
    if p not in sys.path:
        sys.path.insert(0, p)
    import deeptam_py  # noqa: E402
    return deeptam_py


# ---------------------------------------------------------------------------------------------------------
# SO(3) / SE(3) in float64 numpy (the targets); deeptam_py.geometry is the float32 reference (tests)
# ---------------------------------------------------------------------------------------------------------

def rot(r):
    r = np.asarray(r, np.float64)
    th = float(np.linalg.norm(r))
    if th <= 1e-12:
        return np.eye(3)
    u = r / th
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return math.cos(th) * np.eye(3) + (1 - math.cos(th)) * np.outer(u, u) + math.sin(th) * K


def log_rot(R):
    R = np.asarray(R, np.float64)
    c = (np.trace(R) - 1.0) / 2.0
    th = math.acos(min(1.0, max(-1.0, c)))
    if th < 1e-9:
        return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return th / (2.0 * math.sin(th)) * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def orthonormalize(R):
    U, _, Vt = np.linalg.svd(R)
    D = np.eye(3)
    if np.linalg.det(U @ Vt) < 0:
        D[2, 2] = -1
    return U @ D @ Vt


def relative_pose(Rk, tk, Rc, tc):
    """keyframe -> current (2.4): R_KC = R_C R_K^T, t_KC = t_C - R_KC t_K (world-to-camera inputs)."""
    R = Rc @ Rk.T
    return R, tc - R @ tk


def target_increment(r_guess, t_guess, R_true, t_true):
    """delta_xi with compose_increment((r_guess, t_guess), delta_xi) = (R_true, t_true) (4.6)."""
    Rg = rot(r_guess)
    dR = R_true @ Rg.T
    dt = t_true - dR @ np.asarray(t_guess, np.float64)
    return log_rot(dR), dt


def compose(r_prev, t_prev, dr, dt):
    """4.6 in float64: R = Rot(dr) Rot(r_prev), t = dt + Rot(dr) t_prev."""
    dR = rot(dr)
    R = dR @ rot(r_prev)
    return log_rot(R), np.asarray(dt, np.float64) + dR @ np.asarray(t_prev, np.float64)


def sample_guess(rng, R_true, t_true, noise):
    """T_V = Exp(eps) o T_true; returns (r_V, t_V) float64 and the scale used."""
    s = math.exp(rng.uniform(math.log(noise['scale_min']), math.log(noise['scale_max'])))
    eps_r = rng.normal(0.0, noise['sigma_r'] * s, 3)
    eps_t = rng.normal(0.0, noise['sigma_t'] * s, 3)
    Re = rot(eps_r)
    Rv = Re @ R_true
    tv = Re @ t_true + eps_t
    return log_rot(Rv), tv, s


def canonical_intrinsics(dp):
    return np.asarray(dp.geometry.CANONICAL_INTRINSICS, np.float32)


def overlap_fraction(inv_depth_k, Rkc, tkc, k, step=4):
    """Fraction of the keyframe's valid pixels (subsampled) that project into the current image in front of it."""
    H, W = inv_depth_k.shape
    ys, xs = np.mgrid[0:H:step, 0:W:step]
    zi = inv_depth_k[ys, xs]
    valid = np.isfinite(zi) & (zi > 0)
    if valid.sum() < 10:
        return 0.0
    z = 1.0 / zi[valid]
    fx, fy, cx, cy = k[0] * W, k[1] * H, k[2] * W, k[3] * H
    X = np.stack([z * (xs[valid] + 0.5 - cx) / fx, z * (ys[valid] + 0.5 - cy) / fy, z], 0)
    Y = Rkc @ X + tkc[:, None]
    front = Y[2] > 1e-3
    u = fx * Y[0] / np.where(front, Y[2], 1) + cx
    v = fy * Y[1] / np.where(front, Y[2], 1) + cy
    inside = front & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    return float(inside.mean())


def rotation_angle_deg(R):
    return math.degrees(math.acos(min(1.0, max(-1.0, (np.trace(R) - 1.0) / 2.0))))


def find_pairs(inv_depth, w2c, k, max_gap, max_baseline=MAX_BASELINE, max_angle=MAX_ANGLE_DEG,
               min_overlap=MIN_OVERLAP, frame_ids=None):
    """Pairs (i, j) (indices into the arrays), |i-j| <= max_gap, baseline <= max_baseline, rotation <= max_angle,
    overlap >= min_overlap in both directions. frame_ids (optional) are only used for the returned records."""
    n = len(w2c)
    pairs = []
    for i in range(n):
        Rk, tk = w2c[i][:3, :3], w2c[i][:3, 3]
        ck = -Rk.T @ tk
        for j in range(max(0, i - max_gap), min(n, i + max_gap + 1)):
            Rc, tc = w2c[j][:3, :3], w2c[j][:3, 3]
            if np.linalg.norm(-Rc.T @ tc - ck) > max_baseline:
                continue
            R, t = relative_pose(Rk, tk, Rc, tc)
            if rotation_angle_deg(R) > max_angle:
                continue
            if i != j:
                if overlap_fraction(inv_depth[i], R, t, k) < min_overlap:
                    continue
                Ri, ti = relative_pose(Rc, tc, Rk, tk)
                if overlap_fraction(inv_depth[j], Ri, ti, k) < min_overlap:
                    continue
            pairs.append((i, j))
    return pairs


# ---------------------------------------------------------------------------------------------------------
# 7-Scenes (canonical-resampled, inverse depth)
# ---------------------------------------------------------------------------------------------------------

def check_training_frames(frame_ids):
    lo, hi = FORBIDDEN_FOR_TRAINING
    bad = [f for f in frame_ids if lo <= int(f) <= hi]
    assert not bad, '7-Scenes frames %d-%d must never be used for training (got %s)' % (lo, hi, bad[:5])
    assert all(0 <= int(f) <= SPLITS['train'][1] for f in frame_ids), 'training frames must be 0-399'


def load_7scenes(split, dp=None, root=SEVEN_SCENES_DIR, cache_dir=None, frames=None):
    """Frames of a split ('train' 0-399 or 'select' 400-499), canonical 320x240.

    Returns dict(rgb u8 [F,240,320,3], inv_depth f32 [F,240,320] (NaN invalid), w2c f64 [F,4,4],
    frame_ids int [F]). 'accept' frames are not loadable here at all. Cached as .npz in cache_dir."""
    if split not in SPLITS:
        raise ValueError('split must be one of %s (acceptance frames are not for training code)' % list(SPLITS))
    lo, hi = SPLITS[split]
    ids = list(range(lo, hi + 1)) if frames is None else [int(f) for f in frames]
    assert all(lo <= f <= hi for f in ids), 'frames %s outside the %s split %d-%d' % (ids[:3], split, lo, hi)
    if split == 'train':
        check_training_frames(ids)
    cache = None
    if cache_dir is not None and frames is None:
        cache = os.path.join(cache_dir, '7scenes_%s_%d-%d.npz' % (split, lo, hi))
        if os.path.exists(cache):
            with np.load(cache) as z:
                d = {k: z[k] for k in z.files}
            if split == 'train':
                check_training_frames(d['frame_ids'])
            return d
    dp = dp or import_deeptam_py()
    fx = fy = 585.0
    cx, cy = 320.0, 240.0
    with open(os.path.join(root, 'intrinsics.txt')) as f:
        for line in f:
            if line.strip() and not line.startswith('#'):
                v = [float(x) for x in line.split()]
                fx, fy, cx, cy, factor = v[:5]
                break
    rgbs, invs, poses = [], [], []
    for fi in ids:
        base = os.path.join(root, 'frames', 'frame-%06d' % fi)
        rgb = np.asarray(dp.read_png_rgb8(base + '.color.jpg'))
        d16 = np.asarray(dp.read_png_gray16(base + '.depth.png')).astype(np.float64)
        d16[d16 == 65535] = 0
        depth = (d16 / factor).astype(np.float32)
        r2, dm = dp.geometry.canonical_resample(rgb, depth, fx, fy, cx, cy)
        dm = np.asarray(dm, np.float32)
        with np.errstate(divide='ignore', invalid='ignore'):
            inv = np.where(np.isfinite(dm) & (dm > 0), 1.0 / dm, np.nan).astype(np.float32)
        c2w = np.loadtxt(base + '.pose.txt').reshape(4, 4)
        c2w[:3, :3] = orthonormalize(c2w[:3, :3])
        w2c = np.eye(4)
        w2c[:3, :3] = c2w[:3, :3].T
        w2c[:3, 3] = -c2w[:3, :3].T @ c2w[:3, 3]
        rgbs.append(np.asarray(r2, np.uint8))
        invs.append(inv)
        poses.append(w2c)
    d = dict(rgb=np.stack(rgbs), inv_depth=np.stack(invs), w2c=np.stack(poses), frame_ids=np.asarray(ids))
    if cache is not None:
        os.makedirs(cache_dir, exist_ok=True)
        tmp = cache + '.tmp.npz'
        np.savez(tmp, **d)
        os.replace(tmp, cache)
    return d


# ---------------------------------------------------------------------------------------------------------
# Synthetic cache: rendered once by worker processes into memory-mapped files
# ---------------------------------------------------------------------------------------------------------

def textures_without_gpl(cache_dir, src=TEXTURES_DIR):
    """A folder of symlinks to the non-GPL photos of shared/data/textures (so the weights are not trained on
    GPL images; INDEX.tsv licence column)."""
    out = os.path.join(cache_dir, 'textures_nongpl')
    idx = os.path.join(src, 'INDEX.tsv')
    if not os.path.exists(idx):
        return ''
    os.makedirs(out, exist_ok=True)
    with open(idx) as f:
        header = f.readline().rstrip('\n').split('\t')
        fi, li = header.index('file'), header.index('license')
        for line in f:
            cols = line.rstrip('\n').split('\t')
            if len(cols) <= max(fi, li) or 'GPL' in cols[li]:
                continue
            dst = os.path.join(out, cols[fi])
            if not os.path.lexists(dst):
                os.symlink(os.path.join(src, cols[fi]), dst)
    return out


# Motion profiles of the generalization mix (the suite's kinds, scripts/generalization_suite.py; training
# caches use seeds below 100,000, the suite seeds from 7,000,000). 'mixed' at 10 frames/s is the mix of the
# earlier runs; the others run at 30 frames/s like the cameras: handheld, fast (10 cm and 5 degrees per
# frame, with motion blur), rotation in place at 60 degrees/s (no translation to find) and standing still
# (zero motion: the networks learn to output none).
MOTIONS = {
    'mixed': dict(trajectory='mixed', fps=10.0),
    'handheld': dict(trajectory='handheld', fps=30.0, max_speed=1.0, max_angular=60.0),
    'fast': dict(trajectory='handheld', fps=30.0, max_speed=3.0, max_angular=150.0, exact_limits=True,
                 motion_blur=0.5),
    'rotation': dict(trajectory='rotation', fps=30.0, max_angular=60.0, exact_limits=True),
    'still': dict(trajectory='still', fps=30.0),
}


def name_list(arg):
    """The names of a comma-separated command-line list ('' and empty items: none), or None."""
    return [x for x in arg.split(',') if x] or None


def _variants(cfg):
    """(sensor, motion) of each variant, None for the default: every sensor with every motion."""
    return [(se, mo) for mo in cfg.get('motions') or [None] for se in cfg.get('sensors') or [None]]


def _synthetic_settings(cfg, variant):
    s = dict(scenes=cfg['scenes_per_variant'], frames=cfg['frames'], seed=cfg['seed'] + 1000 * variant,
             textures=cfg['textures'], threads=1, fps=cfg['fps'], trajectory='mixed')
    if not (cfg.get('sensors') or cfg.get('motions')):
        if variant == 1:       # Kinect-like keyframe depth on half of the scenes
            s.update(depth_noise=True, depth_holes=True)
        return s
    sensor, motion = _variants(cfg)[variant]
    if motion is not None:
        s.update(MOTIONS[motion])
    if sensor is not None:     # one depth sensor model per variant, and a share of blob dropouts
        rng = np.random.default_rng(cfg['seed'] * 7919 + variant)
        s.update(sensor=sensor, depth_hole_fraction=float(rng.choice([0.0, rng.uniform(0.0, 0.75)])))
    return s


_SOURCES = {}     # per worker process: variant -> deeptam_py.Source (construction loads the textures, ~2 s)


def _render_scene_job(job):
    cache_dir, cfg, scene = job
    dp = import_deeptam_py(cfg.get('py_dir'))
    variant, local = divmod(scene, cfg['scenes_per_variant'])
    if variant not in _SOURCES:
        _SOURCES[variant] = dp.Source(**_synthetic_settings(cfg, variant))
    src = _SOURCES[variant]
    F = cfg['frames']
    shape = (cfg['scenes'], F, H_FULL, W_FULL)
    rgb = np.memmap(os.path.join(cache_dir, 'synth_rgb.u8'), np.uint8, 'r+', shape=shape + (3,))
    inv = np.memmap(os.path.join(cache_dir, 'synth_inv.f32'), np.float32, 'r+', shape=shape)
    poses = np.zeros((F, 4, 4))
    rb = np.zeros((H_FULL, W_FULL, 3), np.uint8)
    db = np.zeros((H_FULL, W_FULL), np.float32)
    for i in range(F):
        c2w = np.asarray(src.render_into(local, i, rb, db), np.float64).reshape(4, 4)
        rgb[scene, i] = rb
        with np.errstate(divide='ignore'):
            inv[scene, i] = np.where(db > 0, 1.0 / db, np.nan).astype(np.float32)
        poses[i, :3, :3] = c2w[:3, :3].T
        poses[i, :3, 3] = -c2w[:3, :3].T @ c2w[:3, 3]
        poses[i, 3, 3] = 1
    rgb.flush()
    inv.flush()
    k = canonical_intrinsics(dp)
    pairs = find_pairs(np.asarray(inv[scene]), poses, k, max_gap=cfg['max_gap'])
    return scene, poses, pairs


def _variant_count(sensors, motions):
    """Variants of a synthetic cache: every sensor with every motion, or the default depth's two."""
    return len(sensors or [None]) * len(motions or [None]) if (sensors or motions) else 2


def synthetic_exact_depth(cache_dir, scene, frames, dp=None, sources=None, key=None):
    """The exact inverse depth ([len(frames), H, W] f32, NaN = no surface) of frames of one scene of the
    synthetic cache: the same scene, camera path and colour, rendered with `--sensor exact` and no dropouts
    (synth_inv.f32 holds the depth sensor model's output, which is what tracking keyframes see but not the
    depth a mapping network should learn). `sources`: a dict kept between calls (one Source per variant);
    `key`: the cache's configuration (synth_meta.json "config", read when not given)."""
    dp = dp or import_deeptam_py()
    if key is None:
        with open(os.path.join(cache_dir, 'synth_meta.json')) as f:
            key = json.load(f)['config']
    spv = key['scenes'] // _variant_count(key.get('sensors'), key.get('motions'))
    variant, local = divmod(scene, spv)
    sources = {} if sources is None else sources
    if variant not in sources:
        cfg = dict(key, scenes_per_variant=spv, textures=textures_without_gpl(cache_dir))
        settings = _synthetic_settings(cfg, variant)
        settings.pop('depth_noise', None)
        settings.pop('depth_holes', None)
        settings.update(sensor='exact', depth_hole_fraction=0.0)
        sources[variant] = dp.Source(**settings)
    rb = np.zeros((H_FULL, W_FULL, 3), np.uint8)
    db = np.zeros((H_FULL, W_FULL), np.float32)
    out = np.empty((len(frames), H_FULL, W_FULL), np.float32)
    for n, i in enumerate(frames):
        sources[variant].render_into(local, int(i), rb, db)
        with np.errstate(divide='ignore'):
            out[n] = np.where(db > 0, 1.0 / db, np.nan)
    return out, rb


def build_synthetic_cache(cache_dir=DEFAULT_CACHE, scenes=240, frames=40, seed=1, fps=10.0, workers=2,
                          max_gap=12, py_dir=None, log=print, sensors=None, motions=None):
    """Render `scenes` synthetic sequences of `frames` frames (half with Kinect-like depth noise and holes) into
    cache_dir (synth_rgb.u8, synth_inv.f32, synth_meta.json with poses and pairs). Idempotent: an existing
    complete cache with the same configuration is reused. `sensors` (e.g. ['exact', 'structured-light',
    'tof', 'active-stereo']): the scenes are split evenly over these depth sensor models instead, each
    variant with no blob dropouts or a share of them drawn from [0, 0.75] (docs/renderer.md). `motions` (names of
    MOTIONS): every sensor (or the default depth) with every motion profile, the scenes split evenly."""
    unknown = [m for m in motions or [] if m not in MOTIONS]
    assert not unknown, 'unknown motion profiles %s (known: %s)' % (unknown, ', '.join(MOTIONS))
    os.makedirs(cache_dir, exist_ok=True)
    meta_path = os.path.join(cache_dir, 'synth_meta.json')
    variants = _variant_count(sensors, motions)
    cfg = dict(scenes=scenes, frames=frames, seed=seed, fps=fps, max_gap=max_gap, sensors=sensors, motions=motions,
               scenes_per_variant=(scenes + variants - 1) // variants,
               textures=textures_without_gpl(cache_dir), py_dir=py_dir)
    cfg['scenes'] = variants * cfg['scenes_per_variant']
    key = {k: cfg[k] for k in ('scenes', 'frames', 'seed', 'fps', 'max_gap')}
    if sensors:
        key['sensors'] = list(sensors)
    if motions:
        key['motions'] = list(motions)
    if os.path.exists(meta_path):
        with open(meta_path) as f:
            meta = json.load(f)
        if meta.get('config') == key and meta.get('complete'):
            return meta
        if meta.get('complete'):   # never render over a finished cache of another configuration
            raise RuntimeError('%s holds a synthetic cache of another configuration (%s, asked for %s): '
                               'choose another cache folder or delete it' % (cache_dir, meta.get('config'), key))
    shape = (cfg['scenes'], frames, H_FULL, W_FULL)
    np.memmap(os.path.join(cache_dir, 'synth_rgb.u8'), np.uint8, 'w+', shape=shape + (3,)).flush()
    np.memmap(os.path.join(cache_dir, 'synth_inv.f32'), np.float32, 'w+', shape=shape).flush()
    jobs = [(cache_dir, cfg, s) for s in range(cfg['scenes'])]
    poses = [None] * cfg['scenes']
    pairs = [None] * cfg['scenes']
    t0 = time.time()
    import multiprocessing as mp
    with mp.get_context('fork').Pool(workers) as pool:
        for n, (s, p, pr) in enumerate(pool.imap_unordered(_render_scene_job, jobs)):
            poses[s] = p.tolist()
            pairs[s] = pr
            if (n + 1) % 10 == 0 or n + 1 == len(jobs):
                log('synthetic cache: %d/%d scenes, %.0f s' % (n + 1, len(jobs), time.time() - t0))
    meta = dict(config=key, complete=True, w2c=poses, pairs=pairs, render_seconds=time.time() - t0)
    tmp = meta_path + '.tmp'
    with open(tmp, 'w') as f:
        json.dump(meta, f)
    os.replace(tmp, meta_path)
    return meta


# ---------------------------------------------------------------------------------------------------------
# Frame stores at one level's resolution, and the sample builder
# ---------------------------------------------------------------------------------------------------------

class FrameStore:
    """Sequences of frames (rgb u8, inverse depth f32, world-to-camera poses) decimated to one tracking level
    (pure selection, so build_tracking_input on the decimated frames at level 3 equals the full-resolution
    call at the level; tested), with the list of valid (sequence, i, j) pairs."""

    def __init__(self, name, level, rgb, inv_depth, w2c, pairs, frame_ids=None, forbidden=None, exact=None):
        s = 1 << LEVEL_STEPS[level]
        self.name = name
        self.exact = exact                  # (q, i) -> exact full-resolution inverse depth; None: inv_depth is
        self.level = level
        # rgb [S,F,H,W,3] -> decimated contiguous copy (level 1: 80x60, 336 MB for 10k frames)
        if s == 1:      # level 3: use the (memory-mapped) full-resolution frames as they are
            self.rgb, self.inv = rgb, inv_depth
        else:
            self.rgb = np.ascontiguousarray(rgb[:, :, ::s, ::s])
            self.inv = np.ascontiguousarray(inv_depth[:, :, ::s, ::s])
        self.w2c = np.asarray(w2c, np.float64)
        self.pairs = np.asarray([(q, i, j) for q, pl in enumerate(pairs) for (i, j) in pl], np.int64)
        self.frame_ids = frame_ids          # [S, F] dataset frame numbers (7-Scenes) or None
        self.forbidden = forbidden          # (lo, hi) frame numbers that must never appear
        if forbidden is not None and frame_ids is not None:
            lo, hi = forbidden
            fid = np.asarray(frame_ids)
            assert not ((fid >= lo) & (fid <= hi)).any(), '%s holds forbidden frames %d-%d' % (name, lo, hi)

    def __len__(self):
        return len(self.pairs)

    def exact_depth(self, q, i):
        """The ground-truth inverse depth of frame i of sequence q at full resolution (mapping targets): the
        renderer's exact depth for a synthetic cache rendered with depth sensor models, else the stored depth
        (7-Scenes: the sensor's is the only one)."""
        if self.exact is not None:
            return self.exact(q, i)
        assert self.level == 3, 'the stored depth is decimated below level 3'
        return np.asarray(self.inv[q, i], np.float32)

    def check_pair(self, q, i, j):
        if self.forbidden is not None:
            lo, hi = self.forbidden
            for f in (self.frame_ids[q][i], self.frame_ids[q][j]):
                assert not (lo <= int(f) <= hi), '%s: frame %d is a validation/acceptance frame' % (self.name, f)


def synthetic_store(level, cache_dir=DEFAULT_CACHE, meta=None):
    if meta is None:
        with open(os.path.join(cache_dir, 'synth_meta.json')) as f:
            meta = json.load(f)
    c = meta['config']
    shape = (c['scenes'], c['frames'], H_FULL, W_FULL)
    rgb = np.memmap(os.path.join(cache_dir, 'synth_rgb.u8'), np.uint8, 'r', shape=shape + (3,))
    inv = np.memmap(os.path.join(cache_dir, 'synth_inv.f32'), np.float32, 'r', shape=shape)
    sources = {}
    exact = None
    if set(c.get('sensors') or ['exact']) != {'exact'} or not (c.get('sensors') or c.get('motions')):
        exact = lambda q, i: synthetic_exact_depth(cache_dir, q, [i], sources=sources, key=c)[0][0]  # noqa: E731
    return FrameStore('synthetic', level, rgb, inv, meta['w2c'], meta['pairs'], exact=exact)


def seven_scenes_store(level, split='train', cache_dir=DEFAULT_CACHE, max_gap=15, dp=None, data=None):
    d = data if data is not None else load_7scenes(split, dp=dp, cache_dir=cache_dir)
    if split == 'train':
        check_training_frames(d['frame_ids'])
    k = np.asarray([0.89115971, 1.18821287, 0.5, 0.5], np.float32)
    pairs_path = None if cache_dir is None else os.path.join(cache_dir, '7scenes_%s_pairs_gap%d.json' % (split, max_gap))
    if pairs_path and os.path.exists(pairs_path):
        with open(pairs_path) as f:
            pairs = [tuple(p) for p in json.load(f)]
    else:
        pairs = find_pairs(d['inv_depth'], d['w2c'], k, max_gap=max_gap)
        if pairs_path:
            with open(pairs_path, 'w') as f:
                json.dump(pairs, f)
    forbidden = FORBIDDEN_FOR_TRAINING if split == 'train' else None
    return FrameStore('7scenes_' + split, level, d['rgb'][None], d['inv_depth'][None], d['w2c'][None], [pairs],
                      frame_ids=d['frame_ids'][None], forbidden=forbidden)


def make_sample(dp, store, q, i, j, rng, noise, k, guess=None):
    """One training sample from keyframe i and current frame j of sequence q (see the module docstring)."""
    store.check_pair(q, i, j)
    Tk, Tc = store.w2c[q][i], store.w2c[q][j]
    R_true, t_true = relative_pose(Tk[:3, :3], Tk[:3, 3], Tc[:3, :3], Tc[:3, 3])
    if guess is None:
        r_g, t_g, _ = sample_guess(rng, R_true, t_true, noise)
    else:
        r_g, t_g = (np.asarray(g, np.float64) for g in guess)
    r_g32, t_g32 = r_g.astype(np.float32), t_g.astype(np.float32)
    # the tracker feeds the float32 guess; the target is relative to exactly that guess
    dr, dt = target_increment(r_g32.astype(np.float64), t_g32.astype(np.float64), R_true, t_true)
    fi, di = dp.geometry.build_tracking_input(np.ascontiguousarray(store.rgb[q, i]),
                                              np.ascontiguousarray(store.inv[q, i]),
                                              np.ascontiguousarray(store.rgb[q, j]), k, r_g32, t_g32, 3)
    fi = np.asarray(fi)[0]            # NHWC as built by the C++ (h, w, 14): torch sees it as channels_last
    di = np.asarray(di)[0]
    dr32, dt32 = dr.astype(np.float32), dt.astype(np.float32)
    fn = np.asarray(dp.geometry.depth_to_flow(np.ascontiguousarray(di[:, :, 0]), k, dr32, dt32, True, True))
    ff = np.asarray(dp.geometry.depth_to_flow(np.ascontiguousarray(di[:, :, 1]), k, dr32, dt32, True, True))
    return dict(flow_input=fi, depth_input=di,
                target=np.concatenate([dr, dt]).astype(np.float32),
                flow_near=fn.astype(np.float32), flow_far=ff.astype(np.float32),
                guess=np.concatenate([r_g32, t_g32]))


def collate(samples):
    return {key: np.stack([s[key] for s in samples]) for key in samples[0]}


class TrackingBatches:
    """Infinite iterator of batches for one level: a fraction `real_fraction` of the samples from 7-Scenes
    frames 0-399, the rest from the synthetic cache. Pickle-free construction inside worker processes
    (see worker_iter) so the trainer process keeps its cores for the network."""

    def __init__(self, level, batch, cache_dir=DEFAULT_CACHE, real_fraction=0.25, seed=0, noise=None,
                 dp=None, stores=None):
        self.dp = dp or import_deeptam_py()
        self.level = level
        self.batch = batch
        self.noise = noise or GUESS_NOISE[level]
        self.k = canonical_intrinsics(self.dp)
        self.rng = np.random.default_rng(seed)
        if stores is None:
            stores = [synthetic_store(level, cache_dir), seven_scenes_store(level, 'train', cache_dir, dp=self.dp)]
        self.stores = stores
        self.weights = np.asarray([1.0 - real_fraction, real_fraction] if len(stores) == 2 else [1.0] * len(stores))
        self.weights = self.weights / self.weights.sum()

    def sample(self):
        si = self.rng.choice(len(self.stores), p=self.weights)
        st = self.stores[si]
        q, i, j = st.pairs[self.rng.integers(len(st.pairs))]
        return make_sample(self.dp, st, int(q), int(i), int(j), self.rng, self.noise, self.k)

    def __iter__(self):
        return self

    def __next__(self):
        return collate([self.sample() for _ in range(self.batch)])


def _worker_main(queue, kwargs, seed):
    import torch
    torch.set_num_threads(1)
    it = TrackingBatches(seed=seed, **kwargs)
    while True:
        queue.put(next(it))


class BackgroundBatches:
    """TrackingBatches produced by `workers` forked processes into a bounded queue."""

    def __init__(self, workers=1, seed=0, prefetch=8, **kwargs):
        import multiprocessing as mp
        ctx = mp.get_context('fork')
        self.queue = ctx.Queue(maxsize=prefetch)
        self.procs = []
        for w in range(workers):
            p = ctx.Process(target=_worker_main, args=(self.queue, kwargs, seed * 1000 + w), daemon=True)
            p.start()
            self.procs.append(p)

    def __iter__(self):
        return self

    def __next__(self):
        while True:
            try:
                return self.queue.get(timeout=60)
            except Exception:
                if not any(p.is_alive() for p in self.procs):
                    raise RuntimeError('all data workers died')

    def close(self):
        for p in self.procs:
            p.terminate()


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description='Build the synthetic + 7-Scenes training cache and time the sampler')
    ap.add_argument('--cache', default=DEFAULT_CACHE)
    ap.add_argument('--scenes', type=int, default=240)
    ap.add_argument('--frames', type=int, default=40)
    ap.add_argument('--fps', type=float, default=10.0)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--sensors', default='', help='comma-separated depth sensor models (docs/renderer.md)')
    ap.add_argument('--motions', default='', help='comma-separated motion profiles (%s)' % ', '.join(MOTIONS))
    ap.add_argument('--level', type=int, default=1)
    ap.add_argument('--time-samples', type=int, default=200)
    a = ap.parse_args(argv)
    meta = build_synthetic_cache(a.cache, a.scenes, a.frames, a.seed, a.fps, a.workers,
                                 sensors=name_list(a.sensors), motions=name_list(a.motions))
    print('synthetic: %d scenes x %d frames, %d pairs, render %.0f s' % (
        meta['config']['scenes'], meta['config']['frames'], sum(len(p) for p in meta['pairs']),
        meta.get('render_seconds', 0)))
    dp = import_deeptam_py()
    st = seven_scenes_store(a.level, 'train', a.cache, dp=dp)
    print('7-Scenes train: %d frames, %d pairs' % (st.rgb.shape[1], len(st)))
    it = TrackingBatches(a.level, 1, a.cache, dp=dp, stores=[synthetic_store(a.level, a.cache), st])
    t0 = time.time()
    for _ in range(a.time_samples):
        it.sample()
    print('level %d: %.2f ms/sample (one process)' % (a.level, 1000 * (time.time() - t0) / a.time_samples))


if __name__ == '__main__':
    main()
