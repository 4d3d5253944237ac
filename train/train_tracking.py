"""Train one DeepTAM tracking level (docs/design.md 5, 9.1) on CPU. See docs/training.md.

  /usr/bin/python3 -m train.train_tracking --level 1 --width 0.5 --steps 60000 --batch 32 \
      --out train_runs/tracking_l1_w0.5 [--resume] [--init-from NPZ]

Losses (per sample, averaged over the batch):
  motion  alpha*||dr - dr_gt|| + ||dt - dt_gt||  on the mean of the 64 hypotheses (rad, m), alpha = 2 by default:
          a rotation error of e rad moves the image by f*e pixels, a translation error of e m by f*e/z pixels, so at
          the scenes' median depth z ~ 2 m alpha = 2 weighs both by their image-space effect.
  flow    end-point error of the normalised flow (u/W, v/H) on both heads (predict_flow3 at 1/8 resolution
          against the NaN-aware 8x8 mean of the target, predict_flow0 at full level resolution), near and far
          head against the flow of the near and far rendering; mean over the pixels that have a target.
  unc     optional: multivariate-Laplace NLL of the mean's error x (constant) under the hypotheses' covariance
          Sigma + eps*I, k = 6, v = 1 - k/2 = -2:  1/2 log|Sigma| + log(q/2) - log K_2(sqrt(2q)), q = x^T Sigma^-1 x
          (the sign of the log(q/2) term per docs/design.md 12.12); gradient only through Sigma.
Optimiser: Adam, linear warm-up, cosine annealing with warm restarts (SGDR, period doubling).
"""

import argparse
import csv
import json
import math
import os
import signal
import time

import numpy as np
import torch
import torch.nn.functional as F

from . import tracking_data as td
from .deeptam_nets import TrackingLevel, export_npz, load_npz, tf_variables

ROOT = td.ROOT


# ---------------------------------------------------------------------------------------------------------
# Losses
# ---------------------------------------------------------------------------------------------------------

def masked_epe(pred, gt):
    """Mean end-point error over the pixels where gt is finite. pred, gt [N,2,h,w]."""
    mask = torch.isfinite(gt).all(1)
    gt0 = torch.where(mask[:, None], gt, torch.zeros_like(gt))
    e = torch.sqrt(((pred - gt0) ** 2).sum(1) + 1e-12)
    return (e * mask).sum() / mask.sum().clamp(min=1)


def pool_flow(gt, size, min_valid=0.25):
    """NaN-aware mean of the target flow in 8x8 blocks, cropped/padded to `size` (predict_flow3's h, w)."""
    mask = torch.isfinite(gt).all(1, keepdim=True).float()
    gt0 = torch.where(mask > 0, gt, torch.zeros_like(gt))
    s = F.avg_pool2d(gt0, 8, 8, ceil_mode=True)
    m = F.avg_pool2d(mask, 8, 8, ceil_mode=True)
    out = torch.where(m >= min_valid, s / m.clamp(min=1e-6), torch.full_like(s, float('nan')))
    return out[:, :, :size[0], :size[1]]


class _LogK2(torch.autograd.Function):
    """log K_2(z) (modified Bessel function of the second kind, order 2) with its derivative
    d/dz log K_2 = -K_1/K_2 - 2/z; K_2 = K_0 + (2/z) K_1, evaluated with the exponentially scaled K0, K1."""

    @staticmethod
    def forward(ctx, z):
        z64 = z.double()
        k0 = torch.special.scaled_modified_bessel_k0(z64)
        k1 = torch.special.scaled_modified_bessel_k1(z64)
        k2 = k0 + 2.0 / z64 * k1
        ctx.save_for_backward(z64, k1, k2)
        return (torch.log(k2) - z64).to(z.dtype)

    @staticmethod
    def backward(ctx, g):
        z64, k1, k2 = ctx.saved_tensors
        return (g.double() * (-k1 / k2 - 2.0 / z64)).to(g.dtype)


