"""Training data for the DeepTAM mapping networks (docs/design.md 7, 8.2, 9.2). See docs/training.md "Mapping".

A sample is one keyframe plus up to N other frames of the same sequence, at the training resolution (W, H):

  key     [h, w, 3]      u8       keyframe RGB (the network sees u8/255 - 0.5, as lib/geometry's u8_to_unit)
  gt      [h, w]         f16      ground-truth inverse depth of the keyframe (NaN = no depth): for synthetic
                                  keyframes the renderer's exact depth, not the depth sensor model's output
                                  the tracking cache holds (FrameStore.exact_depth; see exact_ground_truth)
  frames  [N, h, w, 3]   u8       the other frames (only the first nframes are used)
  poses   [N, 12]        f32      keyframe -> frame (R row-major, t) from the dataset's world-to-camera poses
  cv_fb   [L, h, w]      f16      fixed-band cost volume C_fb (deeptam_py.mapping.cost_volume: the shipped C++, 7.1-7.2)
and, for the narrow-band stages (they depend on the frozen fixed-band network, so they live in a sub-folder named
after the hash of its weights):
  dprev   [h, w]         f16      D_fb = MappingFB(key, cv_fb), the base of the narrow band
  cv_nb   [L, h, w]      f16      narrow-band cost volume around dprev (labels dprev * linspace(0.8, 1.2, L))

Frames come from the tracking trainer's stores (tracking_data.py: the pre-rendered synthetic cache, and 7-Scenes
redkitchen frames 0-399), at their full 320x240, and are resized here: RGB with a half-pixel-centred antialiased
bilinear filter, inverse depth by nearest sampling at the same pixel centres (no mixed depths across edges). The
intrinsics are normalised (fx/W, ...), and lib/geometry puts pixel centres at x + 0.5, so a half-pixel-centred
resize keeps the camera model exact at any (W, H). The networks need W and H divisible by 16 (no crops in the
mapping decoders): 128x96 and 320x240 work, 160x120 does not.

Frame sets: keyframe i and frames j drawn from the tracking pairs of i (same selection: |i-j| <= 12 synthetic /
15 7-Scenes, baseline <= 40 cm, rotation <= 30 deg, >= 50 % overlap both ways), j != i. Every 7-Scenes pair is
re-checked against frames 400-599 (FrameStore.check_pair) as it is drawn.

Cost volumes dominate the time per sample (~25 ms per frame and 32 labels at 128x96 on this CPU, so ~0.2 s for
8 frames against ~0.05 s for a training step), so they are computed once into memory-mapped files by worker
processes (build_cache / build_nb_cache) and reused; a random horizontal flip (exact: the canonical camera has
cx = W/2, the border mask and the 3x3 box are symmetric) doubles the variety.
"""

import hashlib
import json
import math
import os
import time

import numpy as np

from . import tracking_data as td

DEFAULT_RESOLUTION = (128, 96)
DEFAULT_LABELS = 32
DEFAULT_FRAMES = 8           # 9.2: FB trained on subsampled sequences of length 8 (keyframe + 7); the mapper keeps 10
SELECT_RANGE = td.SPLITS['select']


def parse_resolution(s):
    if isinstance(s, (tuple, list)):
        W, H = int(s[0]), int(s[1])
    else:
        try:
            W, H = (int(v) for v in str(s).lower().split('x'))
        except ValueError:
            raise ValueError('resolution must be WxH, e.g. 128x96, got %r' % (s,))
    if W < 16 or H < 16 or W % 16 or H % 16:
        raise ValueError('the mapping networks need W and H divisible by 16 (e.g. 128x96, 320x240), got %dx%d'
                         % (W, H))
    return W, H


def unit_image(rgb_u8):
    """u8 [..., h, w, 3] -> float32 [..., 3, h, w] in [-0.5, 0.5] (lib/geometry u8_to_unit)."""
    x = np.asarray(rgb_u8, np.float32) / np.float32(255.0) - np.float32(0.5)
    return np.moveaxis(x, -1, -3)


def resize_rgb(rgb, size):
    """u8 [H, W, 3] -> u8 [h, w, 3], (w, h) = size; antialiased bilinear with half-pixel centres."""
    W, H = size
    rgb = np.asarray(rgb)
    if rgb.shape[:2] == (H, W):
        return np.ascontiguousarray(rgb)
    import torch
    import torch.nn.functional as F
    x = torch.from_numpy(np.array(rgb, np.uint8)).permute(2, 0, 1)[None].float()      # a writable copy
    y = F.interpolate(x, size=(H, W), mode='bilinear', align_corners=False, antialias=True)
    return y[0].permute(1, 2, 0).round().clamp(0, 255).to(torch.uint8).numpy()


