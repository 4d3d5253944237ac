"""Golden fixtures from the ORIGINAL DeepTAM TensorFlow code (tests/golden/original, docs/golden-original.md).

Usage (TensorFlow in a virtual environment, not in CI):
  python3 -m venv /work/venv-tf && /work/venv-tf/bin/pip install tensorflow-cpu tf-keras numpy
  TF_USE_LEGACY_KERAS=1 /work/venv-tf/bin/python -m train.make_original_golden ORIGINAL_CHECKOUT \
      [--out tests/golden/original] [--tarballs DIR]

ORIGINAL_CHECKOUT is a checkout of github.com/lmb-freiburg/deeptam. Its network code (tracking and mapping
models/*.py) is imported from there at run time; nothing of it is copied into this repository. Its only
dependency besides TensorFlow, lmbspecialops, is replaced by leaky_relu = max(0.1 x, x) (the only op the
network blocks use); `tf` is tf.compat.v1 in graph mode with tf.contrib.layers.flatten = tf.layers.flatten,
and the channels_first convolutions run as channels_last between transposes (TensorFlow's CPU Conv2D has no
NCHW kernel).

Two checkpoints, laid out like the published training snapshots (all networks of a file in one bundle,
Adam slots, beta powers and global_step included):
  tracking/snapshot-300000   net_F1..net_M3: the flow and motion blocks of levels 1, 2, 3 at their native
                             sizes 80x60, 160x120, 320x240
  mapping/snapshot-800000    net_D_fb (MappingFBNetwork), net_D_iter_D_refine (MappingNBNetwork) and
                             .../net_D_single_refine (MappingNBRefineNetwork) at 64x48, 32 labels
Every variable is filled from the deterministic generator of golden_values.py (optimizer slots and
global_step stay zero, the beta powers keep their initial values), the networks run on generated inputs,
and the script writes per checkpoint:
  <group>/snapshot-N.index   TensorFlow's own .index (the .data shard is not stored: the test rebuilds it)
  <group>/generator.txt      fill / input lines: name, scale, offset (hex floats) of every generated tensor
  <group>/outputs.npz        the original graph's outputs, float32, NCHW as the graph has them
With --tarballs DIR it also writes DIR/deeptam_tracker_weights.tgz and DIR/deeptam_mapper_weights.tgz with
the full snapshots (.index, .data-00000-of-00001, .meta), laid out like the published tarballs.
"""

import argparse
import importlib.util
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import types

os.environ.setdefault('TF_USE_LEGACY_KERAS', '1')
os.environ.setdefault('TF_CPP_MIN_LOG_LEVEL', '2')

import numpy as np  # noqa: E402
import tensorflow as real_tf  # noqa: E402

from . import golden_values as G

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, 'tests', 'golden', 'original')
tf1 = real_tf.compat.v1

TRACKING_SIZES = {1: (80, 60), 2: (160, 120), 3: (320, 240)}   # (W, H) per level
MAPPING_SIZE = (64, 48)                                          # (W, H): reduced, divisible by 16
LABELS = 32
CKPT = {'tracking': 'snapshot-300000', 'mapping': 'snapshot-800000'}
TARBALL = {'tracking': ('deeptam_tracker_weights.tgz', 'deeptam_tracker_weights'),
           'mapping': ('deeptam_mapper_weights.tgz', 'deeptam_mapper_weights')}


def channels_first_on_cpu(layer):
    """TensorFlow's CPU Conv2D takes NHWC only: run a channels_first layer as channels_last between two
    transposes. The variables (kernel [kh,kw,Cin,Cout] / [kh,kw,Cout,Cin], bias) and the arithmetic are the
    same in both formats."""
    def wrapped(inputs, *args, data_format='channels_last', **kwargs):
        if data_format != 'channels_first':
            return layer(inputs, *args, data_format=data_format, **kwargs)
        y = layer(tf1.transpose(inputs, [0, 2, 3, 1]), *args, data_format='channels_last', **kwargs)
        return tf1.transpose(y, [0, 3, 1, 2])
    return wrapped


