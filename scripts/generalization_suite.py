#!/usr/bin/env python3
"""The generalization suite (issue #20): one table that judges a model on data it never saw,
from several scenes, sensors and motions, beside standing still and a classical peer. Run it
before shipping weights.

    scripts/generalization_suite.py                          # deeptam-edge, int8 and float
    scripts/generalization_suite.py --models deeptam-edge --precisions int8 --frames 60
    scripts/generalization_suite.py --peer build/opencv-peer/deeptam_opencv_odometry_peer
    scripts/generalization_suite.py --from build/generalization/results.json --update
    scripts/generalization_suite.py --reuse ...              # keep the complete runs under --out
    scripts/generalization_suite.py --selection --models DIR1,DIR2 --precisions int8   # choose a model

Sets:
* real: 7-Scenes redkitchen 400-599 and 500-599 (Kinect v1), SUN3D frag1 (Asus Xtion,
  another building);
* rendered, never trained on (seeds from 7,000,000; training caches use seeds below 100,000):
  one sequence per depth sensor model (structured light, time of flight, active stereo) and
  motion profile (handheld; fast: 10 cm and 5 degrees per frame; rotation in place; standing
  still), `deeptam render --sensor ... --exact-limits`, so the keyframes carry that sensor's
  depth.

Per set and model: tracking-only with sensor-depth keyframes (`deeptam run --tracking-only`):
drift (RPE over 1 s, translation m/s and rotation deg/s), ATE, the share of frames flagged as
tracking failures; the same for standing still (every pose = the first ground-truth pose) and,
with --peer, OpenCV's RgbdOdometry (bench/peers). Real sets also get mapping with ground-truth
poses (`deeptam run --mapping-only --poses gt`): L1-rel and sc-inv. Checks per row: drift below
standing still's, at most 1.5x RgbdOdometry's, int8 within 5 % of float32.

The TUM frame pairs under shared/data have no ground-truth poses, so they give no pair error
here. Model selection may use 7-Scenes 400-499 and rendered selection scenes only: nothing in
this table may be used to choose a model. `--selection` runs exactly those instead: 7-Scenes
400-499 and the same sensor x motion grid rendered from seeds 8,000,000 on (under
OUT/selection; it prints the table and never rewrites docs/validation.md). `--models` takes
shipped model names or model folders.
"""
import argparse
import json
import os
import subprocess
import sys
import time

from doc_block import replace_block

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.environ.get("DEEPTAM_DATA_DIR", os.path.join(ROOT, "..", "shared", "data"))
REAL = [  # name, sequence folder under DATA, --frames, sensor
    ("7-Scenes redkitchen 400-599", "rgbd/7scenes_redkitchen_0000-0599", "400:599", "Kinect v1"),
    ("7-Scenes redkitchen 500-599", "rgbd/7scenes_redkitchen_0000-0599", "500:599", "Kinect v1"),
    ("SUN3D frag1", "rgbd/sun3d_3dmatch_frag1", "", "Asus Xtion"),
]
SENSORS = ["structured-light", "tof", "active-stereo"]
MOTIONS = {  # name: deeptam render options
    "handheld": ["--trajectory", "handheld", "--max-speed", "1", "--max-angular", "60"],
    "fast": ["--trajectory", "handheld", "--max-speed", "3", "--max-angular", "150", "--exact-limits"],
    "rotation": ["--trajectory", "rotation", "--max-angular", "60", "--exact-limits"],
    "still": ["--trajectory", "still"],
}
SEED_BASE = 7000000
SELECTION = [("7-Scenes redkitchen 400-499 (selection)", "rgbd/7scenes_redkitchen_0000-0599", "400:499", "Kinect v1")]
SEED_SELECTION = 8000000
BEGIN, END = "<!-- generalization-table:begin -->", "<!-- generalization-table:end -->"


def run(cmd, log):
    os.makedirs(os.path.dirname(log), exist_ok=True)
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=f, text=True)
    if r.returncode != 0:
        sys.exit("generalization_suite.py: %s failed (exit %d), see %s" % (" ".join(cmd), r.returncode, log))
    return r.stdout