def _nearest_index(n_out, n_in):
    return np.minimum(((np.arange(n_out) + 0.5) * (n_in / n_out)).astype(np.int64), n_in - 1)


def resize_inv(inv, size):
    """Inverse depth [H, W] -> [h, w] by nearest sampling at the output pixel centres (NaN kept)."""
    W, H = size
    inv = np.asarray(inv)
    if inv.shape == (H, W):
        return np.ascontiguousarray(inv, np.float32)
    ys, xs = _nearest_index(H, inv.shape[0]), _nearest_index(W, inv.shape[1])
    return np.ascontiguousarray(inv[ys[:, None], xs[None, :]], np.float32)


def partner_lists(store, min_baseline=0.0):
    """{(q, i): [j, ...]} from the store's pairs, without j == i and without frames closer than min_baseline
    metres to the keyframe (a mapping frame needs a baseline; the standing-still and rotation-in-place
    sequences of the generalization mix have none)."""
    out = {}
    for q, i, j in store.pairs:
        if i == j:
            continue
        if min_baseline > 0:
            Tk, Tc = store.w2c[q][i], store.w2c[q][j]
            ck, cc = -Tk[:3, :3].T @ Tk[:3, 3], -Tc[:3, :3].T @ Tc[:3, 3]
            if np.linalg.norm(ck - cc) < min_baseline:
                continue
        out.setdefault((int(q), int(i)), []).append(int(j))
    return out


def draw_frame_set(store, partners, keys, rng, max_frames, min_frames=1):
    """(q, i, [j...]) with 1 <= len(js) <= max_frames, every pair checked against the store's forbidden frames."""
    q, i = keys[int(rng.integers(len(keys)))]
    cand = partners[(q, i)]
    n = int(rng.integers(min_frames, max_frames + 1))
    n = max(1, min(n, len(cand)))
    js = sorted(int(j) for j in rng.choice(cand, size=n, replace=False))
    for j in js:
        store.check_pair(q, i, j)
    return q, i, js


def frame_set_inputs(store, q, i, js, size):
    """Resized keyframe, frames, GT inverse depth and keyframe->frame poses (float32 R, t)."""
    key = resize_rgb(store.rgb[q, i], size)
    gt = resize_inv(store.exact_depth(q, i), size)
    Tk = store.w2c[q][i]
    frames, Rs, ts = [], [], []
    for j in js:
        Tc = store.w2c[q][j]
        R, t = td.relative_pose(Tk[:3, :3], Tk[:3, 3], Tc[:3, :3], Tc[:3, 3])
        frames.append(resize_rgb(store.rgb[q, j], size))
        Rs.append(R.astype(np.float32))
        ts.append(t.astype(np.float32))
    return key, gt, frames, Rs, ts


def cost_volume(dp, key, frames, Rs, ts, labels, band='fixed', base=None):
    """deeptam_py.mapping.cost_volume (7.1 per frame + 7.2 aggregation, the shipped C++): (C [L,h,w], Z [L,h,w])."""
    k = td.canonical_intrinsics(dp)
    kw = dict(intrinsics=k, labels=labels, band=band, resolution='full')
    if band == 'narrow':
        kw['base'] = np.ascontiguousarray(np.nan_to_num(base, nan=0.0), np.float32)
    C, Z = dp.mapping.cost_volume(np.ascontiguousarray(key), [np.ascontiguousarray(f) for f in frames],
                                  [np.ascontiguousarray(R) for R in Rs], [np.ascontiguousarray(t) for t in ts], **kw)
    return np.asarray(C), np.asarray(Z)


def poses_to_rows(Rs, ts, n_max):
    out = np.zeros((n_max, 12), np.float32)
    for m, (R, t) in enumerate(zip(Rs, ts)):
        out[m, :9] = np.asarray(R).reshape(9)
        out[m, 9:] = t
    return out


def rows_to_poses(rows, n):
    return [rows[m, :9].reshape(3, 3).copy() for m in range(n)], [rows[m, 9:].copy() for m in range(n)]