def log_bessel_k2(z):
    return _LogK2.apply(z)


def laplace_nll(samples, target, eps=1e-6):
    """samples [N,6,64], target [N,6] -> mean NLL (see the module docstring)."""
    n, k, m = samples.shape
    mean = samples.mean(2, keepdim=True)
    dev = samples - mean
    sigma = dev @ dev.transpose(1, 2) / m + eps * torch.eye(k, dtype=samples.dtype)
    x = (mean.squeeze(2) - target).detach()
    q = (x[:, None, :] @ torch.linalg.solve(sigma, x[:, :, None])).reshape(n).clamp(min=1e-10)
    nll = 0.5 * torch.logdet(sigma) + torch.log(q / 2) - log_bessel_k2(torch.sqrt(2 * q))
    return nll.mean()


def compute_losses(out, batch, args, step):
    mean = out['predict_motion'].float()
    tgt = batch['target']
    r_err = torch.linalg.norm(mean[:, :3] - tgt[:, :3], dim=1)
    t_err = torch.linalg.norm(mean[:, 3:] - tgt[:, 3:], dim=1)
    motion = (args.alpha * r_err + t_err).mean()
    fn, ff = batch['flow_near'], batch['flow_far']
    p3n, p3f = out['predict_flow3_near'].float(), out['predict_flow3_far'].float()
    size3 = p3n.shape[2:]
    flow3 = 0.5 * (masked_epe(p3n, pool_flow(fn, size3)) + masked_epe(p3f, pool_flow(ff, size3)))
    flow0 = 0.5 * (masked_epe(out['predict_flow0_near'].float(), fn) +
                   masked_epe(out['predict_flow0_far'].float(), ff))
    loss = args.w_motion * motion + args.w_flow * (flow3 + flow0)
    unc = torch.zeros(())
    if args.w_unc > 0 and step >= args.unc_start:
        unc = laplace_nll(out['predict_motion_samples'].float(), tgt)
        loss = loss + args.w_unc * unc
    return loss, dict(loss=loss.item(), motion=motion.item(), flow3=flow3.item(), flow0=flow0.item(),
                      unc=unc.item(), r_err=r_err.mean().item(), t_err=t_err.mean().item())


# ---------------------------------------------------------------------------------------------------------
# Schedule
# ---------------------------------------------------------------------------------------------------------

def sgdr_cycle_ends(total, cycles=3):
    """Steps at which the SGDR cycles end (learning rate at its minimum: good snapshots)."""
    T0 = max(1.0, total / (2 ** cycles - 1))
    ends, s, T = [], 0.0, T0
    for _ in range(cycles):
        s += T
        T *= 2
        ends.append(min(total, int(round(s))))
    return ends


def sgdr_factor(step, total, cycles=3, warmup=300, min_factor=0.02, peak_decay=0.7):
    """Learning-rate factor: linear warm-up, then cosine cycles of doubling length (T0 = total/(2^cycles-1))
    whose peaks decay by peak_decay per restart; ends at the end of the last cycle."""
    if step < warmup:
        return (step + 1) / warmup
    T0 = max(1.0, total / (2 ** cycles - 1))
    s, T, c = float(step), T0, 0
    while s >= T and c < cycles - 1:
        s -= T
        T *= 2
        c += 1
    frac = min(1.0, s / T)
    peak = peak_decay ** c
    return min_factor + (peak - min_factor) * 0.5 * (1 + math.cos(math.pi * frac))


# ---------------------------------------------------------------------------------------------------------
# Batches -> torch
# ---------------------------------------------------------------------------------------------------------

