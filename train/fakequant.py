"""Fake quantization for the PyTorch twins: the normative int8 arithmetic of lib/kernels/requant.h and
quant/quantize.cc (docs/quantization.md sections 2, 3 and 7), reproduced exactly.

Given a twin layer (Conv2dTF, Deconv2dTF, DenseTF of deeptam_nets) and the activation parameters of its input
(s_in, zp_in: per tensor or per input channel) and output (s_out, zp_out, float32 as the .dtq stores them):

  quantize_layer()  the offline tables, as quant/quantize.cc computes them: int8 weights per output channel
                    (s_w = max|w'| / 127 in double, rounded to float32, w' = w * s_in[c] when the input is
                    per channel; values rounded half away from zero, clamped to [-127, 127]), int32 bias
                    (round half even of b / (s_in s_w), s_w grown when it would exceed 2^30), requant table
                    [Cout, 4] from M = s_in s_w / s_out and alpha * M (quantize_multiplier: frexp, mult =
                    round(f 2^31) half away, mult == 2^31 -> 2^30 and shift + 1, shift < -31 -> dead channel)
  layer_int8()      the int8 kernel: acc = bias + sum w * (q - zp_in) in exact integers (float64 convolution of
                    integers, exact below 2^53), padded taps contribute 0, then requant_s8_act: one rounding,
                    half toward +infinity, (acc * mult + 2^(total-1)) >> total with total = 31 - shift, the
                    pair chosen by the sign of acc (fused leaky ReLU), + zp_out, clamped
  quantize_input()  the quantize op: float32 division, ties to even, clamp (section 6)
  FakeQuantLayer    a twin layer wrapped for quantization-aware training: forward = the exact int8 result,
                    dequantized; backward = the float layer's gradient (straight-through)

train/tests/test_fakequant.py checks all of it bit for bit against the C++ quantizer and int8 executor
(deeptam_py.quant.int8_trace) on the golden fixtures.
"""

import math

import numpy as np
import torch
import torch.nn.functional as F

from . import deeptam_nets as D

RELU_NONE, RELU, LEAKY = 'none', 'relu', 'leaky_relu'


def lround(x):
    """std::lround of float64 values (half away from zero), exact: trunc plus the exact fractional part."""
    x = np.asarray(x, dtype=np.float64)
    t = np.trunc(x)
    frac = x - t                                    # exact in float64
    return (t + np.where(np.abs(frac) >= 0.5, np.sign(x), 0.0)).astype(np.int64)


def quantize_multiplier(real):
    """quant/multiplier.cc: real = mult * 2^(shift - 31); (0, 0) for 0 and for real < 2^-32 (dead)."""
    real = float(real)
    if not (real >= 0.0) or not math.isfinite(real):
        raise ValueError('multiplier %r' % real)
    if real == 0.0:
        return 0, 0
    f, e = math.frexp(real)
    m = int(lround(f * 2147483648.0))
    if m == 1 << 31:
        m >>= 1
        e += 1
    if e > 30:
        raise ValueError('multiplier %r >= 2^30' % real)
    if e < -31:
        return 0, 0
    return m, e


def requant_channel(m, alpha):
    mp, sp = quantize_multiplier(m)
    mn, sn = quantize_multiplier(m * alpha)
    return mp, sp, mn, sn


def activation_params(lo, hi):
    """quant/quantize.cc activation_params: float32 scale, zero point for the range widened to contain 0."""
    lo, hi = min(float(lo), 0.0), max(float(hi), 0.0)
    s = (hi - lo) / 255.0
    if not (s > 0.0) or not math.isfinite(s):
        s = 1.0 / 1048576.0
    sf = np.float32(s)
    z = -128.0 - lo / float(sf)
    return sf, int(min(127.0, max(-128.0, float(np.rint(z)))))


def core_neuron_order(layer, hypotheses=64):
    """The .dtq order of a layer's output channels as twin indices, or None when they are the same. The C++
    builder stores the hypothesis dense layer (motion_fc1) hypothesis-major: core neuron j*V + c = twin neuron
    c*64 + j, V = Nout / 64 (quant/deeptam_graphs.h graph_layout::dense_tf_to_fc)."""
    if layer.op != 'dense' or not layer.tf_name.endswith('motion_fc1'):
        return None
    v = layer.cout // hypotheses
    k = np.arange(layer.cout)
    return (k % v) * hypotheses + k // v