# ---------------------------------------------------------------------------------------------------------
# The cost-volume cache (memory-mapped, filled by worker processes, resumable)
# ---------------------------------------------------------------------------------------------------------

class MappingCache:
    """Arrays of one cache folder (see the module docstring); `nb` selects a narrow-band sub-folder."""

    def __init__(self, path, mode='r', nb=None):
        with open(os.path.join(path, 'samples.json')) as f:
            self.meta = json.load(f)
        c = self.meta['config']
        self.path = path
        self.W, self.H = c['resolution']
        self.labels, self.N, self.S = c['labels'], c['frames'], len(self.meta['samples'])
        h, w, S, N, L = self.H, self.W, self.S, self.N, self.labels
        mm = lambda name, dt, shape, base=path: np.memmap(os.path.join(base, name), dt, mode, shape=shape)
        self.key = mm('key.u8', np.uint8, (S, h, w, 3))
        self.gt = mm('gt.f16', np.float16, (S, h, w))
        self.frames = mm('frames.u8', np.uint8, (S, N, h, w, 3))
        self.poses = mm('poses.f32', np.float32, (S, N, 12))
        self.cv_fb = mm('cv_fb.f16', np.float16, (S, L, h, w))
        self.done = mm('done.u8', np.uint8, (S,))
        self.nframes = np.asarray([len(s[3]) for s in self.meta['samples']], np.int64)
        self.nb_path = None
        if nb is not None:
            self.nb_path = os.path.join(path, 'nb_' + nb)
            self.dprev = mm('dprev.f16', np.float16, (S, h, w), self.nb_path)
            self.cv_nb = mm('cv_nb.f16', np.float16, (S, L, h, w), self.nb_path)
            self.nb_done = mm('done.u8', np.uint8, (S,), self.nb_path)

    def complete(self):
        return bool(self.done.all()) and (self.nb_path is None or bool(self.nb_done.all()))


def cache_dir_name(resolution, labels, frames, samples, seed, real_fraction, min_baseline=0.0):
    name = 'mapping_%dx%d_L%d_n%d_S%d_seed%d_real%g' % (resolution[0], resolution[1], labels, frames, samples, seed,
                                                        real_fraction)
    return name + ('_minb%g' % min_baseline if min_baseline > 0 else '')


def default_stores(cache_dir=td.DEFAULT_CACHE, dp=None):
    """The tracking trainer's stores at full resolution (level 3: the memory-mapped frames as they are)."""
    return [td.synthetic_store(3, cache_dir), td.seven_scenes_store(3, 'train', cache_dir, dp=dp)]


_WORKER = {}


def _fb_job(args):
    path, lo, hi = args
    dp, stores = _WORKER['dp'], _WORKER['stores']
    c = MappingCache(path, 'r+')
    size = (c.W, c.H)
    for s in range(lo, hi):
        if c.done[s]:
            continue
        si, q, i, js = c.meta['samples'][s]
        key, gt, frames, Rs, ts = frame_set_inputs(stores[si], q, i, js, size)
        C, _ = cost_volume(dp, key, frames, Rs, ts, c.labels, 'fixed')
        c.key[s] = key
        c.gt[s] = gt
        for m, f in enumerate(frames):
            c.frames[s, m] = f
        c.poses[s] = poses_to_rows(Rs, ts, c.N)
        c.cv_fb[s] = C
        for a in (c.key, c.gt, c.frames, c.poses, c.cv_fb):
            a.flush()
        c.done[s] = 1
        c.done.flush()
    return hi - lo


def _nb_job(args):
    path, tag, lo, hi = args
    dp = _WORKER['dp']
    c = MappingCache(path, 'r+', nb=tag)
    for s in range(lo, hi):
        if c.nb_done[s]:
            continue
        n = int(c.nframes[s])
        Rs, ts = rows_to_poses(c.poses[s], n)
        C, _ = cost_volume(dp, c.key[s], [c.frames[s, m] for m in range(n)], Rs, ts, c.labels, 'narrow',
                           base=np.asarray(c.dprev[s], np.float32))
        c.cv_nb[s] = C
        c.cv_nb.flush()
        c.nb_done[s] = 1
        c.nb_done.flush()
    return hi - lo


def _init_worker(py_dir, worker_process=True):
    if worker_process:
        import torch
        torch.set_num_threads(1)
    if 'dp' not in _WORKER:
        _WORKER['dp'] = td.import_deeptam_py(py_dir)