def render_sets(binary, out, frames, seed_base=SEED_BASE):
    """The rendered sequences (made once, kept under OUT/render)."""
    sets = []
    for si, sensor in enumerate(SENSORS):
        for mi, (motion, opts) in enumerate(MOTIONS.items()):
            d = os.path.join(out, "render", "%s_%s" % (sensor, motion))
            seq = os.path.join(d, "scene_0000")
            if not os.path.exists(os.path.join(seq, "groundtruth.txt")):
                run([binary, "render", "--out", d, "--scenes", "1", "--frames", str(frames), "--size", "320x240",
                     "--seed", str(seed_base + 10 * si + mi), "--fps", "30", "--sensor", sensor, "--quiet"] + opts,
                    d + ".log")
            sets.append(("rendered %s, %s" % (sensor, motion), seq, "", sensor, motion))
    return sets


def eval_traj(binary, gt, est, log):
    r = json.loads(run([binary, "eval", "traj", "--gt", gt, "--est", est, "--json"], log))
    return {"drift_m_per_s": r["drift_m_per_s"], "rot_drift_deg_per_s": r["rpe_1s"]["rot_deg"]["rmse"],
            "ate_rmse_m": r["ate"]["trans_m"]["rmse"]}


def standing_still(binary, seq, frames, out):
    """Every frame at the first ground-truth pose of the range (the no-motion baseline)."""
    with open(os.path.join(seq, "groundtruth.txt")) as f:
        gt = [l.split() for l in f if l.strip() and not l.startswith("#")]
    with open(os.path.join(seq, "rgb.txt")) as f:
        stamps = [l.split()[0] for l in f if l.strip() and not l.startswith("#")]
    if frames:
        a, b = frames.split(":")
        stamps = stamps[int(a):int(b) + 1]
    first = min(gt, key=lambda g: abs(float(g[0]) - float(stamps[0])))
    path = os.path.join(out, "still.txt")
    with open(path, "w") as f:
        for t in stamps:
            f.write(" ".join([t] + first[1:]) + "\n")
    return eval_traj(binary, os.path.join(seq, "groundtruth.txt"), path, path + ".eval.log")


def peer(binary, peer_bin, seq, frames, out):
    if not peer_bin:
        return None
    os.makedirs(out, exist_ok=True)
    run([peer_bin, "--sequence", seq, "--out", out, "--methods", "rgbd", "--frames", frames or "0:"],
        out + ".log")
    return eval_traj(binary, os.path.join(seq, "groundtruth.txt"), os.path.join(out, "rgbd.txt"),
                     out + ".eval.log")


def complete(run_dir):
    """True when `deeptam run` finished in run_dir (summary.json "status": "complete")."""
    try:
        return json.load(open(os.path.join(run_dir, "summary.json"))).get("status") == "complete"
    except (OSError, ValueError):
        return False


def evaluate(binary, out, model, precision, name, seq, frames, mapping, reuse, run_args=()):
    tag = "%s_%s_%s" % (os.path.basename(os.path.normpath(model)), precision,
                        name.replace(" ", "_").replace(",", "").replace("(", "").replace(")", ""))
    folder = os.path.join(model, precision)  # a model folder laid out like models/NAME (float/, int8/)
    base = [binary, "run", "--sequence", seq, "--model", folder if os.path.isdir(folder) else model,
            "--precision", precision, "--quiet"] + \
        (["--frames", frames] if frames else []) + list(run_args)
    tdir = os.path.join(out, tag, "tracking")
    if not (reuse and complete(tdir)):
        run(base + ["--tracking-only", "--out", tdir], tdir + ".log")
    row = eval_traj(binary, os.path.join(seq, "groundtruth.txt"), os.path.join(tdir, "trajectory.txt"),
                    tdir + ".eval.log")
    s = json.load(open(os.path.join(tdir, "summary.json")))
    row["failure_share"] = s["failures_flagged"] / max(1, s["frames"])
    if mapping:
        mdir = os.path.join(out, tag, "mapping")
        if not (reuse and complete(mdir)):
            run(base + ["--mapping-only", "--poses", "gt", "--out", mdir], mdir + ".log")
        d = json.loads(run([binary, "eval", "depth", "--gt", seq, "--est", os.path.join(mdir, "keyframes"),
                            "--json"], mdir + ".eval.log"))["mean_over_keyframes"]
        row["l1_rel"], row["sc_inv"] = d["l1_rel"], d["sc_inv"]
    return row