def layer_weights_ohwi(layer):
    """The twin's float32 kernel in the .dtq layout: conv/deconv OHWI [Cout, kh, kw, Cin], dense [Nout, Nin]."""
    w = layer.weight.detach().to(torch.float32).numpy()
    if layer.op == 'conv':
        return np.ascontiguousarray(w.transpose(0, 2, 3, 1))        # [O, I, kh, kw] -> OHWI
    if layer.op == 'deconv':
        return np.ascontiguousarray(w.transpose(1, 2, 3, 0))        # [I, O, kh, kw] -> OHWI
    return np.ascontiguousarray(w)                                  # [Nout, Nin]


def quantize_layer(layer, s_in, s_out, alpha=None):
    """The offline tables of one layer (see the module doc). s_in: float32 array of 1 (per tensor) or Cin (per
    channel) scales; s_out: float32; alpha: the leak (None: D.LEAK as float32 when the layer has lrelu, else 1).
    Returns dict(weights int8 (OHWI / [Nout, Nin]), weight_scale float32 [Cout], bias int32 [Cout],
    requant int32 [Cout, 4], clamped_bias int)."""
    w = layer_weights_ohwi(layer).astype(np.float64)
    b = layer.bias.detach().to(torch.float32).numpy().astype(np.float64)
    s_in = np.asarray(s_in, dtype=np.float32).astype(np.float64).reshape(-1)
    if alpha is None:
        alpha = float(np.float32(D.LEAK)) if layer.act == 'lrelu' else 1.0
    cout = w.shape[0]
    cin = w.shape[-1]
    per_channel = s_in.size > 1
    if per_channel:
        if layer.op == 'dense' or s_in.size != cin:
            raise ValueError('per-channel input scales need a conv layer with Cin = %d' % s_in.size)
        w = w * s_in                                 # fold s_in[c] (last axis = input channel)
    flat = w.reshape(cout, -1)
    amax = np.abs(flat).max(axis=1)
    s_acc_in = 1.0 if per_channel else float(s_in[0])
    sw = np.maximum(amax / 127.0, np.abs(b) / (s_acc_in * 1073741824.0))
    clamped = int(np.sum(sw > amax / 127.0))
    sw = np.where(sw > 0.0, sw, 1.0)
    swf = sw.astype(np.float32)
    s_acc = s_acc_in * swf.astype(np.float64)
    wq = np.clip(lround(flat / swf.astype(np.float64)[:, None]), -127, 127).astype(np.int8).reshape(w.shape)
    bq = lround(np.rint(b / s_acc)).astype(np.int32)
    rq = np.array([requant_channel(float(s_acc[o]) / float(np.float32(s_out)), alpha) for o in range(cout)],
                  dtype=np.int64).astype(np.int32)
    return dict(weights=wq, weight_scale=swf, bias=bq, requant=rq, clamped_bias=clamped)


def requant(acc, rq, zp_out, qmin=-128, qmax=127):
    """requant_s8_act on int64 accumulators acc [..., C] (channel last) with the table rq [C, 4]."""
    rq = torch.as_tensor(np.asarray(rq, dtype=np.int64))
    pos = acc >= 0
    mult = torch.where(pos, rq[:, 0], rq[:, 2])
    shift = torch.where(pos, rq[:, 1], rq[:, 3])
    total = 31 - shift
    v = (acc * mult + torch.bitwise_left_shift(torch.ones_like(total), total - 1)) >> total
    return torch.clamp(v + int(zp_out), qmin, qmax).to(torch.int8)


def _zp_tensor(zp_in, channels):
    zp = torch.as_tensor(np.asarray(zp_in, dtype=np.int64)).reshape(-1)
    return zp.expand(channels) if zp.numel() == 1 else zp


