"""PyTorch twins of the four DeepTAM networks (tracking level, mapping FB, NB, refinement).

Specification: docs/design.md (section numbers below refer to it).
Runtime: Debian's python3-torch (1.13, CPU) under /usr/bin/python3; no other dependency than numpy.

Conventions
-----------
* Tensors are NCHW inside PyTorch, exactly as in the original (channels_first) TensorFlow graph.
* Every parameterized layer carries its original TensorFlow variable scope (``tf_name``), e.g.
  ``net_F1/flowdepth/conv0y``; the checkpoint variables are ``<tf_name>/kernel`` and ``<tf_name>/bias``.
* TF layouts on export/import: conv ``[kh, kw, Cin, Cout]``, transposed conv ``[4, 4, Cout, Cin]``,
  dense ``[Nin, Nout]`` (row index = channel-major flatten of the NCHW feature map, section 3.6).
  PyTorch layouts inside: conv ``[Cout, Cin, kh, kw]``, transposed conv ``[Cin, Cout, 4, 4]``,
  dense ``[Nout, Nin]``.
* TF SAME padding: ``out = ceil(in/s)``, ``p_total = max((out-1)*s + k - in, 0)``, ``p_before = p_total//2``,
  the extra row/column goes to the bottom/right (section 3.1). VALID for the motion convolutions.
* Transposed conv k4 s2 SAME = full scatter then crop ``p_total//2`` at the top/left and the rest at the
  bottom/right so that ``out = 2*in`` (section 3.3; for k4 s2 the crop is 1,1).
* Activation: leaky ReLU, slope 0.1, after every layer except the prediction heads (section 3.7).

Width multiplier and labels
---------------------------
``scaled_channels(c, width) = max(1, floor(c*width + 0.5))`` (round half up) is applied to every *hidden*
channel count (conv / deconv outputs, the intermediate channels of separable pairs, the 24-channel head
convs, the motion ``conv7`` 16 channels). Not scaled: network input channels (14 and 2 for tracking, 3+L for
FB/NB, 1+3+L for refine), head outputs (4 flow channels, 6 motion values, 1 depth channel), the 64
hypotheses. As in the reference code, the values per hypothesis are ``V = (C5*H5*W5) // 64`` where
``C5 x H5 x W5`` is the ``motion_conv5`` output, and ``motion_fc1`` maps ``C5*H5*W5 -> 64*V``.
``labels`` (L, default 32) sets the cost-volume channels: the FB/NB/refine inputs, the input of the dead
NB ``cv_encoder/conv0``, and the NB ``decoder/refine1/costvolume`` pair, whose two convs both have L
outputs (soft-argmin over the L labels). The FB ``refine1/costvolume`` pair is a hidden layer (32 scaled by
the width), independent of L.

Public API
----------
``TrackingLevel(level, width=1.0, resolution=None)``, ``MappingFB(width, labels, resolution)``,
``MappingNB(...)``, ``MappingRefine(...)``, ``TrackingStack(width)`` (the three levels, for a full tracker
checkpoint), ``tf_variables``, ``load_tf_variables``, ``export_npz``, ``load_npz``, ``layer_table``,
``summarize``, helpers ``tf_same_pads``, ``tf_valid_out``, ``tf_deconv_same``, ``scaled_channels``,
``fb_labels``, ``nb_labels``.
"""

import copy
import math
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

LEAK = 0.1
NUM_HYPOTHESES = 64
MOTION_SCALE = 0.1
FLOW_SCALE = 0.01
SIGMA_EPSILON = 0.1
FB_DEPTH_MIN = 0.01
FB_DEPTH_MAX = 2.5


# ---------------------------------------------------------------------------------------------------------
# TF semantics helpers
# ---------------------------------------------------------------------------------------------------------

def scaled_channels(c, width):
    """Hidden channel count at a width multiplier: max(1, floor(c*width + 0.5)) (round half up)."""
    return max(1, int(math.floor(c * width + 0.5)))


