"""The Python module renders the same frames as `deeptam render` (bit-identical for a seed).

usage: python_module_test.py DEEPTAM_CLI MODULE_DIR OUT_DIR
"""
import os
import shutil
import subprocess
import sys


def main():
    cli, module_dir, out = sys.argv[1], sys.argv[2], sys.argv[3]
    sys.path.insert(0, module_dir)
    import deeptam_py as ds

    shutil.rmtree(out, ignore_errors=True)
    args = dict(scenes=2, frames=4, seed=12345, depth_noise=True, depth_holes=True)
    subprocess.run([cli, "render", "--scenes", "2", "--frames", "4", "--seed", "12345",
                    "--depth-noise", "--depth-holes", "--threads", "2", "--quiet", "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    src = ds.Source(threads=1, **args)
    assert len(src) == 8
    checked = 0
    for scene in range(2):
        d = os.path.join(out, "scene_%04d" % scene)
        with open(os.path.join(d, "associations.txt")) as f:
            assoc = [line.split() for line in f if line.strip()]
        with open(os.path.join(d, "groundtruth.txt")) as f:
            gt = [line.split() for line in f if line.strip() and not line.startswith("#")]
        assert len(assoc) == 4 and len(gt) == 4
        for i in range(4):
            fr = src.render(scene, i)
            rgb_png = ds.read_png_rgb8(os.path.join(d, assoc[i][1]))
            dep_png = ds.read_png_gray16(os.path.join(d, assoc[i][3]))
            assert fr.rgb.tobytes() == rgb_png.tobytes(), "rgb differs: scene %d frame %d" % (scene, i)
            assert fr.depth_u16.tobytes() == dep_png.tobytes(), "depth differs: scene %d frame %d" % (scene, i)
            assert abs(float(gt[i][0]) - fr.timestamp) < 1e-6
            t = [fr.c2w[3], fr.c2w[7], fr.c2w[11]]
            for k in range(3):
                assert abs(float(gt[i][1 + k]) - t[k]) < 1e-8, "pose differs"
            # render_into gives the same bytes as render.
            rgb = bytearray(320 * 240 * 3)
            depth = memoryview(bytearray(320 * 240 * 4)).cast("f")
            c2w = src.render_into(scene, i, memoryview(rgb), depth)
            assert bytes(rgb) == fr.rgb.tobytes() and depth.tobytes() == fr.depth.tobytes()
            assert list(c2w) == list(fr.c2w)
            checked += 1
    print("python module matches the CLI on %d frames (rgb, depth, poses)" % checked)

    # The optional effects are wired the same way in both (and change the image, not depth).
    fx = os.path.join(out, "effects")
    subprocess.run([cli, "render", "--scenes", "1", "--frames", "2", "--seed", "12345", "--motion-blur", "0.5",
                    "--blur-samples", "3", "--ao", "--supersample", "2", "--threads", "2", "--quiet", "--out", fx],
                   check=True, stdout=subprocess.DEVNULL)
    fsrc = ds.Source(scenes=1, frames=2, seed=12345, motion_blur=0.5, blur_samples=3, ao=True, supersample=2)
    plain = ds.Source(scenes=1, frames=2, seed=12345)
    with open(os.path.join(fx, "scene_0000", "associations.txt")) as f:
        assoc = [line.split() for line in f if line.strip()]
    for i in range(2):
        fr = fsrc.render(0, i)
        assert fr.rgb.tobytes() == ds.read_png_rgb8(os.path.join(fx, "scene_0000", assoc[i][1])).tobytes(), \
            "rgb with effects differs: frame %d" % i
        assert fr.depth_u16.tobytes() == ds.read_png_gray16(os.path.join(fx, "scene_0000", assoc[i][3])).tobytes()
        p = plain.render(0, i)
        assert fr.rgb.tobytes() != p.rgb.tobytes() and fr.depth.tobytes() == p.depth.tobytes()
    print("python module matches the CLI with --motion-blur --ao --supersample")


if __name__ == "__main__":
    main()
