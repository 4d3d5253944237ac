#!/usr/bin/env python3
"""The estimator table of docs/quantization.md (issue 7, acceptance 1): end-task figures of the
float32 model and of its int8 pipeline quantization with each range estimator.

    scripts/estimator_table.py --deeptam build/host-release/deeptam \\
        --model-dir models/deeptam-edge/float \\
        --sequence ../shared/data/rgbd/7scenes_redkitchen_0000-0599 --frames 400:499 \\
        --work /tmp/estimators [--update docs/quantization.md]

One pipeline quantization builds every estimator (minmax, percentile, mse; the quantizer has no
KL estimator) from one calibration and writes each one's int8 folder:
  deeptam quantize --model-dir MODEL_DIR --calib SEQ:A:B --out WORK/int8 --method mse
                   --report WORK/report          (-> WORK/report/models/<method>/)
then, for the float32 folder and each int8 folder,
  deeptam run --tracking-only --model DIR --sequence SEQ --frames A:B   (ground-truth-depth keyframes)
  deeptam eval traj --gt SEQ/groundtruth.txt --est OUT/trajectory.txt --json
  deeptam run --mapping-only --poses gt --model DIR --sequence SEQ --frames A:B
  deeptam eval depth --gt SEQ --est OUT/keyframes --json
and prints a Markdown table: drift (RPE 1 s, m/s), ATE, keyframe-depth L1-rel and sc-inv (mean
over keyframes), each int8 figure's difference to float32 in percent, and the score used to pick
the default:
|drift(int8) - drift(float)| / drift(float) + |L1-rel(int8) - L1-rel(float)| / L1-rel(float).

The calibration and this evaluation use the same selection frames (7-Scenes 400-499); the
acceptance frames 500-599 are refused by `deeptam quantize` and are not used here.

--update replaces the lines between <!-- estimator-table:begin --> and
<!-- estimator-table:end --> of the given Markdown file (the markers must exist).
--reuse skips a quantization / run whose outputs are already in WORK.
"""
import argparse
import json
import os
import subprocess
import sys

from doc_block import replace_block

BEGIN = "<!-- estimator-table:begin -->"
END = "<!-- estimator-table:end -->"
METHODS = ("minmax", "percentile", "mse")
NETS = ("tracking1", "tracking2", "tracking3", "mapping_fb", "mapping_nb", "mapping_refine")


def run(cmd, log):
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit("estimator_table.py: %s failed (%d), see %s" % (" ".join(cmd), r.returncode, log))


def figures(a, model_dir, label):
    """Tracking-only and mapping-only figures of one model folder."""
    out = os.path.join(a.work, "run-" + label)
    os.makedirs(out, exist_ok=True)
    dt = a.deeptam
    f = {}
    tj = os.path.join(out, "tracking", "trajectory.txt")
    if not (a.reuse and os.path.exists(tj)):
        run([dt, "run", "--tracking-only", "--model", model_dir, "--sequence", a.sequence,
             "--frames", a.frames, "--out", os.path.join(out, "tracking"), "--quiet"],
            os.path.join(out, "tracking.log"))
    ev = os.path.join(out, "eval_traj.json")
    with open(ev, "w") as fo:
        subprocess.run([dt, "eval", "traj", "--gt", os.path.join(a.sequence, "groundtruth.txt"),
                        "--est", tj, "--json"], stdout=fo, check=True)
    e = json.load(open(ev))
    f["drift"] = e["drift_m_per_s"]
    f["ate"] = e["ate"]["trans_m"]["rmse"]
    kf = os.path.join(out, "mapping", "keyframes")
    if not (a.reuse and os.path.isdir(kf)):
        run([dt, "run", "--mapping-only", "--poses", "gt", "--model", model_dir, "--sequence",
             a.sequence, "--frames", a.frames, "--out", os.path.join(out, "mapping"), "--quiet"],
            os.path.join(out, "mapping.log"))
    ed = os.path.join(out, "eval_depth.json")
    with open(ed, "w") as fo:
        subprocess.run([dt, "eval", "depth", "--gt", a.sequence, "--est", kf, "--json"],
                       stdout=fo, check=True)
    m = json.load(open(ed))["mean_over_keyframes"]
    f["l1_rel"] = m["l1_rel"]
    f["sc_inv"] = m["sc_inv"]
    s = json.load(open(os.path.join(out, "mapping", "summary.json")))
    f["ms_keyframe"] = s.get("ms_per_keyframe")
    return f