def transfer_lower_level(model, level, path):
    """Copy the layers of another level's weights (scopes net_F<l>/, net_M<l>/ renamed to this level)
    into `model` where the shapes agree. The levels share one architecture except motion_fc1."""
    import re
    from .deeptam_nets import _layers_of
    with np.load(path, allow_pickle=False) as z:
        src = {re.sub(r'^net_([FM])\d/', r'net_\g<1>%d/' % level, k): z[k] for k in z.files}
    n, skipped = 0, []
    with torch.no_grad():
        for l in _layers_of(model):
            k, b = src.get(l.tf_name + '/kernel'), src.get(l.tf_name + '/bias')
            if k is None or b is None or tuple(k.shape) != tuple(l.tf_kernel_from_shape()):
                skipped.append(l.tf_name)
                continue
            l.set_tf_kernel(torch.as_tensor(k.astype(np.float32)))
            l.bias.copy_(torch.as_tensor(b.astype(np.float32)))
            n += 1
    return n, skipped


def to_torch(batch, channels_last):
    fi = torch.from_numpy(batch['flow_input']).permute(0, 3, 1, 2)      # NHWC memory = channels_last view
    di = torch.from_numpy(batch['depth_input']).permute(0, 3, 1, 2)
    if not channels_last:
        fi, di = fi.contiguous(), di.contiguous()
    return dict(flow_input=fi, depth_input=di, target=torch.from_numpy(batch['target']).float(),
                flow_near=torch.from_numpy(batch['flow_near']), flow_far=torch.from_numpy(batch['flow_far']),
                guess=torch.from_numpy(batch['guess']))


def forward(model, b, args):
    if args.bf16:
        with torch.autocast('cpu', dtype=torch.bfloat16):
            return model(b['flow_input'], b['depth_input'])
    return model(b['flow_input'], b['depth_input'])


# ---------------------------------------------------------------------------------------------------------
# Validation on 7-Scenes 400-499 (selection split) only
# ---------------------------------------------------------------------------------------------------------

def make_val_set(dp, level, store, n=256, seed=1234, noise=None):
    """Fixed pairs (i, j = i + 1..10) of the selection frames with fixed guesses."""
    rng = np.random.default_rng(seed)
    k = td.canonical_intrinsics(dp)
    noise = noise or td.GUESS_NOISE[level]
    F_ = store.rgb.shape[1]
    samples = []
    for _ in range(n):
        i = int(rng.integers(0, F_ - 10))
        j = i + int(rng.integers(1, 11))
        samples.append(td.make_sample(dp, store, 0, i, j, rng, noise, k))
    return td.collate(samples)


def rotation_error_deg(r_a, r_b):
    out = []
    for a, b in zip(r_a, r_b):
        out.append(td.rotation_angle_deg(td.rot(a) @ td.rot(b).T))
    return np.asarray(out)


@torch.no_grad()
def evaluate_pairs(model, val, args):
    """Mean/median translation (m) and rotation (deg) error of the composed pose vs the truth, and of the guess."""
    model.eval()
    preds = []
    for s in range(0, len(val['target']), 64):
        b = to_torch({k: v[s:s + 64] for k, v in val.items()}, args.channels_last)
        preds.append(forward(model, b, args)['predict_motion'].float().numpy())
    model.train()
    pred = np.concatenate(preds).astype(np.float64)
    g = val['guess'].astype(np.float64)
    tgt = val['target'].astype(np.float64)
    t_true, r_true, t_est, r_est = [], [], [], []
    for gi, ti, pi in zip(g, tgt, pred):
        rt, tt = td.compose(gi[:3], gi[3:], ti[:3], ti[3:])
        re, te = td.compose(gi[:3], gi[3:], pi[:3], pi[3:])
        r_true.append(rt), t_true.append(tt), r_est.append(re), t_est.append(te)
    t_true, t_est = np.asarray(t_true), np.asarray(t_est)
    et = np.linalg.norm(t_est - t_true, axis=1)
    eg = np.linalg.norm(g[:, 3:] - t_true, axis=1)
    er = rotation_error_deg(r_est, r_true)
    egr = rotation_error_deg(g[:, :3], r_true)
    return dict(val_t_err=float(et.mean()), val_t_med=float(np.median(et)), val_r_err=float(er.mean()),
                val_r_med=float(np.median(er)), guess_t_err=float(eg.mean()), guess_r_err=float(egr.mean()))