def install_shims():
    """`import tensorflow` / `lmbspecialops` / `minieigen` as the original code expects them."""
    tf = types.ModuleType('tensorflow')
    tf.__dict__.update({k: getattr(tf1, k) for k in dir(tf1) if not k.startswith('__')})
    tf.contrib = types.SimpleNamespace(layers=types.SimpleNamespace(flatten=tf1.layers.flatten))
    tf.layers = types.SimpleNamespace(**{k: getattr(tf1.layers, k) for k in dir(tf1.layers) if not k.startswith('_')})
    tf.layers.conv2d = channels_first_on_cpu(tf1.layers.conv2d)
    tf.layers.conv2d_transpose = channels_first_on_cpu(tf1.layers.conv2d_transpose)
    sops = types.ModuleType('lmbspecialops')
    sops.leaky_relu = lambda x, leak=0.1: tf1.maximum(leak * x, x)
    minieigen = types.ModuleType('minieigen')
    minieigen.Quaternion = None  # imported by the tracking helpers, unused by the network blocks
    sys.modules.update({'tensorflow': tf, 'lmbspecialops': sops, 'minieigen': minieigen})


def load_models(original, part):
    """The original models/ folder of `part` (tracking | mapping) as a package, without its __init__."""
    pkg_dir = os.path.join(original, part, 'python', 'deeptam_' + ('tracker' if part == 'tracking' else 'mapper'),
                           'models')
    if not os.path.isfile(os.path.join(pkg_dir, 'blocks.py')):
        sys.exit('make_original_golden: %s has no blocks.py: is %s a checkout of lmb-freiburg/deeptam?'
                 % (pkg_dir, original))
    name = 'original_%s_models' % part
    pkg = types.ModuleType(name)
    pkg.__path__ = [pkg_dir]
    sys.modules[name] = pkg
    mods = {}
    for m in ('helpers', 'blocks', 'networks_base', 'networks'):
        if part == 'tracking' and m in ('networks_base', 'networks'):
            continue  # TrackingNetwork needs lmbspecialops' warping; the blocks are built directly
        spec = importlib.util.spec_from_file_location(name + '.' + m, os.path.join(pkg_dir, m + '.py'))
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name + '.' + m] = mod
        spec.loader.exec_module(mod)
        mods[m] = mod
    return mods


def fill_scale(var_name, shape):
    """(scale, offset) of a model variable: kernels uniform with He variance, biases +-0.1 (non-zero)."""
    if var_name.endswith('/bias'):
        return 0.1, 0.0
    if len(shape) == 4:
        kh, kw, a, b = shape
        # conv [kh,kw,Cin,Cout]; transposed conv [kh,kw,Cout,Cin], stride 2: kh*kw/4 taps per output
        fan_in = kh * kw * b / 4.0 if '/upconv/' in var_name else kh * kw * a
    elif len(shape) == 2:
        fan_in = shape[0]
    else:
        raise ValueError('unexpected model variable %s %s' % (var_name, shape))
    return float(np.sqrt(6.0 / fan_in)), 0.0


class Inputs:
    """Generated inputs (name -> scale, offset), recorded for generator.txt."""

    def __init__(self):
        self.specs = []
        self.feed = {}

    def add(self, placeholder, name, scale=1.0, offset=0.0):
        shape = placeholder.get_shape().as_list()
        self.specs.append((name, shape, scale, offset))
        self.feed[placeholder] = G.values(name, shape, scale, offset)
        return self.feed[placeholder]


def build_tracking(M, inputs):
    B = M['blocks']
    outputs = {}
    for level in (1, 2, 3):
        w, h = TRACKING_SIZES[level]
        flow_input = tf1.placeholder(tf1.float32, shape=(1, 14, h, w))
        inputs.add(flow_input, 'tracking%d/flow_input' % level)
        # rendered_depth_near_far is flow_input's channels 9-10 (create_flow_inputs_and_gt)
        depth_near_far = flow_input[:, 9:11, :, :]
        with tf1.variable_scope('net_F%d' % level):
            flow = B.flow_block(flow_input)
        with tf1.variable_scope('net_M%d' % level):
            motion = B.motion_block([(flow['concat0'], 32), (depth_near_far, 16)], resolution_level=3 - level)
        for k in ('predict_flow3_near', 'predict_flow3_far', 'predict_flow0_near', 'predict_flow0_far'):
            outputs['tracking%d/%s' % (level, k)] = flow[k]
        for k in ('predict_motion_samples',):
            outputs['tracking%d/%s' % (level, k)] = motion[k]
    return outputs


def only_op(graph, op_type, prefix, exclude=None):
    ops = [o for o in graph.get_operations() if o.type == op_type and o.name.startswith(prefix)
           and not (exclude and exclude in o.name)]
    if len(ops) != 1:
        raise RuntimeError('expected one %s op under %s, found %s' % (op_type, prefix, [o.name for o in ops]))
    return ops[0]