def min_output_sqnr(report_dir):
    """{net: minimum output SQNR (dB)} from WORK/<method>/report/<net>/report.json."""
    out = {}
    for net in NETS:
        p = os.path.join(report_dir, net, "report.json")
        if not os.path.exists(p):
            continue
        r = json.load(open(p))
        v = r.get("min_output_sqnr_db")
        if v is None:
            outs = [l["sqnr_db"] for l in r.get("layers", []) if l.get("is_output")]
            v = min(outs) if outs else None
        if v is not None:
            out[net] = v
    return out


def table(a, rows, sqnr):
    fl = rows[0][1]
    head = "| model | drift (m/s) | vs float | ATE (m) | L1-rel | vs float | sc-inv | vs float | score |"
    out = [head, "|" + "---|" * 9]
    best = None
    for label, f in rows[1:]:
        f["score"] = abs(f["drift"] - fl["drift"]) / fl["drift"] + abs(f["l1_rel"] - fl["l1_rel"]) / fl["l1_rel"]
        if best is None or f["score"] < best[1]:
            best = (label, f["score"])
    for label, f in rows:
        pct = lambda k: "" if label == "float32" else "%+.2f %%" % (100.0 * (f[k] - fl[k]) / fl[k])
        name = "**%s**" % label if best and label == best[0] else label
        out.append("| %s | %.4f | %s | %.4f | %.4f | %s | %.4f | %s | %s |" % (
            name, f["drift"], pct("drift"), f["ate"], f["l1_rel"], pct("l1_rel"), f["sc_inv"],
            pct("sc_inv"), "" if label == "float32" else "%.4f" % f["score"]))
    out.append("")
    out.append("Generated by `scripts/estimator_table.py` on %s frames %s (calibration and evaluation: "
               "the selection split), model `%s`: tracking-only with ground-truth-depth keyframes "
               "(`deeptam run --tracking-only`, `deeptam eval traj`), mapping-only with ground-truth poses "
               "(`deeptam run --mapping-only --poses gt`, `deeptam eval depth`, mean over keyframes). "
               "Score = |drift(int8) - drift(float)| / drift(float) + |L1-rel(int8) - L1-rel(float)| / "
               "L1-rel(float); bold: the lowest." % (os.path.basename(a.sequence.rstrip("/")), a.frames,
                                                    a.model_dir))
    if sqnr:
        out.append("Per-layer SQNR of the mse models (`deeptam quantize --report`): minimum output SQNR "
                   + ", ".join("%s %.1f dB" % (n, v) for n, v in sqnr.items()) + ".")
    return "\n".join(out), best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--deeptam", required=True)
    ap.add_argument("--model-dir", required=True, help="float32 model folder")
    ap.add_argument("--sequence", required=True)
    ap.add_argument("--frames", default="400:499")
    ap.add_argument("--work", required=True)
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--update", metavar="MD")
    ap.add_argument("--reuse", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    rep = os.path.join(a.work, "report")
    if not (a.reuse and os.path.isdir(os.path.join(rep, "models"))):
        run([a.deeptam, "quantize", "--model-dir", a.model_dir, "--calib",
             "%s:%s" % (a.sequence, a.frames), "--out", os.path.join(a.work, "int8"), "--method", "mse",
             "--report", rep], os.path.join(a.work, "quantize.log"))
    rows = [("float32", figures(a, a.model_dir, "float32"))]
    for m in a.methods.split(","):
        rows.append((m, figures(a, os.path.join(rep, "models", m), m)))
    sqnr = min_output_sqnr(rep)
    t, best = table(a, rows, sqnr)
    json.dump({"rows": [{"model": l, **f} for l, f in rows], "best": best[0] if best else None,
               "min_output_sqnr_db_mse": sqnr},
              open(os.path.join(a.work, "estimators.json"), "w"), indent=1)
    print(t)
    if a.update:
        replace_block(a.update, BEGIN, END, t, "estimator_table.py")


if __name__ == "__main__":
    main()