def rpe_drift(est_w2c, gt_w2c, delta=30):
    """TUM RPE translational RMSE for a fixed delta of 1 s at 30 Hz (m/s), docs/design.md 10.1."""
    def c2w(T):
        M = np.eye(4)
        M[:3, :3] = T[:3, :3].T
        M[:3, 3] = -T[:3, :3].T @ T[:3, 3]
        return M
    P = [c2w(T) for T in est_w2c]
    Q = [c2w(T) for T in gt_w2c]
    n = len(P)
    errs = []
    for i in range(n):
        j = i + delta
        if j >= n - 1:
            break
        E = np.linalg.inv(np.linalg.inv(P[j]) @ P[i]) @ (np.linalg.inv(Q[j]) @ Q[i])
        errs.append(np.linalg.norm(E[:3, 3]))
    return float(math.sqrt(np.mean(np.square(errs)))) if errs else float('nan')


@torch.no_grad()
def track_sequence(dp, models, data, args, key_dist=0.15, key_angle=6.0):
    """Frame-to-frame tracking (6.3/6.4) of the selection frames with the given levels {level: model}
    (one pass per frame, GT-depth keyframes at the estimated pose). Returns the RPE drift (m/s) and that of
    the identity (no motion)."""
    k = td.canonical_intrinsics(dp)
    rgb, inv, gt = data['rgb'], data['inv_depth'], data['w2c']
    for m in models.values():
        m.eval()
    est = [gt[0].copy()]
    key = 0
    Tk = gt[0].copy()
    for f in range(1, len(rgb)):
        Tg = est[-1]
        R, t = td.relative_pose(Tk[:3, :3], Tk[:3, 3], Tg[:3, :3], Tg[:3, 3])
        r, t = td.log_rot(R).astype(np.float32), t.astype(np.float32)
        for level in sorted(models):
            fi, di = dp.geometry.build_tracking_input(rgb[key], inv[key], rgb[f], k, r, t, level)
            b = dict(flow_input=torch.from_numpy(np.asarray(fi)).permute(0, 3, 1, 2),
                     depth_input=torch.from_numpy(np.asarray(di)).permute(0, 3, 1, 2))
            if not args.channels_last:
                b = {kk: v.contiguous() for kk, v in b.items()}
            d = forward(models[level], b, args)['predict_motion'].float().numpy()[0]
            r, t = dp.geometry.compose_increment(r, t, d[:3].astype(np.float32), d[3:].astype(np.float32))
            r, t = np.asarray(r, np.float32), np.asarray(t, np.float32)
        Rn = td.rot(r.astype(np.float64)) @ Tk[:3, :3]
        tn = t.astype(np.float64) + td.rot(r.astype(np.float64)) @ Tk[:3, 3]
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Rn, tn
        est.append(T)
        ck, cn = -Tk[:3, :3].T @ Tk[:3, 3], -Rn.T @ tn
        cosang = float(np.clip(np.dot(Tk[2, :3], Rn[2, :]), 0.0, 1.0))
        if np.linalg.norm(ck - cn) > key_dist or math.degrees(math.acos(cosang)) > key_angle:
            key, Tk = f, T.copy()
    for m in models.values():
        m.train()
    ident = [gt[0]] * len(gt)
    return rpe_drift(est, gt), rpe_drift(ident, gt)


# ---------------------------------------------------------------------------------------------------------
# Checkpoints, exports, logs
# ---------------------------------------------------------------------------------------------------------

def atomic_torch_save(obj, path):
    """A checkpoint that is the old one or the whole new one, whenever the run is killed (or
    the power goes): written beside it, flushed to the device, renamed over it."""
    tmp = path + '.tmp'
    with open(tmp, 'wb') as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def export_fp16(model, path, info):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    v = {k: a.astype(np.float16) for k, a in tf_variables(model).items()}
    tmp = path + '.tmp.npz'
    np.savez(tmp, **v)
    os.replace(tmp, path)
    with open(os.path.splitext(path)[0] + '.json', 'w') as f:
        json.dump(info, f, indent=1, sort_keys=True)