def _run_pool(fn, jobs, workers, log, what):
    import multiprocessing as mp
    t0 = time.time()
    done = 0
    total = sum(j[-1] - j[-2] for j in jobs)
    if workers <= 1:
        _init_worker(None, worker_process=False)     # in this process: leave its torch threads alone
        results = map(fn, jobs)
        pool = None
    else:
        pool = mp.get_context('fork').Pool(workers, initializer=_init_worker, initargs=(None,))
        results = pool.imap_unordered(fn, jobs)
    try:
        for n in results:
            done += n
            if done % 200 < n or done == total:
                log('%s: %d/%d samples, %.0f s' % (what, done, total, time.time() - t0))
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    return time.time() - t0


def build_cache(cache_root=td.DEFAULT_CACHE, resolution=DEFAULT_RESOLUTION, labels=DEFAULT_LABELS,
                frames=DEFAULT_FRAMES, samples=6000, seed=1, real_fraction=0.25, min_frames=1, workers=2,
                stores=None, dp=None, log=print, name=None, min_baseline=0.0):
    """Draw `samples` frame sets (a fraction real_fraction from 7-Scenes 0-399) and fill the fixed-band cache.
    Idempotent and resumable: finished samples are kept (done.u8). Returns the cache folder."""
    W, H = parse_resolution(resolution)
    path = os.path.join(cache_root, name or cache_dir_name((W, H), labels, frames, samples, seed, real_fraction,
                                                           min_baseline))
    meta_path = os.path.join(path, 'samples.json')
    if not os.path.exists(meta_path):
        dp = dp or td.import_deeptam_py()
        stores = stores if stores is not None else default_stores(cache_root, dp)
        rng = np.random.default_rng(seed)
        plists = [partner_lists(st, min_baseline) for st in stores]
        keys = [sorted(p) for p in plists]
        weights = np.asarray([1.0 - real_fraction, real_fraction] if len(stores) == 2 else [1.0] * len(stores))
        weights = weights / weights.sum()
        chosen = []
        for _ in range(samples):
            si = int(rng.choice(len(stores), p=weights))
            q, i, js = draw_frame_set(stores[si], plists[si], keys[si], rng, frames, min_frames)
            chosen.append([si, q, i, js])
        os.makedirs(path, exist_ok=True)
        S, L, N = samples, labels, frames
        for fname, dt, shape in (('key.u8', np.uint8, (S, H, W, 3)), ('gt.f16', np.float16, (S, H, W)),
                                 ('frames.u8', np.uint8, (S, N, H, W, 3)), ('poses.f32', np.float32, (S, N, 12)),
                                 ('cv_fb.f16', np.float16, (S, L, H, W)), ('done.u8', np.uint8, (S,))):
            np.memmap(os.path.join(path, fname), dt, 'w+', shape=shape).flush()
        meta = dict(config=dict(resolution=[W, H], labels=labels, frames=frames, seed=seed,
                                real_fraction=real_fraction, min_frames=min_frames, min_baseline=min_baseline),
                    stores=[st.name for st in stores], samples=chosen, gt='exact')
        with open(meta_path + '.tmp', 'w') as f:
            json.dump(meta, f)
        os.replace(meta_path + '.tmp', meta_path)
    c = MappingCache(path, 'r')
    if c.complete():
        exact_ground_truth(path, cache_root, log)
        return path
    if stores is None:
        dp = dp or td.import_deeptam_py()
        stores = default_stores(cache_root, dp)
    _WORKER['stores'] = stores      # inherited by the forked workers
    chunk = 50
    todo = [s for s in range(0, c.S, chunk) if not c.done[s:s + chunk].all()]
    secs = _run_pool(_fb_job, [(path, s, min(c.S, s + chunk)) for s in todo], workers, log, 'fixed-band cache')
    with open(os.path.join(path, 'build_seconds_fb.txt'), 'a') as f:
        f.write('%.1f\n' % secs)
    exact_ground_truth(path, cache_root, log)
    return path