def build_mapping(M, inputs):
    N = M['networks']
    w, h = MAPPING_SIZE
    outputs = {}
    graph = tf1.get_default_graph()
    # Fixed band: labels = linspace(0.01, 2.5, 32) planes (the mapper's fixed-band depth_scale_array, depth 1)
    fb = N.MappingFBNetwork(batch_size=1, width=w, height=h)
    p, s = fb.placeholders, fb.placeholders_state
    inputs.add(p['image_key'], 'mapping_fb/image')
    inputs.add(s['cv'], 'mapping_fb/cv', 0.5, 0.5)
    labels_fb = np.linspace(0.01, 2.5, LABELS).astype(np.float32)
    inputs.feed[s['depth_label_tensor']] = np.broadcast_to(labels_fb[None, :, None, None], (1, LABELS, h, w)).copy()
    out = fb.build_net(state=s, **p)
    outputs['mapping_fb/predict_depth'] = out['predict_depth']
    outputs['mapping_fb/predict_depth0_raw'] = only_op(graph, 'Tanh', 'net_D_fb/').inputs[0]
    # Narrow band: labels = d_prev * linspace(0.8, 1.2, 32) (the mapper's narrow-band depth_scale_array)
    nb = N.MappingNBNetwork(batch_size=1, width=w, height=h)
    p, s = nb.placeholders, nb.placeholders_state
    inputs.add(p['image_key'], 'mapping_nb/image')
    inputs.add(s['cv'], 'mapping_nb/cv', 0.5, 0.5)
    d_prev_ph = tf1.placeholder(tf1.float32, shape=(1, 1, h, w))
    d_prev = inputs.add(d_prev_ph, 'mapping_nb/d_prev', 0.5, 1.0)
    lam = np.linspace(0.8, 1.2, LABELS).astype(np.float32)
    inputs.feed[s['depth_label_tensor']] = (d_prev * lam[None, :, None, None]).astype(np.float32)
    out = nb.build_net(state=s, **p)
    outputs['mapping_nb/predict_depth'] = out['predict_depth']
    outputs['mapping_nb/cost'] = only_op(graph, 'Neg', 'net_D_iter_D_refine/',
                                         exclude='net_D_single_refine').inputs[0]
    # Refinement: image, depth (D_nb1), cost volume
    rf = N.MappingNBRefineNetwork(batch_size=1, width=w, height=h)
    p, s = rf.placeholders, rf.placeholders_state
    inputs.add(p['image_key'], 'mapping_refine/image')
    inputs.add(p['depth_key'], 'mapping_refine/depth', 0.5, 1.0)
    inputs.add(s['cv'], 'mapping_refine/cv', 0.5, 0.5)
    out = rf.build_net(state=s, **p)
    outputs['mapping_refine/predict_depth'] = out['predict_depth']
    # unused placeholders of the network base classes get zeros (they do not reach the outputs)
    for net in (fb, nb, rf):
        for ph in list(net.placeholders.values()) + list(net.placeholders_state.values()):
            if isinstance(ph, real_tf.Tensor) and ph not in inputs.feed:
                inputs.feed[ph] = np.zeros(ph.get_shape().as_list(), np.float32)
    return outputs


def hexf(x):
    return float(x).hex()