def best_drift(npz_path):
    """Validation drift recorded beside a best-so-far export (inf if none)."""
    try:
        with open(os.path.splitext(npz_path)[0] + '.json') as f:
            return float(json.load(f)['validation']['drift'])
    except (OSError, KeyError, ValueError):
        return float('inf')


def plot_curves(out_dir, train_csv, val_csv):
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except Exception:
        return
    def read(p):
        if not os.path.exists(p):
            return {}
        with open(p) as f:
            rows = list(csv.DictReader(f))
        return {k: np.asarray([float(r[k]) for r in rows]) for k in (rows[0].keys() if rows else [])}
    tr, va = read(train_csv), read(val_csv)
    if not tr:
        return
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    def ema(x, a=0.05):
        y, s = np.empty_like(x), x[0]
        for i, v in enumerate(x):
            s = (1 - a) * s + a * v
            y[i] = s
        return y
    for key in ('loss', 'motion', 'flow3', 'flow0'):
        ax[0].plot(tr['step'], ema(tr[key]), label=key)
    ax[0].set_yscale('log'); ax[0].set_xlabel('step'); ax[0].set_title('training losses (EMA)'); ax[0].legend()
    ax[1].plot(tr['step'], ema(tr['t_err']), label='train |dt err| (m)')
    ax[1].plot(tr['step'], ema(tr['r_err']), label='train |dr err| (rad)')
    if va:
        ax[1].plot(va['step'], va['val_t_err'], 'o-', label='val t err (m)')
        ax[1].plot(va['step'], va['guess_t_err'], 'k--', label='val guess t err (m)')
    ax[1].set_yscale('log'); ax[1].set_xlabel('step'); ax[1].legend(); ax[1].set_title('motion errors')
    if va:
        ax[2].plot(va['step'], va['val_r_err'], 'o-', label='val rot err (deg)')
        ax[2].plot(va['step'], va['guess_r_err'], 'k--', label='val guess rot err (deg)')
        if 'drift' in va:
            ax2 = ax[2].twinx()
            ax2.plot(va['step'], va['drift'], 'rs-', label='drift 400-499 (m/s)')
            ax2.set_ylabel('RPE drift m/s', color='r')
        ax[2].legend(loc='upper right'); ax[2].set_xlabel('step'); ax[2].set_title('validation (7-Scenes 400-499)')
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'loss.png'), dpi=80)
    plt.close(fig)


def append_csv(path, row):
    new = not os.path.exists(path)
    with open(path, 'a', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(row.keys()))
        if new:
            w.writeheader()
        w.writerow(row)


# ---------------------------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------------------------

