#!/usr/bin/env python3
"""Validation of the shipped models (issue #8): the results table of docs/validation.md and the
accuracy rows of the cost table in docs/mapping.md, generated, not typed.

    scripts/validate_models.py                      # run everything, print the tables
    scripts/validate_models.py --update             # ... and rewrite the marked blocks of the docs
    scripts/validate_models.py --from results.json --update   # re-render from an earlier run
    scripts/validate_models.py --models deeptam-full --out build/validation-full   # one model
    scripts/validate_models.py --from build/validation/results.json,build/validation-full/results.json --update

For every shipped model in models/ (deeptam-edge, deeptam-full: whichever exist) and precision
(int8, float), on every evaluation set (7-Scenes redkitchen 400-599 and 500-599, SUN3D frag1):

* tracking-only (ground-truth-depth keyframes): `deeptam run --tracking-only`, then
  `deeptam eval traj`: RPE translational drift (1 s, m/s) and ATE RMSE;
* mapping-only (ground-truth poses): `deeptam run --mapping-only --poses gt`, then
  `deeptam eval depth`: sc-inv, L1-rel, L1-inv (mean over keyframes).

Frames 400-599 of 7-Scenes are never trained on; model *selection* used 400-499 only, so 500-599
is the untouched half. Every run's raw JSON is kept under --out (default build/validation).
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
SETS = [  # name, sequence folder (under DATA), --frames
    ("7-Scenes redkitchen 400-599", "rgbd/7scenes_redkitchen_0000-0599", "400:599"),
    ("7-Scenes redkitchen 500-599", "rgbd/7scenes_redkitchen_0000-0599", "500:599"),
    ("SUN3D frag1 (50 frames)", "rgbd/sun3d_3dmatch_frag1", ""),
]
MODELS = ["deeptam-edge", "deeptam-full"]
PRECISIONS = ["int8", "float"]
BEGIN, END = "<!-- validation-table:begin -->", "<!-- validation-table:end -->"
MAP_BEGIN, MAP_END = "<!-- mapping-accuracy-table:begin -->", "<!-- mapping-accuracy-table:end -->"


def run(cmd, log):
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=f, text=True)
    if r.returncode != 0:
        sys.exit("validate_models.py: %s failed (exit %d), see %s" % (" ".join(cmd), r.returncode, log))
    return r.stdout


def model_meta(binary, model_dir):
    """The mapping network's metadata (width, labels, resolution), from `deeptam info`."""
    meta = {}
    path = os.path.join(model_dir, "mapping_fb.dtq")
    if os.path.exists(path):
        out = subprocess.run([binary, "info", path], stdout=subprocess.PIPE, text=True).stdout
        for line in out.splitlines():
            parts = line.split()
            if len(parts) >= 4 and parts[0] == "meta" and parts[2] == "=":
                meta.setdefault("mapping_fb", {})[parts[1]] = " ".join(parts[3:])
    return meta


def evaluate(binary, out_dir, model, precision, set_name, seq, frames):
    tag = "%s_%s_%s" % (model, precision, seq.split("/")[-1] + ("_" + frames.replace(":", "-") if frames else ""))
    base = [binary, "run", "--sequence", os.path.join(DATA, seq), "--model", model, "--precision", precision,
            "--quiet"] + (["--frames", frames] if frames else [])
    row = {"model": model, "precision": precision, "set": set_name, "frames": frames}
    t0 = time.time()
    os.makedirs(os.path.join(out_dir, tag), exist_ok=True)
    tdir = os.path.join(out_dir, tag, "tracking")
    run(base + ["--tracking-only", "--out", tdir], tdir + ".log")
    traj = json.loads(run([binary, "eval", "traj", "--gt", os.path.join(DATA, seq, "groundtruth.txt"),
                           "--est", os.path.join(tdir, "trajectory.txt"), "--json"], tdir + ".eval.log"))
    summary = json.load(open(os.path.join(tdir, "summary.json")))
    row["drift_m_per_s"] = traj["drift_m_per_s"]
    row["ate_rmse_m"] = traj["ate"]["trans_m"]["rmse"]
    row["tracking"] = "%d x %d" % (summary["tracking_levels"], summary["iterations"])
    mdir = os.path.join(out_dir, tag, "mapping")
    run(base + ["--mapping-only", "--poses", "gt", "--out", mdir], mdir + ".log")
    depth = json.loads(run([binary, "eval", "depth", "--gt", os.path.join(DATA, seq), "--est",
                            os.path.join(mdir, "keyframes"), "--json"], mdir + ".eval.log"))
    msum = json.load(open(os.path.join(mdir, "summary.json")))
    mean = depth["mean_over_keyframes"]
    for k in ("sc_inv", "l1_rel", "l1_inv"):
        row[k] = mean[k]
    row["keyframes"] = depth["keyframes_evaluated"]
    for k in ("labels", "cost_volume_resolution", "nb_iterations", "mapping_frames", "arena_bytes",
              "ms_per_keyframe"):
        row["mapping_" + k] = msum.get(k)
    row["seconds"] = round(time.time() - t0, 1)
    return row