def make_group(original, group, out_dir, tar_dir, commit):
    graph = tf1.Graph()
    with graph.as_default():
        M = load_models(original, group)
        inputs = Inputs()
        outputs = (build_tracking if group == 'tracking' else build_mapping)(M, inputs)
        model_vars = tf1.trainable_variables()
        # training state, as a snapshot of the original training holds it
        global_step = tf1.train.get_or_create_global_step()
        loss = tf1.add_n([tf1.reduce_sum(t) for t in outputs.values()])
        tf1.train.AdamOptimizer(1e-4).minimize(loss, global_step=global_step, var_list=model_vars)
        saver = tf1.train.Saver(write_version=tf1.train.SaverDef.V2)
        with tf1.Session(graph=graph, config=tf1.ConfigProto(intra_op_parallelism_threads=2,
                                                             inter_op_parallelism_threads=1)) as sess:
            sess.run(tf1.global_variables_initializer())
            fills = []
            for v in model_vars:
                name = v.op.name
                shape = v.get_shape().as_list()
                scale, offset = fill_scale(name, shape)
                v.load(G.values(name, shape, scale, offset), sess)
                fills.append((name, scale, offset))
            results = sess.run(outputs, feed_dict=inputs.feed)
            tmp = tempfile.mkdtemp(prefix='deeptam-original-')
            prefix = os.path.join(tmp, CKPT[group])
            saver.save(sess, prefix, write_meta_graph=tar_dir is not None)
    # Every other tensor of the bundle must be zero or a constant (beta powers): record the constants.
    reader = real_tf.train.load_checkpoint(prefix)
    filled = {n for n, _, _ in fills}
    for name in sorted(reader.get_variable_to_shape_map()):
        if name in filled:
            continue
        a = np.asarray(reader.get_tensor(name))
        if not np.any(a):
            continue
        if a.dtype != np.float32 or np.any(a != a.flat[0]):
            raise RuntimeError('tensor %s is neither zero nor a float32 constant' % name)
        fills.append((name, 0.0, float(a.flat[0])))
    # Check the generator reproduces the saved model values (what the C++ test relies on).
    for name, scale, offset in fills[:3]:
        shape = reader.get_variable_to_shape_map()[name]
        assert np.array_equal(reader.get_tensor(name), G.values(name, shape, scale, offset)), name
    os.makedirs(os.path.join(out_dir, group), exist_ok=True)
    gdir = os.path.join(out_dir, group)
    shutil.copyfile(prefix + '.index', os.path.join(gdir, CKPT[group] + '.index'))
    # The first line names the generator as the stored generator.txt files do, so a rerun writes the same bytes.
    with open(os.path.join(gdir, 'generator.txt'), 'w') as f:
        f.write('# tests/golden/original/%s: written by tools/train/make_original_golden.py from the original\n'
                '# DeepTAM code (lmb-freiburg/deeptam %s), TensorFlow %s. Do not edit; docs/golden-original.md.\n'
                '# fill NAME SCALE OFFSET: checkpoint tensor NAME = golden_values(NAME, SCALE, OFFSET);\n'
                '#   tensors of the .index not listed are all zero (optimizer slots, global_step).\n'
                '# input NAME DIMS SCALE OFFSET: graph input NAME [DIMS] (NCHW) generated the same way.\n'
                % (group, commit, real_tf.__version__))
        f.write('generator deeptam-hash-v1\ncheckpoint %s\n' % CKPT[group])
        for name, scale, offset in sorted(fills):
            f.write('fill %s %s %s\n' % (name, hexf(scale), hexf(offset)))
        for name, shape, scale, offset in inputs.specs:
            f.write('input %s %s %s %s\n' % (name, 'x'.join(map(str, shape)), hexf(scale), hexf(offset)))
    np.savez(os.path.join(gdir, 'outputs.npz'),
             **{k: np.ascontiguousarray(v.astype(np.float32)) for k, v in sorted(results.items())})
    if tar_dir is not None:
        tgz, top = TARBALL[group]
        os.makedirs(tar_dir, exist_ok=True)
        with tarfile.open(os.path.join(tar_dir, tgz), 'w:gz') as t:
            for ext in ('.index', '.data-00000-of-00001', '.meta'):
                t.add(prefix + ext, arcname=top + '/' + CKPT[group] + ext)
    shutil.rmtree(tmp)
    summary = ', '.join('%s %s |max| %.3g' % (k.split('/', 1)[1], list(v.shape), float(np.abs(v).max()))
                        for k, v in sorted(results.items()))
    print('%s: %d tensors filled, %d inputs; %s' % (group, len(fills), len(inputs.specs), summary))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('original', help='checkout of github.com/lmb-freiburg/deeptam')
    ap.add_argument('--out', default=DEFAULT_OUT)
    ap.add_argument('--tarballs', help='also write the published-layout tarballs (full snapshots) here')
    ap.add_argument('--commit', help='commit of the checkout, recorded in generator.txt (default: git rev-parse)')
    args = ap.parse_args()
    install_shims()
    tf1.disable_eager_execution()
    commit = args.commit or subprocess.run(['git', '-C', args.original, 'rev-parse', 'HEAD'],
                                           capture_output=True, text=True).stdout.strip() or 'unknown commit'
    for group in ('tracking', 'mapping'):
        make_group(args.original, group, args.out, args.tarballs, commit)


if __name__ == '__main__':
    main()