def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--level', type=int, required=True, choices=(1, 2, 3))
    ap.add_argument('--width', type=float, default=0.5)
    ap.add_argument('--steps', type=int, required=True)
    ap.add_argument('--batch', type=int, default=32)
    ap.add_argument('--out', required=True)
    ap.add_argument('--resume', action='store_true')
    ap.add_argument('--init-from', default=None, help='.npz (TF names, fp16 or fp32) to initialise the weights')
    ap.add_argument('--transfer-from', default=None,
                    help='.npz of a lower level (e.g. tracking1.npz): initialise every layer whose shape matches '
                         '(all but motion_fc1, whose input size depends on the resolution) from it')
    ap.add_argument('--prev-levels', default=None,
                    help='.npz with the lower levels (for the tracking-drift validation of levels 2 and 3)')
    ap.add_argument('--lr', type=float, default=2e-4)
    ap.add_argument('--cycles', type=int, default=3)
    ap.add_argument('--warmup', type=int, default=300)
    ap.add_argument('--alpha', type=float, default=2.0)
    ap.add_argument('--noise-scale-max', type=float, default=None,
                    help='upper end of the per-sample guess-noise scale (default: tracking_data.GUESS_NOISE); '
                         'lower values train on the small residuals that sequence tracking sees')
    ap.add_argument('--w-motion', type=float, default=1.0)
    ap.add_argument('--w-flow', type=float, default=1.0)
    ap.add_argument('--w-unc', type=float, default=0.01)
    ap.add_argument('--unc-start', type=int, default=2000)
    ap.add_argument('--clip', type=float, default=10.0)
    ap.add_argument('--real-fraction', type=float, default=0.25)
    ap.add_argument('--cache', default=td.DEFAULT_CACHE)
    ap.add_argument('--sensors', default='',
                    help='comma-separated depth sensor models of the synthetic cache (exact, structured-light, '
                         'tof, active-stereo; default: the Kinect-like mix of the earlier runs)')
    ap.add_argument('--motions', default='',
                    help='comma-separated motion profiles of the synthetic cache (%s)' % ', '.join(td.MOTIONS))
    ap.add_argument('--synth-scenes', type=int, default=240, help='synthetic sequences in the cache')
    ap.add_argument('--synth-frames', type=int, default=40, help='frames per synthetic sequence')
    ap.add_argument('--synth-seed', type=int, default=1, help='seed of the synthetic cache')
    ap.add_argument('--render-workers', type=int, default=2, help='processes that render the cache')
    ap.add_argument('--workers', type=int, default=1)
    ap.add_argument('--threads', type=int, default=2)
    ap.add_argument('--bf16', type=int, default=0,
                    help='bf16 autocast (measured only +5%% at level 1; it fails in deeptam_nets.TrackingLevel '
                         'because torch.eye has no bf16 on CPU in torch 1.13 (predict_motion_sigma))')
    ap.add_argument('--channels-last', type=int, default=1)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--log-every', type=int, default=50)
    ap.add_argument('--val-every', type=int, default=1000)
    ap.add_argument('--ckpt-minutes', type=float, default=5.0)
    ap.add_argument('--milestone-every', type=int, default=10000)
    ap.add_argument('--run-name', default=None, help='models/_training/<run>/ (default: basename of --out)')
    ap.add_argument('--no-drift', action='store_true')
    ap.add_argument('--validate-only', action='store_true',
                    help='load --out/checkpoint.pt (or --init-from), print the validation, change nothing')
    ap.add_argument('--bench', type=int, default=0, help='only time N training steps on one fixed batch')
    return ap.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)
    if not (args.validate_only or args.bench):
        with open(os.path.join(args.out, 'pid'), 'w') as f:     # for kill -TERM (docs/training.md)
            f.write('%d\n' % os.getpid())
    run = args.run_name or os.path.basename(os.path.normpath(args.out))
    milestone_path = os.path.join(ROOT, 'models', '_training', run, 'tracking%d.npz' % args.level)
    best_path = os.path.join(ROOT, 'models', '_training', run, 'best', 'tracking%d.npz' % args.level)
    ckpt_path = os.path.join(args.out, 'checkpoint.pt')
    train_csv, val_csv = os.path.join(args.out, 'train.csv'), os.path.join(args.out, 'val.csv')
    log_f = open(os.devnull if args.validate_only else os.path.join(args.out, 'train.log'), 'a')

    def log(msg):
        line = '%s %s' % (time.strftime('%H:%M:%S'), msg)
        print(line, flush=True)
        log_f.write(line + '\n')
        log_f.flush()

    dp = td.import_deeptam_py()
    torch.manual_seed(args.seed)
    model = TrackingLevel(args.level, args.width)
    if args.init_from:
        load_npz(model, args.init_from, allow_unknown=True)
        log('initialised from %s' % args.init_from)
    elif args.transfer_from:
        n, skipped = transfer_lower_level(model, args.level, args.transfer_from)
        log('transferred %d layers from %s (kept random: %s)' % (n, args.transfer_from, ', '.join(skipped)))
    if args.channels_last:
        model = model.to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    step = 0
    if (args.resume or args.validate_only) and os.path.exists(ckpt_path):
        ck = torch.load(ckpt_path)
        model.load_state_dict(ck['model'])
        opt.load_state_dict(ck['optimizer'])
        step = ck['step']
        log('resumed from %s at step %d' % (ckpt_path, step))
    elif args.resume:
        log('no checkpoint at %s: starting from scratch' % ckpt_path)
    if not args.validate_only:
        with open(os.path.join(args.out, 'args.json'), 'w') as f:
            json.dump(vars(args), f, indent=1)

    if args.validate_only:
        val_data = td.load_7scenes('select', dp=dp, cache_dir=args.cache)
        val_store = td.seven_scenes_store(args.level, 'select', args.cache, dp=dp, data=val_data)
        r = dict(step=step)
        r.update(evaluate_pairs(model, make_val_set(dp, args.level, val_store), args))
        if not args.no_drift:
            models = {}
            if args.level > 1 and args.prev_levels:
                for l in range(1, args.level):
                    m = TrackingLevel(l, args.width)
                    load_npz(m, args.prev_levels, allow_unknown=True)
                    models[l] = m.to(memory_format=torch.channels_last) if args.channels_last else m
            models[args.level] = model
            r['drift'], r['drift_identity'] = track_sequence(dp, models, val_data, args)
        print(json.dumps(r))
        return
    meta = td.build_synthetic_cache(args.cache, scenes=args.synth_scenes, frames=args.synth_frames,
                                    seed=args.synth_seed,
                                    workers=args.render_workers, log=log,
                                    sensors=td.name_list(args.sensors), motions=td.name_list(args.motions))
    noise = dict(td.GUESS_NOISE[args.level])
    if args.noise_scale_max is not None:
        noise['scale_max'] = max(noise['scale_min'], args.noise_scale_max)
    kw = dict(level=args.level, batch=args.batch, cache_dir=args.cache, real_fraction=args.real_fraction,
              noise=noise)
    if args.bench:
        it = td.TrackingBatches(seed=args.seed, dp=dp, **kw)
        b = to_torch(next(it), args.channels_last)
        t0 = None
        for s in range(args.bench + 3):
            if s == 3:
                t0 = time.time()
            out = forward(model, b, args)
            loss, _ = compute_losses(out, b, args, 10 ** 9)
            opt.zero_grad()
            loss.backward()
            opt.step()
        dt = (time.time() - t0) / args.bench
        log('bench level %d width %g batch %d bf16 %d channels_last %d: %.4f s/sample' % (
            args.level, args.width, args.batch, args.bf16, args.channels_last, dt / args.batch))
        return
    batches = td.BackgroundBatches(workers=args.workers, seed=args.seed + step, **kw)

    # validation data: selection split only
    val_data = td.load_7scenes('select', dp=dp, cache_dir=args.cache)
    val_store = td.seven_scenes_store(args.level, 'select', args.cache, dp=dp, data=val_data)
    val = make_val_set(dp, args.level, val_store)
    models_for_drift = {}
    if not args.no_drift:
        if args.level > 1:
            if args.prev_levels:
                for l in range(1, args.level):
                    m = TrackingLevel(l, args.width)
                    load_npz(m, args.prev_levels, allow_unknown=True)
                    models_for_drift[l] = m.to(memory_format=torch.channels_last) if args.channels_last else m
            else:
                log('no --prev-levels: drift validation runs this level alone')
        models_for_drift[args.level] = model

    last_val = {'r': None}

    def validate():
        t0 = time.time()
        r = dict(step=step)
        r.update(evaluate_pairs(model, val, args))
        if models_for_drift:
            r['drift'], r['drift_identity'] = track_sequence(dp, models_for_drift, val_data, args)
        r['seconds'] = time.time() - t0
        append_csv(val_csv, r)
        last_val['r'] = r
        log('validation step %d: ' % step + ' '.join('%s=%.4g' % kv for kv in r.items() if kv[0] != 'step'))
        # Model selection (selection split only): keep the weights with the lowest drift seen so far.
        if 'drift' in r and step > 0 and r['drift'] < best_drift(best_path):
            export_fp16(model, best_path, dict(step=step, args=vars(args), validation=r, selected_by='drift'))
            log('best drift so far: %.4f m/s at step %d -> %s' % (r['drift'], step, best_path))
        return r

    def save(final=False):
        atomic_torch_save(dict(model=model.state_dict(), optimizer=opt.state_dict(), step=step,
                               args=vars(args)), ckpt_path)
        export_npz(model, os.path.join(args.out, 'tracking%d.npz' % args.level))

    stop = {'flag': False}

    def on_signal(sig, frame):
        stop['flag'] = True
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    log('level %d width %g batch %d steps %d (from %d), params %d, synthetic %d pairs, noise %s' % (
        args.level, args.width, args.batch, args.steps, step, sum(p.numel() for p in model.parameters()),
        sum(len(p) for p in meta['pairs']), noise))
    if step == 0:
        validate()
    cycle_end_steps = set(sgdr_cycle_ends(args.steps, args.cycles))
    last_ckpt = time.time()
    acc, n_acc, t_log, wait = {}, 0, time.time(), 0.0
    while step < args.steps and not stop['flag']:
        for g in opt.param_groups:
            g['lr'] = args.lr * sgdr_factor(step, args.steps, args.cycles, args.warmup)
        tw = time.time()
        b = to_torch(next(batches), args.channels_last)
        wait += time.time() - tw
        out = forward(model, b, args)
        loss, parts = compute_losses(out, b, args, step)
        if not math.isfinite(parts['loss']):
            log('non-finite loss at step %d, batch skipped: %s' % (step, parts))
            opt.zero_grad()
            step += 1
            continue
        opt.zero_grad()
        loss.backward()
        if args.clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip)
        opt.step()
        step += 1
        for k_, v in parts.items():
            acc[k_] = acc.get(k_, 0.0) + v
        n_acc += 1
        if step % args.log_every == 0:
            dt = time.time() - t_log
            row = dict(step=step, time=time.time(), lr=opt.param_groups[0]['lr'])
            row.update({k_: v / n_acc for k_, v in acc.items()})
            row['samples_per_s'] = n_acc * args.batch / dt
            row['data_wait'] = wait / dt
            append_csv(train_csv, row)
            log('step %d lr %.2e loss %.4f motion %.4f flow3 %.4f flow0 %.4f unc %.3f r_err %.4f t_err %.4f '
                '%.1f samples/s (data wait %.0f%%)' % (step, row['lr'], row['loss'], row['motion'], row['flow3'],
                                                       row['flow0'], row['unc'], row['r_err'], row['t_err'],
                                                       row['samples_per_s'], 100 * row['data_wait']))
            acc, n_acc, t_log, wait = {}, 0, time.time(), 0.0
        if step % args.val_every == 0:
            validate()
            plot_curves(args.out, train_csv, val_csv)
        if time.time() - last_ckpt > 60 * args.ckpt_minutes:
            save()
            last_ckpt = time.time()
            log('checkpoint step %d -> %s' % (step, ckpt_path))
        if step % args.milestone_every == 0 or step in cycle_end_steps:
            save()
            export_fp16(model, milestone_path, dict(step=step, level=args.level, width=args.width,
                                                    run=run, args=vars(args)))
            log('milestone fp16 export -> %s' % milestone_path)
    save()
    if step >= args.steps:
        r = last_val['r'] if last_val['r'] is not None and last_val['r']['step'] == step else validate()
        plot_curves(args.out, train_csv, val_csv)
        export_fp16(model, milestone_path, dict(step=step, level=args.level, width=args.width, run=run,
                                                args=vars(args), final=True, validation=r))
        log('done: %d steps; fp16 weights -> %s' % (step, milestone_path))
    else:
        log('stopped at step %d (checkpoint saved; --resume continues)' % step)
    batches.close()


if __name__ == '__main__':
    main()