def exact_ground_truth(path, synth_dir, log=print):
    """Make sure the synthetic keyframes' ground truth in cache `path` is the exact depth (samples.json "gt":
    "exact"). Caches built before that held the depth sensor model's output there (biased, noisy,
    misregistered by 1-2 px): their synthetic gt is re-rendered in place (the cost volumes do not depend on
    it; about 0.01 s per keyframe)."""
    meta_path = os.path.join(path, 'samples.json')
    with open(meta_path) as f:
        meta = json.load(f)
    if meta.get('gt') == 'exact':
        return
    store = td.synthetic_store(3, synth_dir)
    c = MappingCache(path, 'r+')
    synth = [s for s, (si, _, _, _) in enumerate(meta['samples']) if meta['stores'][si] == 'synthetic']
    t0 = time.time()
    for n, s in enumerate(synth):
        _, q, i, _ = meta['samples'][s]
        c.gt[s] = resize_inv(store.exact_depth(q, i), (c.W, c.H))
        if (n + 1) % 200 == 0 or n + 1 == len(synth):
            c.gt.flush()
            log('exact ground truth: %d/%d synthetic keyframes, %.0f s' % (n + 1, len(synth), time.time() - t0))
    c.gt.flush()
    meta['gt'] = 'exact'
    with open(meta_path + '.tmp', 'w') as f:
        json.dump(meta, f)
    os.replace(meta_path + '.tmp', meta_path)