def fmt(v, spec=".4f"):
    return "n/a" if v is None else format(v, spec)


def table(res):
    out = ["| set | sensor | model | precision | drift m/s | rot. drift deg/s | ATE m | failures | still: drift m/s "
           "| still: rot. deg/s | RgbdOdometry drift m/s | L1-rel | sc-inv | checks |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        base, cv = res["baselines"][r["set"]], res["peers"].get(r["set"])
        checks = []
        if base["drift_m_per_s"] > 1e-6:
            checks.append("beats still" if r["drift_m_per_s"] < base["drift_m_per_s"] else "**worse than still**")
        if base["rot_drift_deg_per_s"] > 1e-6 and base["drift_m_per_s"] <= 1e-6:  # rotation in place
            checks.append("rot. beats still" if r["rot_drift_deg_per_s"] < base["rot_drift_deg_per_s"]
                          else "**rot. worse than still**")
            checks.append("trans. <= 0.05" if r["drift_m_per_s"] <= 0.05 else "**trans. > 0.05 m/s**")
        if base["rot_drift_deg_per_s"] <= 1e-6 and base["drift_m_per_s"] <= 1e-6:
            checks.append("standing still")
        if cv is not None:
            ok = r["drift_m_per_s"] <= 1.5 * cv["drift_m_per_s"]
            checks.append("<= 1.5x peer" if ok else "**> 1.5x peer**")
        twin = next((o for o in res["rows"] if o["set"] == r["set"] and o["model"] == r["model"]
                     and o["precision"] != r["precision"]), None)
        if r["precision"] == "int8" and twin is not None and twin["drift_m_per_s"] > 0:
            rel = abs(r["drift_m_per_s"] / twin["drift_m_per_s"] - 1)
            checks.append("int8 %+.0f %% of float" % (100 * (r["drift_m_per_s"] / twin["drift_m_per_s"] - 1))
                          if rel <= 0.05 else "**int8 %+.0f %% of float**" % (100 * (r["drift_m_per_s"] /
                                                                                      twin["drift_m_per_s"] - 1)))
        out.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r["set"], r["sensor"], r["model"], r["precision"], fmt(r["drift_m_per_s"]), fmt(r["rot_drift_deg_per_s"], ".2f"),
            fmt(r["ate_rmse_m"]), fmt(r["failure_share"], ".1%"), fmt(base["drift_m_per_s"]),
            fmt(base["rot_drift_deg_per_s"], ".2f"), fmt(cv["drift_m_per_s"] if cv else None),
            fmt(r.get("l1_rel")), fmt(r.get("sc_inv")), ", ".join(checks)))
    out.append("")
    out.append("Generated by scripts/generalization_suite.py on %s (`%s`, %d rendered frames per sequence). "
               "Tracking-only with sensor-depth keyframes; mapping with ground-truth poses (real sets). "
               "RgbdOdometry: %s." % (res["date"], res["binary"], res["frames"],
                                       "bench/peers, frame to frame" if res["peers"] else "not run (--peer)"))
    return "\n".join(out)