def tf_same_pads(size, k, s):
    """TF SAME padding along one axis: returns (pad_before, pad_after); extra pad goes after."""
    out = -(-size // s)
    total = max((out - 1) * s + k - size, 0)
    return total // 2, total - total // 2


def tf_same_out(size, s):
    return -(-size // s)


def tf_valid_out(size, k, s):
    """TF VALID output size along one axis."""
    return (size - k) // s + 1


def tf_deconv_same(size, k=4, s=2):
    """TF SAME transposed conv along one axis: returns (out, crop_before, crop_after) of the full scatter."""
    out = size * s
    total = max((size - 1) * s + k - out, 0)
    return out, total // 2, total - total // 2


def conv_transpose_subpixel(x, weight, bias, stride):
    """The full scatter of F.conv_transpose2d(x, weight [Cin, Cout, kh, kw], bias, stride), uncropped, computed
    as one stride-1 convolution and a pixel shuffle (needs kh % sh == kw % sw == 0).

    Output row o = s*q + r gets x[q - m] * W[s*m + r] for m < k/s: a correlation of x, padded by k/s - 1, with
    the phase kernel W[s*(k/s - 1 - j) + r]. The same sums as the scatter in another order; torch 1.13 runs
    conv_transpose2d and its backward outside oneDNN on the CPU, 5-10x slower than this convolution."""
    (sh, sw), (cin, cout, kh, kw) = stride, weight.shape
    mh, mw = kh // sh, kw // sw
    if sh != sw:
        raise ValueError('conv_transpose_subpixel: pixel_shuffle needs equal strides, got %s' % (stride,))
    k = weight.reshape(cin, cout, mh, sh, mw, sw).flip(2, 4)        # [Cin, Cout, j_h, r_h, j_w, r_w]
    k = k.permute(1, 3, 5, 0, 2, 4).reshape(cout * sh * sw, cin, mh, mw)
    b = None if bias is None else bias[:, None].expand(cout, sh * sw).reshape(-1)
    y = F.conv2d(F.pad(x, (mw - 1, mw - 1, mh - 1, mh - 1)), k, b)
    return F.pixel_shuffle(y, sh)


def lrelu(x):
    return F.leaky_relu(x, LEAK)


def crop_concat(tensors):
    """Tracking refine concat (section 3.4): crop all to the minimum H, W keeping the top-left, then concat."""
    h = min(t.shape[2] for t in tensors)
    w = min(t.shape[3] for t in tensors)
    return torch.cat([t[:, :, :h, :w] for t in tensors], dim=1)


def fb_labels(labels=32, shape=None, device=None, dtype=torch.float32):
    """Fixed-band label values linspace(0.01, 2.5, L); broadcast to [N, L, H, W] if shape=(N, H, W)."""
    z = torch.linspace(FB_DEPTH_MIN, FB_DEPTH_MAX, labels, device=device, dtype=dtype)
    if shape is None:
        return z
    n, h, w = shape
    return z.view(1, labels, 1, 1).expand(n, labels, h, w).contiguous()


def nb_labels(d_prev, labels=32):
    """Narrow-band labels D_prev * linspace(0.8, 1.2, L): d_prev [N,1,H,W] -> [N,L,H,W]."""
    lam = torch.linspace(0.8, 1.2, labels, device=d_prev.device, dtype=d_prev.dtype)
    return d_prev * lam.view(1, labels, 1, 1)


# ---------------------------------------------------------------------------------------------------------
# Layers with TF names and TF semantics
# ---------------------------------------------------------------------------------------------------------

class TFLayer(nn.Module):
    """Base of the layers that own one TF kernel/bias pair."""
    op = None

    def __init__(self, tf_name, cin, cout, act, used):
        super().__init__()
        self.tf_name = tf_name
        self.cin = cin
        self.cout = cout
        self.act = act          # 'lrelu' or None
        self.used = used        # False: only computed for training / dead in the graph (section 12)

    def _activate(self, y):
        return lrelu(y) if self.act == 'lrelu' else y

    def tf_kernel(self):
        raise NotImplementedError

    def set_tf_kernel(self, arr):
        raise NotImplementedError

    def reset_parameters(self, generator=None):
        """Variance scaling (scale 2, fan_in) truncated normal, zero bias, as the reference initializer."""
        # TF computes the fan-in of a transposed-conv kernel [4,4,Cout,Cin] as 16*Cout
        fan_in = self.weight[0].numel() if self.op != 'deconv' else self.weight.shape[1] * 16
        std = math.sqrt(2.0 / fan_in)
        with torch.no_grad():
            w = torch.randn(self.weight.shape, generator=generator).clamp_(-2.0, 2.0) * std
            self.weight.copy_(w)
            self.bias.zero_()


class Conv2dTF(TFLayer):
    """tf.layers.conv2d, channels_first, SAME (TF asymmetric) or VALID padding."""
    op = 'conv'

    def __init__(self, tf_name, cin, cout, kernel, stride=(1, 1), padding='SAME', act='lrelu', used=True):
        super().__init__(tf_name, cin, cout, act, used)
        self.kernel = tuple(kernel)
        self.stride = tuple(stride)
        assert padding in ('SAME', 'VALID')
        self.padding = padding
        self.weight = nn.Parameter(torch.empty(cout, cin, *self.kernel))
        self.bias = nn.Parameter(torch.empty(cout))
        self.reset_parameters()

    def pads(self, h, w):
        """(top, bottom, left, right) for an h x w input."""
        if self.padding == 'VALID':
            return (0, 0, 0, 0)
        pt, pb = tf_same_pads(h, self.kernel[0], self.stride[0])
        pl, pr = tf_same_pads(w, self.kernel[1], self.stride[1])
        return (pt, pb, pl, pr)

    def out_size(self, h, w):
        if self.padding == 'VALID':
            return (tf_valid_out(h, self.kernel[0], self.stride[0]), tf_valid_out(w, self.kernel[1], self.stride[1]))
        return (tf_same_out(h, self.stride[0]), tf_same_out(w, self.stride[1]))

    def forward(self, x):
        pt, pb, pl, pr = self.pads(x.shape[2], x.shape[3])
        if pt or pb or pl or pr:
            x = F.pad(x, (pl, pr, pt, pb))
        return self._activate(F.conv2d(x, self.weight, self.bias, self.stride))

    def tf_kernel_from_shape(self):
        return (self.kernel[0], self.kernel[1], self.cin, self.cout)

    def tf_kernel(self):
        return self.weight.detach().permute(2, 3, 1, 0)     # [kh, kw, Cin, Cout]

    def set_tf_kernel(self, arr):
        self.weight.copy_(arr.permute(3, 2, 0, 1))           # -> [Cout, Cin, kh, kw]

    def macs(self, in_hw, out_hw):
        return out_hw[0] * out_hw[1] * self.kernel[0] * self.kernel[1] * self.cin * self.cout


class Deconv2dTF(TFLayer):
    """tf.layers.conv2d_transpose, k4 s2 SAME, channels_first: out = 2*in, full scatter cropped (3.3)."""
    op = 'deconv'

    def __init__(self, tf_name, cin, cout, act='lrelu', used=True, kernel=4, stride=2):
        super().__init__(tf_name, cin, cout, act, used)
        self.kernel = (kernel, kernel)
        self.stride = (stride, stride)
        self.weight = nn.Parameter(torch.empty(cin, cout, kernel, kernel))
        self.bias = nn.Parameter(torch.empty(cout))
        self.reset_parameters()

    def crops(self, h, w):
        """(top, bottom, left, right) rows/columns removed from the full (in-1)*s+k scatter."""
        _, ct, cb = tf_deconv_same(h, self.kernel[0], self.stride[0])
        _, cl, cr = tf_deconv_same(w, self.kernel[1], self.stride[1])
        return (ct, cb, cl, cr)

    def out_size(self, h, w):
        return (h * self.stride[0], w * self.stride[1])

    def forward(self, x):
        ct, cb, cl, cr = self.crops(x.shape[2], x.shape[3])
        if self.kernel[0] % self.stride[0] == 0 and self.kernel[1] % self.stride[1] == 0:
            y = conv_transpose_subpixel(x, self.weight, self.bias, self.stride)
            y = y[:, :, ct:y.shape[2] - cb, cl:y.shape[3] - cr]
        elif ct == cb and cl == cr:
            y = F.conv_transpose2d(x, self.weight, self.bias, self.stride, padding=(ct, cl))
        else:
            y = F.conv_transpose2d(x, self.weight, self.bias, self.stride)
            y = y[:, :, ct:y.shape[2] - cb, cl:y.shape[3] - cr]
        return self._activate(y)

    def tf_kernel_from_shape(self):
        return (self.kernel[0], self.kernel[1], self.cout, self.cin)

    def tf_kernel(self):
        return self.weight.detach().permute(2, 3, 1, 0)     # [4, 4, Cout, Cin]

    def set_tf_kernel(self, arr):
        self.weight.copy_(arr.permute(3, 2, 0, 1))           # -> [Cin, Cout, 4, 4]

    def macs(self, in_hw, out_hw):
        return in_hw[0] * in_hw[1] * self.kernel[0] * self.kernel[1] * self.cin * self.cout


class DenseTF(TFLayer):
    """tf.layers.dense on the channel-major flatten of an NCHW map (section 3.6)."""
    op = 'dense'

    def __init__(self, tf_name, nin, nout, act='lrelu', used=True):
        super().__init__(tf_name, nin, nout, act, used)
        self.weight = nn.Parameter(torch.empty(nout, nin))
        self.bias = nn.Parameter(torch.empty(nout))
        self.reset_parameters()

    def forward(self, x):
        x = x.reshape(x.shape[0], -1)      # NCHW memory order: x[c*H*W + h*W + w]
        return self._activate(F.linear(x, self.weight, self.bias))

    def tf_kernel_from_shape(self):
        return (self.cin, self.cout)

    def tf_kernel(self):
        return self.weight.detach().t()                       # [Nin, Nout]

    def set_tf_kernel(self, arr):
        self.weight.copy_(arr.t())

    def macs(self, in_hw, out_hw):
        return self.cin * self.cout


class Conv2Pair(nn.Module):
    """Separable pair (section 3.2): <name>y (k x 1, stride (s,1)) then <name>x (1 x k, stride (1,s)), lrelu."""

    def __init__(self, tf_name, cin, cy, cout, k, s, padding='SAME', used=True):
        super().__init__()
        self.y = Conv2dTF(tf_name + 'y', cin, cy, (k, 1), (s, 1), padding, 'lrelu', used)
        self.x = Conv2dTF(tf_name + 'x', cy, cout, (1, k), (1, s), padding, 'lrelu', used)
        self.cout = cout

    def forward(self, x):
        return self.x(self.y(x))


class TFNet(nn.Module):
    """Common base: enumeration of TF layers, example inputs, config."""
    scope = ''

    def tf_layers(self):
        """All TF layers in graph (registration) order."""
        return [m for m in self.modules() if isinstance(m, TFLayer)]

    def example_inputs(self, batch=1, device=None, dtype=torch.float32, generator=None):
        raise NotImplementedError

    def input_names(self):
        raise NotImplementedError


# ---------------------------------------------------------------------------------------------------------
# Tracking (section 5)
# ---------------------------------------------------------------------------------------------------------

TRACKING_DEFAULT_RESOLUTION = {1: (80, 60), 2: (160, 120), 3: (320, 240)}
# level: (motion_conv1 k, s), (motion_conv3 k, s)   (section 5.1, code resolution_level 2/1/0)
TRACKING_MOTION_HP = {1: ((3, 2), (3, 2)), 2: ((5, 4), (3, 2)), 3: ((5, 4), (5, 4))}


class TrackingLevel(TFNet):
    """One tracking level: flow block net_F<l>/flowdepth + motion block net_M<l>/motion.

    Parameters: level in (1, 2, 3); width multiplier; resolution (W, H) in pixels, default the level's
    native size (80x60, 160x120, 320x240). The motion_fc1 size depends on the resolution, so the forward
    only accepts inputs of exactly that size.

    forward(flow_input, depth_input, with_aux=True) -> dict
      flow_input  [N, 14, H, W]: section 5.1 step B, non-finite already replaced by 0:
                  img_near RGB, img_far RGB, img_near2 RGB, dep_near, dep_far, current image RGB.
      depth_input [N, 2, H, W]: [dep_near, dep_far] (= flow_input channels 9-10), non-finite -> 0.
      outputs:
        predict_flow3_near/_far [N,2,H/8,W/8]  0.01 * predict_flow3 (training loss)
        predict_flow0_near/_far [N,2,H,W]      0.01 * predict_flow0 (training loss; only if with_aux)
        concat2 [N,132w,...], concat0 [N,56w,H,W]  decoder features
        motion_fc1 [N, 64*V]
        predict_motion_samples [N, 6, 64]     0.1 * motion_predict, per hypothesis j: [:, :, j]
                                              (r_x, r_y, r_z, t_x, t_y, t_z)
        predict_motion [N, 6]                 mean of the 64 hypotheses (the increment)
        predict_rotation [N, 3], predict_translation [N, 3]
        predict_motion_sigma [N, 6, 6]        covariance of the hypotheses + 0.1 I (section 5.4)
    The rendering of the virtual keyframe and the pose composition are geometric ops (C++), not here.
    """

    def __init__(self, level, width=1.0, resolution=None):
        super().__init__()
        if level not in (1, 2, 3):
            raise ValueError('tracking level must be 1, 2 or 3, got %r' % (level,))
        self.level = level
        self.width = float(width)
        self.resolution = tuple(resolution) if resolution is not None else TRACKING_DEFAULT_RESOLUTION[level]
        self.config = dict(level=level, width=self.width, resolution=self.resolution)
        W, H = self.resolution
        c = lambda n: scaled_channels(n, self.width)
        f = 'net_F%d/flowdepth/' % level
        m = 'net_M%d/motion/' % level
        # flow block (section 5.2)
        self.conv0 = Conv2Pair(f + 'conv0', 14, c(24), c(24), 3, 1)
        self.conv0_1 = Conv2Pair(f + 'conv0_1', c(24), c(24), c(24), 3, 1)
        self.conv1 = Conv2Pair(f + 'conv1', c(24), c(24), c(32), 3, 2)
        self.conv1_1 = Conv2Pair(f + 'conv1_1', c(32), c(32), c(32), 3, 1)
        self.conv2 = Conv2Pair(f + 'conv2', c(32), c(48), c(64), 3, 2)
        self.conv2_1 = Conv2Pair(f + 'conv2_1', c(64), c(64), c(64), 3, 1)
        self.conv3 = Conv2Pair(f + 'conv3', c(64), c(96), c(128), 3, 2)
        self.conv3_1 = Conv2Pair(f + 'conv3_1', c(128), c(128), c(128), 3, 1)
        self.predict_flow3_conv1 = Conv2dTF(f + 'predict_flow3/conv1', c(128), c(24), (3, 3))
        self.predict_flow3_conv2 = Conv2dTF(f + 'predict_flow3/conv2', c(24), 4, (3, 3), act=None)
        self.upsample_flow3to2 = Deconv2dTF(f + 'upsample_flow3to2/upconv', 4, 4, act=None)
        self.refine2 = Deconv2dTF(f + 'refine2/upconv', c(128), c(64))
        concat2_ch = c(64) + c(64) + 4
        self.refine1 = Deconv2dTF(f + 'refine1/upconv', concat2_ch, c(48))
        concat1_ch = c(48) + c(32)
        self.refine0 = Deconv2dTF(f + 'refine0/upconv', concat1_ch, c(32))
        concat0_ch = c(32) + c(24)
        self.predict_flow0_conv1 = Conv2dTF(f + 'predict_flow0/conv1', concat0_ch, c(24), (3, 3), used=False)
        self.predict_flow0_conv2 = Conv2dTF(f + 'predict_flow0/conv2', c(24), 4, (3, 3), act=None, used=False)
        # motion block (section 5.1 step D), all VALID
        (k1, s1), (k3, s3) = TRACKING_MOTION_HP[level]
        self.motion_conv1_a = Conv2Pair(m + 'motion_conv1_a', concat0_ch, c(32), c(32), k1, s1, 'VALID')
        self.motion_conv2_a = Conv2Pair(m + 'motion_conv2_a', c(32), c(32), c(32), 3, 1, 'VALID')
        self.motion_conv1_b = Conv2Pair(m + 'motion_conv1_b', 2, c(16), c(16), k1, s1, 'VALID')
        self.motion_conv2_b = Conv2Pair(m + 'motion_conv2_b', c(16), c(16), c(16), 3, 1, 'VALID')
        self.motion_conv3 = Conv2Pair(m + 'motion_conv3', c(32) + c(16), c(96), c(96), k3, s3, 'VALID')
        self.motion_conv4 = Conv2Pair(m + 'motion_conv4', c(96), c(128), c(128), 3, 2, 'VALID')
        self.motion_conv5 = Conv2Pair(m + 'motion_conv5', c(128), c(256), c(256), 3, 2, 'VALID')
        h5, w5 = self._motion_conv5_size(H, W)
        if h5 < 1 or w5 < 1:
            raise ValueError('resolution %dx%d too small for tracking level %d (motion_conv5 would be %dx%d)'
                             % (W, H, level, w5, h5))
        nin = c(256) * h5 * w5
        self.values_per_hypothesis = nin // NUM_HYPOTHESES
        if self.values_per_hypothesis < 1:
            raise ValueError('motion_conv5 output %d values < %d hypotheses' % (nin, NUM_HYPOTHESES))
        V = self.values_per_hypothesis
        self.motion_fc1 = DenseTF(m + 'motion_fc1', nin, V * NUM_HYPOTHESES)
        self.motion_conv6 = Conv2dTF(m + 'motion_conv6', V, V, (1, 1), padding='VALID')
        self.motion_conv7 = Conv2dTF(m + 'motion_conv7', V, c(16), (1, 1), padding='VALID')
        self.motion_predict = Conv2dTF(m + 'motion_predict', c(16), 6, (1, 1), padding='VALID', act=None)

    def _motion_conv5_size(self, H, W):
        (k1, s1), (k3, s3) = TRACKING_MOTION_HP[self.level]
        sizes = []
        for n in (H, W):   # concat0 always has the level size (crops only shrink odd upsampled sizes)
            for k, s in ((k1, s1), (3, 1), (k3, s3), (3, 2), (3, 2)):
                n = tf_valid_out(n, k, s)
            sizes.append(n)
        return tuple(sizes)

    def input_names(self):
        return ('flow_input', 'depth_input')

    def example_inputs(self, batch=1, device=None, dtype=torch.float32, generator=None):
        W, H = self.resolution
        if device is not None and torch.device(device).type == 'meta':
            return (torch.empty(batch, 14, H, W, device=device, dtype=dtype),
                    torch.empty(batch, 2, H, W, device=device, dtype=dtype))
        img = torch.rand(batch, 12, H, W, generator=generator, dtype=dtype) - 0.5
        dep = torch.rand(batch, 2, H, W, generator=generator, dtype=dtype) * 2.4 + 0.1
        holes = torch.rand(batch, 1, H, W, generator=generator) < 0.1
        img[:, 0:9] = img[:, 0:9].masked_fill(holes, 0.0)
        dep = dep.masked_fill(holes, 0.0)
        flow_input = torch.cat([img[:, 0:9], dep, img[:, 9:12]], dim=1)
        return flow_input.to(device), dep.clone().to(device)

    def forward(self, flow_input, depth_input, with_aux=True):
        W, H = self.resolution
        if tuple(flow_input.shape[1:]) != (14, H, W) or tuple(depth_input.shape[1:]) != (2, H, W):
            raise ValueError('TrackingLevel(%d) at %dx%d expects flow_input [N,14,%d,%d] and depth_input '
                             '[N,2,%d,%d], got %s and %s' % (self.level, W, H, H, W, H, W,
                                                             list(flow_input.shape), list(depth_input.shape)))
        out = OrderedDict()
        conv0 = self.conv0(flow_input)
        conv0_1 = self.conv0_1(conv0)
        conv1_1 = self.conv1_1(self.conv1(conv0_1))
        conv2_1 = self.conv2_1(self.conv2(conv1_1))
        conv3_1 = self.conv3_1(self.conv3(conv2_1))
        predict_flow3 = self.predict_flow3_conv2(self.predict_flow3_conv1(conv3_1))
        flow3to2 = self.upsample_flow3to2(predict_flow3)
        # tracking concat order: [upconv, skip, upsampled prediction], top-left crop to the min size (3.4)
        concat2 = crop_concat([self.refine2(conv3_1), conv2_1, flow3to2])
        concat1 = crop_concat([self.refine1(concat2), conv1_1])
        concat0 = crop_concat([self.refine0(concat1), conv0_1])
        out['predict_flow3_near'] = FLOW_SCALE * predict_flow3[:, 0:2]
        out['predict_flow3_far'] = FLOW_SCALE * predict_flow3[:, 2:4]
        if with_aux:
            predict_flow0 = self.predict_flow0_conv2(self.predict_flow0_conv1(concat0))
            out['predict_flow0_near'] = FLOW_SCALE * predict_flow0[:, 0:2]
            out['predict_flow0_far'] = FLOW_SCALE * predict_flow0[:, 2:4]
        out['concat2'] = concat2
        out['concat0'] = concat0
        a = self.motion_conv2_a(self.motion_conv1_a(concat0))
        b = self.motion_conv2_b(self.motion_conv1_b(depth_input))
        motion_conv2 = torch.cat([a, b], dim=1)             # branch a first
        motion_conv5 = self.motion_conv5(self.motion_conv4(self.motion_conv3(motion_conv2)))
        fc1 = self.motion_fc1(motion_conv5)
        out['motion_fc1'] = fc1
        n = fc1.shape[0]
        V = self.values_per_hypothesis
        # [N, 64V] -> NCHW [N, V, 64, 1]: hypothesis j gets the strided f[c*64 + j] (section 5.4)
        h = fc1.reshape(n, V, NUM_HYPOTHESES, 1)
        o = self.motion_predict(self.motion_conv7(self.motion_conv6(h)))
        samples = MOTION_SCALE * o.reshape(n, 6, NUM_HYPOTHESES)
        mean = samples.mean(dim=2, keepdim=True)
        dev = samples - mean
        sigma = torch.matmul(dev, dev.transpose(1, 2)) / NUM_HYPOTHESES
        sigma = sigma + SIGMA_EPSILON * torch.eye(6, dtype=sigma.dtype, device=sigma.device)
        mean = mean.squeeze(2)
        out['predict_motion_samples'] = samples
        out['predict_motion'] = mean
        out['predict_rotation'] = mean[:, 0:3]
        out['predict_translation'] = mean[:, 3:6]
        out['predict_motion_sigma'] = sigma
        return out


class TrackingStack(nn.Module):
    """The three tracking levels together (one tracker checkpoint: net_F1..3, net_M1..3).

    No forward: between the levels the keyframe is re-rendered (geometric op, C++)."""

    def __init__(self, width=1.0):
        super().__init__()
        self.levels = nn.ModuleList([TrackingLevel(l, width) for l in (1, 2, 3)])

    def tf_layers(self):
        return [m for m in self.modules() if isinstance(m, TFLayer)]


# ---------------------------------------------------------------------------------------------------------
# Mapping (section 7)
# ---------------------------------------------------------------------------------------------------------

class _MappingNet(TFNet):
    def __init__(self, width, labels, resolution):
        super().__init__()
        self.width = float(width)
        self.labels = int(labels)
        self.resolution = tuple(resolution)
        self.config = dict(width=self.width, labels=self.labels, resolution=self.resolution)
        W, H = self.resolution
        self._check_size(H, W)

    @staticmethod
    def _check_size(H, W):
        # no crop in the mapping decoders: every skip/sum must match exactly
        if H % 16 or W % 16:
            raise ValueError('mapping networks need H and W divisible by 16, got %dx%d (WxH)' % (W, H))

    def _c(self, n):
        return scaled_channels(n, self.width)

    def _rand_image_cv(self, batch, device, dtype, generator):
        W, H = self.resolution
        L = self.labels
        if device is not None and torch.device(device).type == 'meta':
            return (torch.empty(batch, 3, H, W, device=device, dtype=dtype),
                    torch.empty(batch, L, H, W, device=device, dtype=dtype))
        img = torch.rand(batch, 3, H, W, generator=generator, dtype=dtype) - 0.5
        cv = torch.rand(batch, L, H, W, generator=generator, dtype=dtype) * 0.3
        return img.to(device), cv.to(device)


class MappingFB(_MappingNet):
    """Fixed-band network net_D_fb (section 7.3).

    forward(image, cv, depth_labels=None) -> dict
      image [N,3,H,W] keyframe RGB in [-0.5,0.5]; cv [N,L,H,W] aggregated fixed-band cost volume;
      depth_labels [N,L,H,W] label tensor Z (only slices 0 and L-1 are used); default linspace(0.01,2.5,L).
      outputs: predict_depth0_raw [N,1,H,W] = r (raw net output);
               predict_depth [N,1,H,W] = (1-s)*Z_0 + s*Z_{L-1}, s = |tanh r|  (D_fb, inverse depth).
    """
    scope = 'net_D_fb'

    def __init__(self, width=1.0, labels=32, resolution=(320, 240)):
        super().__init__(width, labels, resolution)
        c = self._c
        e = 'net_D_fb/depth_encoder/'
        d = 'net_D_fb/decoder/'
        self.conv0 = Conv2Pair(e + 'conv0', 3 + labels, c(48), c(48), 7, 1)
        self.conv0_1 = Conv2Pair(e + 'conv0_1', c(48), c(48), c(48), 3, 1)
        self.conv1 = Conv2Pair(e + 'conv1', c(48), c(64), c(64), 7, 2)
        self.conv1_1 = Conv2Pair(e + 'conv1_1', c(64), c(64), c(64), 3, 1)
        self.conv2 = Conv2Pair(e + 'conv2', c(64), c(128), c(128), 5, 2)
        self.conv2_1 = Conv2Pair(e + 'conv2_1', c(128), c(128), c(128), 3, 1)
        self.conv3 = Conv2Pair(e + 'conv3', c(128), c(256), c(256), 5, 2)
        self.conv3_1 = Conv2Pair(e + 'conv3_1', c(256), c(256), c(256), 3, 1)
        self.conv4 = Conv2Pair(e + 'conv4', c(256), c(512), c(512), 3, 2)
        self.conv4_1 = Conv2Pair(e + 'conv4_1', c(512), c(512), c(512), 3, 1)
        self.refine4 = Deconv2dTF(d + 'refine4/upconv', c(512), c(256))
        self.refine3 = Deconv2dTF(d + 'refine3/upconv', c(256) + c(256), c(128))
        self.refine2 = Deconv2dTF(d + 'refine2/upconv', c(128), c(64))
        self.refine1 = Deconv2dTF(d + 'refine1/upconv', c(64), c(48))
        self.costvolume = Conv2Pair(d + 'refine1/costvolume', c(48), c(32), c(32), 3, 1)
        self.conv1_head = Conv2dTF(d + 'refine1/conv1', c(32), c(24), (3, 3))
        self.conv2_head = Conv2dTF(d + 'refine1/conv2', c(24), 1, (3, 3), act=None)

    def input_names(self):
        return ('image', 'cv', 'depth_labels')

    def example_inputs(self, batch=1, device=None, dtype=torch.float32, generator=None):
        img, cv = self._rand_image_cv(batch, device, dtype, generator)
        W, H = self.resolution
        if device is not None and torch.device(device).type == 'meta':
            return img, cv, torch.empty(batch, self.labels, H, W, device=device, dtype=dtype)
        return img, cv, fb_labels(self.labels, (batch, H, W), dtype=dtype).to(device)

    def forward(self, image, cv, depth_labels=None):
        self._check_size(image.shape[2], image.shape[3])
        x = torch.cat([image, cv], dim=1)                          # [RGB, C_0..C_{L-1}]
        conv0_1 = self.conv0_1(self.conv0(x))
        conv1_1 = self.conv1_1(self.conv1(conv0_1))
        conv2_1 = self.conv2_1(self.conv2(conv1_1))
        conv3_1 = self.conv3_1(self.conv3(conv2_1))
        conv4_1 = self.conv4_1(self.conv4(conv3_1))
        concat4 = torch.cat([self.refine4(conv4_1), conv3_1], dim=1)   # mapping order: [upconv, skip]
        concat3 = self.refine3(concat4)                                # no skip
        concat2 = self.refine2(concat3)
        concat1 = self.refine1(concat2)
        r = self.conv2_head(self.conv1_head(self.costvolume(concat1)))
        s = torch.tanh(r).abs()
        if depth_labels is None:
            z0, z1 = FB_DEPTH_MIN, FB_DEPTH_MAX
        else:
            z0, z1 = depth_labels[:, 0:1], depth_labels[:, -1:]
        return OrderedDict([('predict_depth0_raw', r), ('predict_depth', (1 - s) * z0 + s * z1)])


class MappingNB(_MappingNet):
    """Narrow-band network net_D_iter_D_refine (section 7.4), cv_encoder wired as in the code.

    forward(image, cv, depth_labels, run_dead=False) -> dict
      image [N,3,H,W]; cv [N,L,H,W] narrow-band cost volume; depth_labels [N,L,H,W] = D_prev*lambda_l
      (see nb_labels). run_dead=True also computes the dead cv_encoder/conv0 (output 'cv_encoder_conv0').
      outputs: cost [N,L,H,W] learned cost L (after lrelu);
               predict_depth [N,1,H,W] = sum_l softmax(-cost)_l * Z_l  (D_nb1, inverse depth).
    """
    scope = 'net_D_iter_D_refine'

    def __init__(self, width=1.0, labels=32, resolution=(320, 240)):
        super().__init__(width, labels, resolution)
        c = self._c
        e = 'net_D_iter_D_refine/depth_encoder/'
        v = 'net_D_iter_D_refine/cv_encoder/'
        d = 'net_D_iter_D_refine/decoder/'
        self.conv0 = Conv2Pair(e + 'conv0', 3 + labels, c(32), c(32), 7, 1)
        self.conv0_1 = Conv2Pair(e + 'conv0_1', c(32), c(32), c(32), 3, 1)
        self.conv1 = Conv2Pair(e + 'conv1', c(32), c(64), c(64), 7, 2)
        self.conv1_1 = Conv2Pair(e + 'conv1_1', c(64), c(64), c(64), 3, 1)
        self.conv2 = Conv2Pair(e + 'conv2', c(64), c(128), c(128), 5, 2)
        self.conv2_1 = Conv2Pair(e + 'conv2_1', c(128), c(128), c(128), 3, 1)
        self.conv3 = Conv2Pair(e + 'conv3', c(128), c(128), c(128), 5, 2)
        self.conv3_1 = Conv2Pair(e + 'conv3_1', c(128), c(128), c(128), 3, 1)
        self.conv4 = Conv2Pair(e + 'conv4', c(128), c(256), c(256), 3, 2)
        self.conv4_1 = Conv2Pair(e + 'conv4_1', c(256), c(256), c(256), 3, 1)
        self.cv_conv0 = Conv2Pair(v + 'conv0', labels, c(32), c(32), 3, 1, used=False)    # dead (12.7)
        self.cv_conv0_1 = Conv2Pair(v + 'conv0_1', c(32), c(32), c(32), 3, 1)  # input: depth_encoder/conv0
        self.cv_conv1 = Conv2Pair(v + 'conv1', c(32), c(64), c(64), 3, 2)
        self.cv_conv1_1 = Conv2Pair(v + 'conv1_1', c(64), c(64), c(64), 3, 1)
        self.cv_conv2 = Conv2Pair(v + 'conv2', c(64), c(128), c(128), 3, 2)
        self.cv_conv2_1 = Conv2Pair(v + 'conv2_1', c(128), c(128), c(128), 3, 1)
        self.refine4 = Deconv2dTF(d + 'refine4/upconv', c(256), c(128))
        self.refine3 = Deconv2dTF(d + 'refine3/upconv', c(128) + c(128), c(128))
        self.refine2 = Deconv2dTF(d + 'refine2/upconv', c(128), c(64))
        self.refine1 = Deconv2dTF(d + 'refine1/upconv', c(64), c(32))
        self.costvolume = Conv2Pair(d + 'refine1/costvolume', c(32), labels, labels, 3, 1)

    def input_names(self):
        return ('image', 'cv', 'depth_labels')

    def example_inputs(self, batch=1, device=None, dtype=torch.float32, generator=None):
        img, cv = self._rand_image_cv(batch, device, dtype, generator)
        W, H = self.resolution
        if device is not None and torch.device(device).type == 'meta':
            return img, cv, torch.empty(batch, self.labels, H, W, device=device, dtype=dtype)
        d_prev = torch.rand(batch, 1, H, W, generator=generator, dtype=dtype) * 2.0 + 0.2
        return img, cv, nb_labels(d_prev, self.labels).to(device)

    def forward(self, image, cv, depth_labels, run_dead=False):
        self._check_size(image.shape[2], image.shape[3])
        out = OrderedDict()
        x = torch.cat([image, cv], dim=1)
        conv0 = self.conv0(x)
        conv0_1 = self.conv0_1(conv0)
        conv1_1 = self.conv1_1(self.conv1(conv0_1))
        conv2_1 = self.conv2_1(self.conv2(conv1_1))
        conv3_1 = self.conv3_1(self.conv3(conv2_1))
        conv4_1 = self.conv4_1(self.conv4(conv3_1))
        if run_dead:
            out['cv_encoder_conv0'] = self.cv_conv0(cv)
        conv0_1_cv = self.cv_conv0_1(conv0)          # as wired in the code: depth_encoder/conv0 output
        conv1_1_cv = self.cv_conv1_1(self.cv_conv1(conv0_1_cv))
        conv2_1_cv = self.cv_conv2_1(self.cv_conv2(conv1_1_cv))
        concat4 = torch.cat([self.refine4(conv4_1), conv3_1], dim=1)
        concat3_1 = self.refine3(concat4) + conv2_1 + conv2_1_cv
        concat2_1 = self.refine2(concat3_1) + conv1_1 + conv1_1_cv
        concat1_1 = self.refine1(concat2_1) + conv0_1 + conv0_1_cv
        cost = self.costvolume(concat1_1)
        prob = torch.softmax(-cost, dim=1)
        out['cost'] = cost
        out['predict_depth'] = (prob * depth_labels).sum(dim=1, keepdim=True)
        return out


class MappingRefine(_MappingNet):
    """Refinement network net_D_iter_D_refine/net_D_single_refine/depth_org_reso (section 7.5).

    forward(image, depth, cv) -> dict
      image [N,3,H,W]; depth [N,1,H,W] = D_nb1; cv [N,L,H,W] the narrow-band cost volume of that NB step.
      outputs: predict_depth [N,1,H,W] = D_nb2 (linear output, inverse depth).
    """
    scope = 'net_D_iter_D_refine/net_D_single_refine'

    def __init__(self, width=1.0, labels=32, resolution=(320, 240)):
        super().__init__(width, labels, resolution)
        c = self._c
        p = 'net_D_iter_D_refine/net_D_single_refine/depth_org_reso/'
        self.conv0 = Conv2Pair(p + 'conv0', 4 + labels, c(32), c(32), 9, 1)
        self.conv0_1 = Conv2Pair(p + 'conv0_1', c(32), c(32), c(32), 3, 1)
        self.conv1 = Conv2Pair(p + 'conv1', c(32), c(64), c(64), 9, 2)
        self.conv1_1 = Conv2Pair(p + 'conv1_1', c(64), c(64), c(64), 3, 1)
        self.conv2 = Conv2Pair(p + 'conv2', c(64), c(128), c(128), 7, 2)
        self.conv2_1 = Conv2Pair(p + 'conv2_1', c(128), c(128), c(128), 3, 1)
        self.conv3 = Conv2Pair(p + 'conv3', c(128), c(256), c(256), 5, 2)
        self.conv3_1 = Conv2Pair(p + 'conv3_1', c(256), c(256), c(256), 3, 1)
        self.conv4 = Conv2Pair(p + 'conv4', c(256), c(512), c(512), 5, 2)
        self.conv4_1 = Conv2Pair(p + 'conv4_1', c(512), c(512), c(512), 3, 1)
        self.refine4 = Deconv2dTF(p + 'refine4/upconv', c(512), c(256))
        self.refine3 = Deconv2dTF(p + 'refine3/upconv', c(256) + c(256), c(128))
        self.refine2 = Deconv2dTF(p + 'refine2/upconv', c(128) + c(128), c(64))
        self.refine1 = Deconv2dTF(p + 'refine1/upconv', c(64) + c(64), c(32))
        self.conv1_head = Conv2dTF(p + 'predict_depth0/conv1', c(32) + c(32), c(24), (3, 3))
        self.conv2_head = Conv2dTF(p + 'predict_depth0/conv2', c(24), 1, (3, 3), act=None)

    def input_names(self):
        return ('image', 'depth', 'cv')

    def example_inputs(self, batch=1, device=None, dtype=torch.float32, generator=None):
        img, cv = self._rand_image_cv(batch, device, dtype, generator)
        W, H = self.resolution
        if device is not None and torch.device(device).type == 'meta':
            return img, torch.empty(batch, 1, H, W, device=device, dtype=dtype), cv
        depth = torch.rand(batch, 1, H, W, generator=generator, dtype=dtype) * 2.0 + 0.2
        return img, depth.to(device), cv

    def forward(self, image, depth, cv):
        self._check_size(image.shape[2], image.shape[3])
        x = torch.cat([image, depth, cv], dim=1)                   # [RGB, D_nb1, C_0..C_{L-1}]
        conv0_1 = self.conv0_1(self.conv0(x))
        conv1_1 = self.conv1_1(self.conv1(conv0_1))
        conv2_1 = self.conv2_1(self.conv2(conv1_1))
        conv3_1 = self.conv3_1(self.conv3(conv2_1))
        conv4_1 = self.conv4_1(self.conv4(conv3_1))
        concat4 = torch.cat([self.refine4(conv4_1), conv3_1], dim=1)
        concat3 = torch.cat([self.refine3(concat4), conv2_1], dim=1)
        concat2 = torch.cat([self.refine2(concat3), conv1_1], dim=1)
        concat1 = torch.cat([self.refine1(concat2), conv0_1], dim=1)
        d = self.conv2_head(self.conv1_head(concat1))
        return OrderedDict([('predict_depth', d)])


NETWORKS = {
    'tracking1': lambda **kw: TrackingLevel(1, **kw),
    'tracking2': lambda **kw: TrackingLevel(2, **kw),
    'tracking3': lambda **kw: TrackingLevel(3, **kw),
    'mapping_fb': MappingFB,
    'mapping_nb': MappingNB,
    'mapping_refine': MappingRefine,
}


# ---------------------------------------------------------------------------------------------------------
# Export / import (.npz with TF names and layouts)
# ---------------------------------------------------------------------------------------------------------

class NpzLoadError(ValueError):
    """Raised by load_npz / load_tf_variables; the message lists every problem found."""


def _layers_of(models):
    if isinstance(models, (list, tuple)):
        layers = []
        for m in models:
            layers.extend(m.tf_layers())
    else:
        layers = models.tf_layers()
    names = [l.tf_name for l in layers]
    if len(set(names)) != len(names):
        raise ValueError('duplicate TF layer names among the models')
    return layers


def expected_variables(models):
    """OrderedDict TF variable name -> TF shape for a model (or a list of models)."""
    out = OrderedDict()
    for l in _layers_of(models):
        out[l.tf_name + '/kernel'] = tuple(l.tf_kernel_from_shape())
        out[l.tf_name + '/bias'] = (l.cout,)
    return out


def tf_variables(models):
    """OrderedDict TF variable name -> float32 numpy array in TF layout."""
    out = OrderedDict()
    for l in _layers_of(models):
        out[l.tf_name + '/kernel'] = np.ascontiguousarray(l.tf_kernel().cpu().numpy().astype(np.float32))
        out[l.tf_name + '/bias'] = np.ascontiguousarray(l.bias.detach().cpu().numpy().astype(np.float32))
    return out


def export_npz(models, path):
    """Write every parameter of a model (or list of models) under its TF variable name, TF layout, float32.

    The file is an uncompressed numpy .npz (zip of .npy members named '<tf variable name>.npy')."""
    np.savez(path, **tf_variables(models))


def load_tf_variables(models, variables, allow_unknown=False):
    """Set the parameters of a model (or list of models) from {TF name: array in TF layout}.

    Raises NpzLoadError naming every missing variable, every shape mismatch (expected and found shape) and,
    unless allow_unknown, every variable in `variables` that the model does not have."""
    layers = _layers_of(models)
    expected = expected_variables(models)
    missing = [n for n in expected if n not in variables]
    mismatched = ['%s: model expects %s, file has %s' % (n, list(s), list(np.shape(variables[n])))
                  for n, s in expected.items() if n in variables and tuple(np.shape(variables[n])) != s]
    unknown = [] if allow_unknown else sorted(n for n in variables if n not in expected)
    problems = []
    if missing:
        problems.append('missing variable(s) (%d): %s' % (len(missing), ', '.join(missing)))
    if mismatched:
        problems.append('shape mismatch(es) (%d): %s' % (len(mismatched), '; '.join(mismatched)))
    if unknown:
        problems.append('unknown variable(s) (%d): %s' % (len(unknown), ', '.join(unknown)))
    if problems:
        raise NpzLoadError('cannot load weights: ' + ' | '.join(problems))
    with torch.no_grad():
        for l in layers:
            k = torch.as_tensor(np.asarray(variables[l.tf_name + '/kernel'], dtype=np.float32))
            b = torch.as_tensor(np.asarray(variables[l.tf_name + '/bias'], dtype=np.float32))
            l.set_tf_kernel(k.to(dtype=l.weight.dtype, device=l.weight.device))
            l.bias.copy_(b.to(dtype=l.bias.dtype, device=l.bias.device))


def load_npz(models, path, allow_unknown=False):
    """Inverse of export_npz (see load_tf_variables for the errors). Keys under 'inputs/', 'outputs/',
    'meta/' (golden fixtures) are ignored."""
    with np.load(path, allow_pickle=False) as z:
        variables = {k: z[k] for k in z.files
                     if not k.startswith(('inputs/', 'outputs/', 'meta/'))}
    load_tf_variables(models, variables, allow_unknown=allow_unknown)


# ---------------------------------------------------------------------------------------------------------
# Layer table, parameter and MAC counting (forward hooks on meta tensors: exact shapes, no compute)
# ---------------------------------------------------------------------------------------------------------

def layer_table(model):
    """Rows (graph order) for every TF layer of a TFNet at its configured resolution, batch 1:
    dict(name, op, kernel (kh,kw), stride (sy,sx), pad (t,b,l,r) for convs / crop (t,b,l,r) for deconvs,
    cin, cout, out (H,W), act, kernel_shape (TF), params, macs, used).
    MACs: conv Hout*Wout*kh*kw*Cin*Cout, deconv Hin*Win*16*Cin*Cout, dense Nin*Nout (section 5.3)."""
    meta = copy.deepcopy(model).to('meta')
    rows = {}
    hooks = []

    def hook(layer, inputs, output):
        x = inputs[0]
        in_hw = (x.shape[2], x.shape[3]) if x.dim() == 4 else (1, 1)
        out_hw = (output.shape[2], output.shape[3]) if output.dim() == 4 else (1, 1)
        row = dict(name=layer.tf_name, op=layer.op, cin=layer.cin, cout=layer.cout, in_hw=in_hw, out=out_hw,
                   act=layer.act, kernel_shape=tuple(layer.tf_kernel_from_shape()),
                   params=layer.weight.numel() + layer.bias.numel(), macs=layer.macs(in_hw, out_hw),
                   used=layer.used)
        if layer.op == 'conv':
            row.update(kernel=layer.kernel, stride=layer.stride, pad=layer.pads(*in_hw), padding=layer.padding)
        elif layer.op == 'deconv':
            row.update(kernel=layer.kernel, stride=layer.stride, crop=layer.crops(*in_hw), padding='SAME')
        if layer.tf_name in rows:
            raise RuntimeError('layer %s called twice' % layer.tf_name)
        rows[layer.tf_name] = row

    for l in meta.tf_layers():
        hooks.append(l.register_forward_hook(hook))
    inputs = meta.example_inputs(batch=1, device='meta')
    with torch.no_grad():
        if isinstance(meta, TrackingLevel):
            meta(*inputs, with_aux=True)
        elif isinstance(meta, MappingNB):
            meta(*inputs, run_dead=True)
        else:
            meta(*inputs)
    for h in hooks:
        h.remove()
    order = [l.tf_name for l in meta.tf_layers()]
    missing = [n for n in order if n not in rows]
    if missing:
        raise RuntimeError('layers never run: %s' % missing)
    return [rows[n] for n in order]


def summarize(model):
    """dict(params, params_used, macs, macs_needed) at the model's configured resolution, batch 1."""
    rows = layer_table(model)
    return dict(params=sum(r['params'] for r in rows),
                params_used=sum(r['params'] for r in rows if r['used']),
                macs=sum(r['macs'] for r in rows),
                macs_needed=sum(r['macs'] for r in rows if r['used']))


def count_params(model):
    return sum(p.numel() for p in model.parameters())


# ---------------------------------------------------------------------------------------------------------
# Command line: the Python side of `deeptam info --arch NAME` (for cross-checking the C++ numbers)
# ---------------------------------------------------------------------------------------------------------

def _info(arch, width, labels, resolution):
    if arch == 'tracking':
        if resolution is not None:
            raise ValueError('--resolution applies to a single tracking level (tracking1/2/3)')
        levels = [summarize(TrackingLevel(l, width)) for l in (1, 2, 3)]
        total = {k: sum(s[k] for s in levels) for k in levels[0]}
        total['levels'] = levels
        return total
    if arch.startswith('tracking'):
        return summarize(TrackingLevel(int(arch[-1]), width, resolution))
    cls = {'mapping_fb': MappingFB, 'mapping_nb': MappingNB, 'mapping_refine': MappingRefine}[arch]
    return summarize(cls(width, labels, resolution or (320, 240)))


def main(argv=None):
    import argparse
    import json
    ap = argparse.ArgumentParser(description='params / MACs of the DeepTAM PyTorch twins')
    ap.add_argument('--arch', required=True, choices=['tracking', 'tracking1', 'tracking2', 'tracking3',
                                                      'mapping_fb', 'mapping_nb', 'mapping_refine'])
    ap.add_argument('--width', type=float, default=1.0)
    ap.add_argument('--labels', type=int, default=32)
    ap.add_argument('--resolution', default=None, help='WxH')
    ap.add_argument('--table', action='store_true', help='print the per-layer table instead')
    args = ap.parse_args(argv)
    res = tuple(int(v) for v in args.resolution.lower().split('x')) if args.resolution else None
    if args.table:
        if args.arch == 'tracking':
            models = [TrackingLevel(l, args.width) for l in (1, 2, 3)]
        else:
            models = [TrackingLevel(int(args.arch[-1]), args.width, res)] if args.arch.startswith('tracking') \
                else [{'mapping_fb': MappingFB, 'mapping_nb': MappingNB, 'mapping_refine': MappingRefine}[
                    args.arch](args.width, args.labels, res or (320, 240))]
        for m in models:
            for r in layer_table(m):
                geo = r.get('pad', r.get('crop'))
                geo = ('pad %d,%d,%d,%d' if 'pad' in r else 'crop %d,%d,%d,%d') % geo if geo else '-'
                print('%-75s %-6s %-5s %-16s in %-8s out %-8s %-18s %10d %14d%s' % (
                    r['name'], r['op'], r.get('padding', ''), geo, '%dx%d' % r['in_hw'], '%dx%d' % r['out'],
                    list(r['kernel_shape']), r['params'], r['macs'], '' if r['used'] else '  (unused)'))
        return 0
    print(json.dumps(_info(args.arch, args.width, args.labels, res), indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