def file_tag(npz_path):
    h = hashlib.sha256()
    with open(npz_path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()[:12]


def build_nb_cache(path, fb_model, fb_npz, workers=2, log=print, batch=32):
    """D_fb of the frozen fixed-band network for every cached sample, then the narrow-band cost volume around it.
    The sub-folder is named after the hash of fb_npz. Returns the tag."""
    import torch
    tag = file_tag(fb_npz)
    c = MappingCache(path, 'r')
    nb_path = os.path.join(path, 'nb_' + tag)
    if not os.path.exists(os.path.join(nb_path, 'done.u8')):
        os.makedirs(nb_path, exist_ok=True)
        np.memmap(os.path.join(nb_path, 'dprev.f16'), np.float16, 'w+', shape=(c.S, c.H, c.W)).flush()
        np.memmap(os.path.join(nb_path, 'cv_nb.f16'), np.float16, 'w+', shape=(c.S, c.labels, c.H, c.W)).flush()
        with open(os.path.join(nb_path, 'fb.json'), 'w') as f:
            json.dump(dict(fb_npz=os.path.abspath(fb_npz)), f)
        # dprev first, done.u8 last: a folder with done.u8 has a complete dprev
        nb = np.memmap(os.path.join(nb_path, 'dprev.f16'), np.float16, 'r+', shape=(c.S, c.H, c.W))
        fb_model.eval()
        with torch.no_grad():
            for s in range(0, c.S, batch):
                img = torch.from_numpy(unit_image(c.key[s:s + batch]))
                cv = torch.from_numpy(np.asarray(c.cv_fb[s:s + batch], np.float32))
                nb[s:s + batch] = fb_model(img, cv)['predict_depth'][:, 0].numpy().astype(np.float16)
        nb.flush()
        np.memmap(os.path.join(nb_path, 'done.u8'), np.uint8, 'w+', shape=(c.S,)).flush()
    c = MappingCache(path, 'r', nb=tag)
    if c.complete():
        return tag
    chunk = 50
    todo = [s for s in range(0, c.S, chunk) if not c.nb_done[s:s + chunk].all()]
    secs = _run_pool(_nb_job, [(path, tag, s, min(c.S, s + chunk)) for s in todo], workers, log,
                     'narrow-band cache')
    with open(os.path.join(nb_path, 'build_seconds.txt'), 'a') as f:
        f.write('%.1f\n' % secs)
    return tag


class CacheBatches:
    """Random batches from a complete cache, with an optional exact horizontal flip (see the module docstring).
    Returns float32 numpy: image [B,3,h,w], cv_fb [B,L,h,w], gt [B,1,h,w] and, with nb, dprev [B,1,h,w],
    cv_nb [B,L,h,w]."""

    def __init__(self, cache, batch, seed=0, flip=True):
        if not cache.complete():
            raise RuntimeError('cache %s is not complete (build it first)' % cache.path)
        self.c, self.batch, self.flip = cache, batch, flip
        self.rng = np.random.default_rng(seed)

    def get(self, idx, flips=None):
        c = self.c
        idx = np.sort(np.asarray(idx))
        b = dict(image=unit_image(c.key[idx]), cv_fb=np.asarray(c.cv_fb[idx], np.float32),
                 gt=np.asarray(c.gt[idx], np.float32)[:, None])
        if c.nb_path is not None:
            b['dprev'] = np.asarray(c.dprev[idx], np.float32)[:, None]
            b['cv_nb'] = np.asarray(c.cv_nb[idx], np.float32)
        if flips is not None and flips.any():
            for k in b:
                b[k][flips] = b[k][flips][..., ::-1]
        return {k: np.ascontiguousarray(v) for k, v in b.items()}

    def __iter__(self):
        return self

    def __next__(self):
        idx = self.rng.choice(self.c.S, size=self.batch, replace=False)
        flips = self.rng.random(self.batch) < 0.5 if self.flip else None
        return self.get(idx, flips)


# ---------------------------------------------------------------------------------------------------------
# Validation keyframes: 7-Scenes frames 400-499 (selection split) only
# ---------------------------------------------------------------------------------------------------------

def validation_sets(data, pairs, size, max_frames=DEFAULT_FRAMES, every=5, seed=4321):
    """Keyframes every `every` frames of the selection split with up to max_frames partner frames (the selection
    split's own pairs, so every frame is 400-499). Returns a list of dicts (key, gt, frames, Rs, ts, frame ids)."""
    fid = np.asarray(data['frame_ids'])
    lo, hi = SELECT_RANGE
    assert ((fid >= lo) & (fid <= hi)).all(), 'validation uses 7-Scenes frames %d-%d only' % (lo, hi)
    partners = {}
    for i, j in pairs:
        if i != j:
            partners.setdefault(int(i), []).append(int(j))
    rng = np.random.default_rng(seed)
    store = td.FrameStore('7scenes_select', 3, data['rgb'][None], data['inv_depth'][None], data['w2c'][None], [[]],
                          frame_ids=fid[None])
    out = []
    for i in range(0, len(fid), every):
        cand = partners.get(i, [])
        if not cand:
            continue
        # spread over the candidates (mostly both temporal directions), like a mapper's FIFO of recent frames
        n = min(max_frames, len(cand))
        js = sorted(int(j) for j in rng.choice(cand, size=n, replace=False))
        key, gt, frames, Rs, ts = frame_set_inputs(store, 0, i, js, size)
        out.append(dict(key=key, gt=gt, frames=frames, Rs=Rs, ts=ts, frame=int(fid[i]),
                        frame_ids=[int(fid[j]) for j in js]))
    return out


def depth_metrics(inv_pred, inv_gt):
    """Paper definitions (docs/design.md 10.2) on METRIC depth D = 1/inv over the pixels where both depths are
    finite and > 0 (as host/eval compute_depth_metrics). Returns dict(l1_rel, sc_inv, l1_inv, n, coverage);
    coverage = n / (pixels with a valid GT depth), so excluded predictions (inv <= 0) stay visible."""
    with np.errstate(divide='ignore', invalid='ignore'):
        d = 1.0 / np.asarray(inv_pred, np.float64)
        g = 1.0 / np.asarray(inv_gt, np.float64)
    gv = np.isfinite(g) & (g > 0)
    ok = gv & np.isfinite(d) & (d > 0)
    n = int(ok.sum())
    if n == 0:
        return dict(l1_rel=float('nan'), sc_inv=float('nan'), l1_inv=float('nan'), n=0, coverage=0.0)
    d, g = d[ok], g[ok]
    e = np.log(d) - np.log(g)
    return dict(l1_rel=float(np.mean(np.abs(d - g) / g)),
                sc_inv=float(math.sqrt(max(0.0, np.mean(e * e) - np.mean(e) ** 2))),
                l1_inv=float(np.mean(np.abs(1.0 / d - 1.0 / g))), n=n, coverage=n / max(1, int(gv.sum())))


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description='Build the mapping cost-volume cache (fixed band)')
    ap.add_argument('--cache', default=td.DEFAULT_CACHE)
    ap.add_argument('--resolution', default='128x96')
    ap.add_argument('--labels', type=int, default=DEFAULT_LABELS)
    ap.add_argument('--frames', type=int, default=DEFAULT_FRAMES)
    ap.add_argument('--samples', type=int, default=6000)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--real-fraction', type=float, default=0.25)
    ap.add_argument('--workers', type=int, default=2)
    a = ap.parse_args(argv)
    path = build_cache(a.cache, a.resolution, a.labels, a.frames, a.samples, a.seed, a.real_fraction,
                       workers=a.workers)
    print(path)


if __name__ == '__main__':
    main()