def validation_table(res):
    out = ["| model | precision | evaluation set | tracking levels x passes | tracking drift (RPE 1 s, m/s) "
           "| ATE RMSE (m) | depth sc-inv | depth L1-rel | depth L1-inv | keyframes |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        out.append("| {model} | {precision} | {set} | {tracking} | {drift_m_per_s:.4f} | {ate_rmse_m:.4f} | {sc_inv:.4f} "
                   "| {l1_rel:.4f} | {l1_inv:.4f} | {keyframes} |".format(**r))
    out.append("")
    out.append("Generated by scripts/validate_models.py on %s (`%s`). Tracking-only: ground-truth-depth "
               "keyframes, `deeptam run --tracking-only` with the shipped defaults; mapping-only: "
               "ground-truth poses, `deeptam run --mapping-only --poses gt` (a keyframe every 10 frames, "
               "9 frames each). Missing models: %s." % (res["date"], res["binary"], ", ".join(res["missing"]) or "none"))
    return "\n".join(out)


def mapping_accuracy_table(res):
    out = ["| model | precision | width | labels | cost volume | frames | NB iterations | arena (bytes) "
           "| sc-inv | L1-rel | L1-inv |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        if not r["set"].startswith("7-Scenes redkitchen 400-599"):
            continue
        width = res["meta"].get(r["model"], {}).get(r["precision"], {}).get("mapping_fb", {}).get("width", "?")
        out.append("| {model} | {precision} | {w} | {mapping_labels} | {mapping_cost_volume_resolution} "
                   "| {mapping_frames} | {mapping_nb_iterations} | {arena:,} | {sc_inv:.4f} | {l1_rel:.4f} "
                   "| {l1_inv:.4f} |".format(w=width, arena=r["mapping_arena_bytes"], mapping_frames=r["mapping_mapping_frames"], **r))
    out.append("")
    out.append("Depth error of the shipped models (7-Scenes redkitchen 400-599, ground-truth poses, "
               "generated by scripts/validate_models.py on %s; all evaluation sets: docs/validation.md)." % res["date"])
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "host-release", "deeptam"))
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--precisions", default=",".join(PRECISIONS))
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "validation"))
    ap.add_argument("--from", dest="from_json",
                    help="render the tables from earlier results.json files (comma-separated: rows merged)")
    ap.add_argument("--update", action="store_true", help="rewrite docs/validation.md and docs/mapping.md")
    a = ap.parse_args()
    if a.from_json:
        parts = [json.load(open(f)) for f in a.from_json.split(",")]
        res = {"date": max(r["date"] for r in parts), "binary": parts[0]["binary"],
               "rows": [row for r in parts for row in r["rows"]], "meta": {}, "missing": []}
        for r in parts:
            for model, by_precision in r["meta"].items():
                res["meta"].setdefault(model, {}).update(by_precision)
        done = {(row["model"], row["precision"]) for row in res["rows"]}
        res["missing"] = sorted({m for r in parts for m in r["missing"]
                                 if tuple(m.split("/")) not in done})
    else:
        if not os.access(a.bin, os.X_OK):
            sys.exit("validate_models.py: %s is not built (cmake --build --preset host-release)" % a.bin)
        os.makedirs(a.out, exist_ok=True)
        res = {"date": time.strftime("%Y-%m-%d"), "binary": os.path.relpath(a.bin, ROOT), "rows": [],
               "missing": [], "meta": {}}
        jobs = []
        for m in a.models.split(","):
            for p in a.precisions.split(","):
                d = os.path.join(ROOT, "models", m, p)
                if not os.path.isdir(d):
                    res["missing"].append("%s/%s" % (m, p))
                    continue
                res["meta"].setdefault(m, {})[p] = model_meta(a.bin, d)
                jobs += [(m, p) + s for s in SETS]
        for i, (m, p, name, seq, frames) in enumerate(jobs):
            print("[%d/%d] %s %s: %s" % (i + 1, len(jobs), m, p, name), file=sys.stderr, flush=True)
            res["rows"].append(evaluate(a.bin, a.out, m, p, name, seq, frames))
        json.dump(res, open(os.path.join(a.out, "results.json"), "w"), indent=1)
        print("results: %s" % os.path.join(a.out, "results.json"), file=sys.stderr)
    vt, mt = validation_table(res), mapping_accuracy_table(res)
    print(vt + "\n\n" + mt)
    if a.update:
        replace_block(os.path.join(ROOT, "docs", "validation.md"), BEGIN, END, vt, "validate_models.py")
        replace_block(os.path.join(ROOT, "docs", "mapping.md"), MAP_BEGIN, MAP_END, mt, "validate_models.py")


if __name__ == "__main__":
    main()