def layer_int8(layer, q_in, zp_in, tables, zp_out, activation=None):
    """The int8 kernel of a twin layer on input codes q_in (NCHW integer tensor; dense: [N, C, H, W] or [N, K]),
    in the twin's geometry (SAME pads / deconv crops / channel-major flatten). Returns int8 codes, NCHW
    ([N, Nout] for dense)."""
    if activation is None:
        activation = LEAKY if layer.act == 'lrelu' else RELU_NONE
    qmin = int(zp_out) if activation == RELU else -128
    wq = torch.as_tensor(tables['weights'].astype(np.float64))
    bias = torch.as_tensor(tables['bias'].astype(np.int64))
    x = q_in.to(torch.int64)
    if layer.op == 'dense':
        x = x.reshape(x.shape[0], -1)
        zp = _zp_tensor(zp_in, 1)[0]
        acc = torch.round(F.linear((x - zp).to(torch.float64), wq)).to(torch.int64) + bias
        return requant(acc, tables['requant'], zp_out, qmin, 127)
    zp = _zp_tensor(zp_in, x.shape[1]).view(1, -1, 1, 1)
    xc = (x - zp).to(torch.float64)                   # real 0 = code zp: padding with 0 skips the tap
    if layer.op == 'conv':
        pt, pb, pl, pr = layer.pads(x.shape[2], x.shape[3])
        xc = F.pad(xc, (pl, pr, pt, pb))
        acc = F.conv2d(xc, wq.permute(0, 3, 1, 2), None, layer.stride)
    else:
        ct, cb, cl, cr = layer.crops(x.shape[2], x.shape[3])
        acc = F.conv_transpose2d(xc, wq.permute(3, 0, 1, 2), None, layer.stride)
        acc = acc[:, :, ct:acc.shape[2] - cb, cl:acc.shape[3] - cr]
    acc = torch.round(acc).to(torch.int64) + bias.view(1, -1, 1, 1)
    out = requant(acc.permute(0, 2, 3, 1), tables['requant'], zp_out, qmin, 127)
    return out.permute(0, 3, 1, 2).contiguous()


def quantize_input(x, scale, zero_point):
    """quantize_s8 from float32: clamp(zp + nearbyint(x / s)) with float32 division, ties to even, NaN -> zp.
    x NCHW; scale / zero_point per tensor or per channel (dim 1)."""
    x = x.to(torch.float32)
    s = torch.as_tensor(np.asarray(scale, dtype=np.float32)).reshape(-1)
    z = torch.as_tensor(np.asarray(zero_point, dtype=np.int64)).reshape(-1)
    shape = (1, -1) + (1,) * (x.dim() - 2) if s.numel() > 1 else (1,) * x.dim()
    q = torch.round(x / s.view(shape)).to(torch.int64)
    q = torch.where(torch.isnan(x), torch.zeros_like(q), q) + z.view(shape)
    return torch.clamp(q, -128, 127).to(torch.int8)


def dequantize(q, scale, zero_point):
    """dequantize_s8: s * (float)(q - zp), float32, per tensor or per channel (dim 1)."""
    s = torch.as_tensor(np.asarray(scale, dtype=np.float32)).reshape(-1)
    z = torch.as_tensor(np.asarray(zero_point, dtype=np.int64)).reshape(-1)
    shape = (1, -1) + (1,) * (q.dim() - 2) if s.numel() > 1 else (1,) * q.dim()
    return s.view(shape) * (q.to(torch.int64) - z.view(shape)).to(torch.float32)


class FakeQuantLayer(torch.nn.Module):
    """A twin layer with fixed activation parameters: forward returns the exact int8 result, dequantized; the
    gradient is the float layer's (straight-through), so the tables follow the weights during training."""

    def __init__(self, layer, in_scale, in_zero_point, out_scale, out_zero_point):
        super().__init__()
        self.layer = layer
        self.in_scale, self.in_zp = in_scale, in_zero_point
        self.out_scale, self.out_zp = np.float32(out_scale), int(out_zero_point)

    def forward(self, x):
        y = self.layer(x)
        with torch.no_grad():
            tables = quantize_layer(self.layer, self.in_scale, self.out_scale)
            q = layer_int8(self.layer, quantize_input(x.detach(), self.in_scale, self.in_zp), self.in_zp,
                           tables, self.out_zp)
            yq = dequantize(q, self.out_scale, self.out_zp).to(y.dtype)
        return y + (yq - y).detach()