def model_summary(res):
    """Per model and precision: how many translating sets it beats standing still on, and the
    geometric mean of its drift over standing still's there (the figure selection compares)."""
    out = []
    keys = sorted({(r["model"], r["precision"]) for r in res["rows"]})
    for m, p in keys:
        ratios = [r["drift_m_per_s"] / res["baselines"][r["set"]]["drift_m_per_s"] for r in res["rows"]
                  if r["model"] == m and r["precision"] == p and res["baselines"][r["set"]]["drift_m_per_s"] > 1e-6]
        still = [r["drift_m_per_s"] for r in res["rows"] if r["model"] == m and r["precision"] == p
                 and res["baselines"][r["set"]]["drift_m_per_s"] <= 1e-6]
        gm = 1.0
        for x in ratios:
            gm *= x ** (1.0 / len(ratios))
        out.append("%s %s: beats still on %d of %d translating sets, drift / still geometric mean %.3f; "
                   "mean drift on the other sets %.4f m/s" % (m, p, sum(x < 1 for x in ratios), len(ratios), gm,
                                                               sum(still) / max(1, len(still))))
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "host-release", "deeptam"))
    ap.add_argument("--models", default="deeptam-edge")
    ap.add_argument("--precisions", default="int8,float")
    ap.add_argument("--frames", type=int, default=90, help="frames per rendered sequence (30 Hz)")
    ap.add_argument("--peer", help="the deeptam_opencv_odometry_peer binary (bench/peers/run_opencv_peer.sh builds it)")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "generalization"))
    ap.add_argument("--from", dest="from_json", help="re-render the table from an earlier results.json")
    ap.add_argument("--reuse", action="store_true",
                    help="keep the runs under --out whose summary.json says complete (same binary and models!)")
    ap.add_argument("--update", action="store_true", help="rewrite the table block of docs/validation.md")
    ap.add_argument("--run-args", default="", help="more `deeptam run` options for every run (give its own --out)")
    ap.add_argument("--selection", action="store_true",
                    help="the selection sets (7-Scenes 400-499, rendered seeds 8,000,000 on) instead of the suite")
    a = ap.parse_args()
    if a.selection and a.update:
        sys.exit("generalization_suite.py: --selection never rewrites docs/validation.md (drop --update)")
    a.out = os.path.abspath(a.out)
    if a.selection:
        a.out = os.path.join(a.out, "selection")
    if a.from_json:
        res = json.load(open(a.from_json))
    else:
        if not os.access(a.bin, os.X_OK):
            sys.exit("generalization_suite.py: %s is not built (cmake --build --preset host-release)" % a.bin)
        os.makedirs(a.out, exist_ok=True)
        res = {"date": time.strftime("%Y-%m-%d"), "binary": os.path.relpath(a.bin, ROOT), "frames": a.frames,
               "rows": [], "baselines": {}, "peers": {}}
        sets = [(n, os.path.join(DATA, s), f, sensor, None) for n, s, f, sensor in (SELECTION if a.selection else REAL)
                if os.path.isdir(os.path.join(DATA, s))]
        sets += render_sets(a.bin, a.out, a.frames, SEED_SELECTION if a.selection else SEED_BASE)
        jobs = [(m, p, s) for s in sets for m in a.models.split(",") for p in a.precisions.split(",")]
        for name, seq, frames, sensor, motion in sets:
            sdir = os.path.join(a.out, "baselines", name.replace(" ", "_").replace(",", ""))
            os.makedirs(sdir, exist_ok=True)
            res["baselines"][name] = standing_still(a.bin, seq, frames, sdir)
            p = peer(a.bin, a.peer, seq, frames, os.path.join(sdir, "peer"))
            if p is not None:
                res["peers"][name] = p
        for i, (m, p, (name, seq, frames, sensor, motion)) in enumerate(jobs):
            print("[%d/%d] %s %s: %s" % (i + 1, len(jobs), m, p, name), file=sys.stderr, flush=True)
            row = evaluate(a.bin, a.out, m, p, name, seq, frames, mapping=motion is None, reuse=a.reuse,
                           run_args=a.run_args.split())
            row.update(model=m, precision=p, set=name, sensor=sensor)
            res["rows"].append(row)
        json.dump(res, open(os.path.join(a.out, "results.json"), "w"), indent=1)
        print("results: %s" % os.path.join(a.out, "results.json"), file=sys.stderr)
    t = table(res)
    print(t)
    print()
    print(model_summary(res))
    if a.update:
        replace_block(os.path.join(ROOT, "docs", "validation.md"), BEGIN, END, t, "generalization_suite.py")


if __name__ == "__main__":
    main()
