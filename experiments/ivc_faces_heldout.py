"""Issue 27: does IVC find real faces on objects it has never seen? The pipeline on the held-out
generated scenes (`mjxgrasp.scene.generated`: boxes, cylinders and prisms of 3-15 cm with
distractors, varied colours, textures, lighting and camera distances), judged against the
generator's ground-truth faces, and every best plane's grasp executed.

Splits: `--split design` (seeds 0-59: every choice about the pipeline was made looking at these)
or `--split evaluation` (seeds 1000-1089: only reported, never looked at while tuning).

Per scene and run: the scene file is written (`generated.write_scene`, into `--scene-dir`),
compiled, lit (`generated.apply_lighting`) and rendered once; run r adds its own image noise
and seeds the plane search (`pipelines.ivc.ivc_scene(..., seed=scene seed, run_seed=r)`). The
pipeline finds its object itself (attention); nothing of the ground truth is given to it.

The face test (ground truth: `generated.target_faces`, the target's planar faces without the
one on the table; a cylinder has its top only). A wireframe point X is ON a face f (unit
outward normal n_f, n_f . X = d_f on it, convex polygon) when |n_f . X - d_f| <= ON_TOL (8 mm)
and its projection into the face's plane lies inside the polygon grown by ON_TOL. A plane
(normal n, centre mu = the mean of its inliers, inlier points I) IS THE REAL FACE f when all of
  - angle(n, n_f) <= ANGLE_TOL (10 deg; sign-free: the pipeline orients normals away from the
    wireframe's mean, which is no test of the fit),
  - |n_f . mu - d_f| <= OFFSET_TOL (8 mm),
  - at least ON_FRAC (70 %) of I lie on f (so a plane spanning two faces, a corner, the table
    or background contours is not a face even when its normal happens to fit).
A plane is a real face if it is the real face of some f (the first such f in the list).
Visible faces: the faces that at least VIS_PX (300) pixels, and at least VIS_FRAC (10 %) of
the target's pixels on any face, of the target's rendered left depth map lie on (the ON test at
3 mm): a
face seen edge-on (a sliver of a few hundred pixels) is not asked for; `need` = min(2,
visible faces), at least 1. (VIS_FRAC was added after the first design run, where 9 of the
design scenes asked for such a sliver; it was set on the design split only.)
  best_face:  plane 1 is a real face.
  top2_faces: the first `need` planes are real faces of `need` distinct faces (for a cylinder,
              whose only face is its top, the same as best_face).
  top2_share: of the two best planes, the share that are real faces (as results/ivc/seeding.csv).
Why a best plane is not a face (`best_why`, diagnosis only): `none` (no plane), `table`
(normal within 15 deg of up and centre < 15 mm above the table), `off_target` (under half of its
inliers on any face of the target), `spans` (its inliers on two faces, each >= 25 %), `tilted`
(mostly on one face, but its normal or offset off), `other`.

Executed (as results/ivc/seeding.csv): the grasps of the five best reachable planes
(`ivc.grasps.plane_grasps`) executed in MuJoCo C on the scene: `held` (R_g, lifted and still held)
per grasp; `best_held`: the first grasp is held.

Writes `--out` (default results/ivc/faces_heldout.csv for the evaluation split,
results/ivc/faces_heldout_design.csv for design), one row per (seed, run); its summary
`<stem>_summary.csv` (per kind and all: n, best_face and top2_faces shares with 95 % Wilson
intervals, best_held with its interval, the held share of executed grasps) and `<stem>.png`
(the shares per kind, with intervals); each with a .meta.json. Resumable: finished (seed, run)
rows are kept in `<out>.partial` and skipped on a rerun. `--pictures DIR` writes, per scene
whose best plane is not a face (`--pictures-all`: every scene), the wireframe with the
ground-truth faces and the three best planes' inliers with their verdicts.

    python experiments/ivc_faces_heldout.py --split design [--limit 30] [--runs 1]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
ON_TOL = 0.008
ANGLE_TOL = 10.0
OFFSET_TOL = 0.008
ON_FRAC = 0.7
VIS_PX = 300
VIS_FRAC = 0.1
COLUMNS = ["split", "seed", "kind", "run", "fixated", "faces", "visible", "need", "n_planes",
           "best_face", "top2_faces", "top2_share", "best_why", "best_angle", "best_offset_mm",
           "best_on_frac", "wireframe_points", "grasps", "held", "best_held", "first_held",
           "seconds", "error"]
SUMMARY_COLUMNS = ["split", "kind", "n", "best_face", "best_lo", "best_hi", "top2_faces",
                   "top2_lo", "top2_hi", "best_held", "best_held_lo", "best_held_hi", "grasps",
                   "held", "held_share", "seconds_mean"]


# ---------------------------------------------------------------- the face test


def on_face(X: np.ndarray, face, tol: float = ON_TOL) -> np.ndarray:
    """(N,) bool: the points X (N, 3) lie on `face` (module docstring)."""
    X = np.asarray(X, float).reshape(-1, 3)
    near = np.abs(X @ face.normal - face.offset) <= tol
    from mjxgrasp.scene.generated import face_basis

    e1, e2 = face_basis(face.normal)
    poly = np.stack([face.polygon @ e1, face.polygon @ e2], 1)
    uv = np.stack([X @ e1, X @ e2], 1)
    c = poly.mean(0)
    inside = np.ones(len(X), bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        edge = b - a
        out = np.array([edge[1], -edge[0]])
        out /= np.linalg.norm(out)
        if (c - a) @ out > 0:
            out = -out
        inside &= (uv - a) @ out <= tol
    return near & inside


def judge_plane(normal, centre, pts, faces):
    """(face index or -1, angle deg, offset mm, on-face fraction) of the best-fitting face."""
    best = (-1, 180.0, 1e9, 0.0)
    for k, f in enumerate(faces):
        ang = math.degrees(math.acos(min(1.0, abs(float(np.dot(normal, f.normal))))))
        off = abs(float(f.normal @ centre - f.offset)) * 1e3
        frac = float(on_face(pts, f).mean()) if len(pts) else 0.0
        ok = ang <= ANGLE_TOL and off <= OFFSET_TOL * 1e3 and frac >= ON_FRAC
        if ok:
            return k, ang, off, frac
        if frac > best[3] or (best[0] == -1 and frac == best[3] and ang < best[1]):
            best = (-1, ang, off, frac)
    return best


def why_not(normal, centre, pts, faces) -> str:
    """Diagnosis of a plane that is no face (module docstring)."""
    if abs(normal[2]) >= math.cos(math.radians(15)) and centre[2] < 0.015:
        return "table"
    fr = [float(on_face(pts, f).mean()) if len(pts) else 0.0 for f in faces]
    on_any = np.zeros(len(pts), bool)
    for f in faces:
        on_any |= on_face(pts, f)
    if on_any.mean() < 0.5 if len(pts) else True:
        return "off_target"
    if sum(x >= 0.25 for x in fr) >= 2:
        return "spans"
    if max(fr, default=0) >= 0.5:
        return "tilted"
    return "other"


def visible_faces(frame, rig, faces) -> list[int]:
    """Pixels of the target's rendered left surface on each face."""
    from mjxgrasp.scene.generated import TARGET

    k = list(frame.object_names).index(TARGET)
    v, u = np.nonzero((frame.seg_left == k) & np.isfinite(frame.depth_left))
    xy = np.stack([u, v], 1).astype(np.float64)
    X = rig.left_to_world(rig.backproject(xy, frame.depth_left[v, u].astype(np.float64)))
    return [int(on_face(X, f, 0.003).sum()) for f in faces]


# ---------------------------------------------------------------- one scene


def render(seed: int, folder: Path):
    """(path, spec, (frame, rig, model, data)) of the lit generated scene `seed`."""
    import mujoco

    from mjxgrasp.scene import generated
    from mjxgrasp.scene.catalogue import build_scene
    from mjxgrasp.vision.render import StereoRenderer

    spec = generated.scene_spec(seed)
    path = generated.write_scene(seed, folder)
    model = build_scene(str(path)).compile()
    generated.apply_lighting(model, spec)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, 640, 480, multisamples=4) as r:
        frame = r.render(data)
        rig = r.rig(data)
    return path, spec, (frame, rig, model, data)


def run_scene(seed: int, run: int, rendered, spec, runner, split: str):
    """One row (module docstring)."""
    from mjxgrasp import execute
    from mjxgrasp.errors import InputError
    from mjxgrasp.ivc import grasps as grasps_mod
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.scene import generated
    from mjxgrasp.types import R_G

    frame, rig, model, data = rendered
    faces = generated.target_faces(model, data, spec.kind)
    vis = visible_faces(frame, rig, faces)
    total = max(1, sum(vis))
    visible = sum(v >= VIS_PX and v >= VIS_FRAC * total for v in vis)
    need = max(1, min(2, visible))
    row = dict(split=split, seed=seed, kind=spec.kind, run=run, fixated="", faces=len(faces),
               visible=visible, need=need, n_planes=0, best_face=False, top2_faces=False,
               top2_share=0.0, best_why="none", best_angle="", best_offset_mm="",
               best_on_frac="", wireframe_points=0, grasps=0, held=0, best_held=False,
               first_held="", seconds=0.0, error="")
    t0 = time.perf_counter()
    try:
        res, ex = pipeline.ivc_scene(f"{spec.name}.yaml", seed=seed, run_seed=run,
                                     rendered=rendered)
    except (InputError, ValueError) as e:
        row.update(seconds=round(time.perf_counter() - t0, 2), error=str(e)[:120])
        return row, None
    row["seconds"] = round(time.perf_counter() - t0, 2)
    pl, wf = res.planes, res.wireframe
    row.update(fixated=ex["target"] or "", n_planes=pl.q, wireframe_points=int(wf.n))
    verdicts = []
    for q in range(min(3, pl.q)):
        pts = wf.points[np.asarray(pl.inlier[q], bool)]
        verdicts.append(judge_plane(pl.normal[q], pl.centre[q], pts, faces))
    if verdicts:
        k, ang, off, frac = verdicts[0]
        row.update(best_face=k >= 0, best_angle=round(ang, 1), best_offset_mm=round(off, 1),
                   best_on_frac=round(frac, 2))
        if k < 0:
            pts = wf.points[np.asarray(pl.inlier[0], bool)]
            row["best_why"] = why_not(pl.normal[0], pl.centre[0], pts, faces)
        else:
            row["best_why"] = ""
        ids = [v[0] for v in verdicts[:need]]
        row["top2_faces"] = (len(ids) == need and all(i >= 0 for i in ids)
                             and len(set(ids)) == need)
        row["top2_share"] = sum(v[0] >= 0 for v in verdicts[:2]) / 2
    g = grasps_mod.plane_grasps(pl, pipeline.IvcParams().grasps, up=(0.0, 0.0, 1.0))
    if g.m:
        o = execute.evaluate(runner, g)
        ran = np.asarray(o.executed, bool) & np.asarray(g.valid, bool)
        held = np.asarray(o.held, bool) & ran & (np.asarray(o.code) == R_G)
        hit = np.flatnonzero(held)
        row.update(grasps=int(g.m), held=int(held.sum()), best_held=bool(held[0]),
                   first_held=int(hit[0]) + 1 if hit.size else "")
    return row, (res, ex, faces, verdicts)


def picture(path: Path, row: dict, res, ex, faces, verdicts) -> None:
    """Left image: the wireframe (one colour per contour) and the ground-truth faces (visible
    in lime); then the three best planes' inliers (red, green, blue) with their verdicts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame, rig = ex["frame"], ex["rig"]
    wf, pl = res.wireframe, res.planes
    from mjxgrasp.scene.generated import TARGET

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    ys, xs = np.nonzero(frame.seg_left == list(frame.object_names).index(TARGET))
    h, w = frame.left.shape[:2]
    x0, x1 = max(0, xs.min() - 60), min(w, xs.max() + 60)
    y0, y1 = max(0, ys.min() - 60), min(h, ys.max() + 60)
    for ax in axes:
        ax.imshow(frame.left)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y1, y0)
        ax.set_axis_off()
        for f in faces:
            uv = rig.project(rig.world_to_left(np.vstack([f.polygon, f.polygon[:1]])))
            ax.plot(uv[:, 0], uv[:, 1], "-", color="lime", lw=0.8)
    cmap = plt.get_cmap("tab20")
    for k, c in enumerate(np.unique(wf.contour)):
        sel = wf.contour == c
        axes[0].plot(wf.xy[sel, 0], wf.xy[sel, 1], ".", ms=2, color=cmap(k % 20))
    axes[0].set_title(f"seed {row['seed']} {row['kind']}: wireframe {wf.n} points, "
                      f"{len(faces)} true faces (lime)", fontsize=9)
    for q, (v, col) in enumerate(zip(verdicts, ("red", "green", "blue"))):
        sel = np.asarray(pl.inlier[q], bool)
        k, ang, off, frac = v
        axes[1].plot(wf.xy[sel, 0], wf.xy[sel, 1], ".", ms=3, color=col,
                     label=f"#{q + 1} {'face ' + str(k) if k >= 0 else 'NOT a face'}: "
                           f"{ang:.0f} deg, {off:.0f} mm, on {frac:.2f}, "
                           f"n=({pl.normal[q][0]:.2f},{pl.normal[q][1]:.2f},"
                           f"{pl.normal[q][2]:.2f})")
    if verdicts:
        axes[1].legend(fontsize=6, loc="lower right")
    axes[1].set_title(f"best planes; best: {row['best_why'] or 'face'}; "
                      f"held {row['held']}/{row['grasps']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


# ---------------------------------------------------------------- summary


def _true(v) -> bool:
    return v is True or v == "True"


def summary_rows(rows: list[dict], split: str) -> list[dict]:
    """Per kind and `all` (module docstring)."""
    from mjxgrasp.scene.generated import KINDS
    from mjxgrasp.stats import wilson

    out = []
    for kind in (*KINDS, "all"):
        sub = [r for r in rows if kind == "all" or r["kind"] == kind]
        n = len(sub)
        if not n:
            continue
        b = sum(_true(r["best_face"]) for r in sub)
        t = sum(_true(r["top2_faces"]) for r in sub)
        bh = sum(_true(r["best_held"]) for r in sub)
        g = sum(int(r["grasps"]) for r in sub)
        h = sum(int(r["held"]) for r in sub)
        rnd = lambda x: round(float(x), 4)  # noqa: E731
        out.append(dict(split=split, kind=kind, n=n, best_face=rnd(b / n),
                        best_lo=rnd(wilson(b, n)[0]), best_hi=rnd(wilson(b, n)[1]),
                        top2_faces=rnd(t / n), top2_lo=rnd(wilson(t, n)[0]),
                        top2_hi=rnd(wilson(t, n)[1]), best_held=rnd(bh / n),
                        best_held_lo=rnd(wilson(bh, n)[0]), best_held_hi=rnd(wilson(bh, n)[1]),
                        grasps=g, held=h, held_share=rnd(h / g) if g else 0.0,
                        seconds_mean=rnd(np.mean([float(r["seconds"]) for r in sub]))))
    return out


def plot(path: Path, summ: list[dict], title: str) -> None:
    """Best-face, top-2 and best-held shares per kind with their Wilson intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.8))
    metrics = (("best_face", "best", "best plane a real face"),
               ("top2_faces", "top2", "top-2 real faces"),
               ("best_held", "best_held", "best grasp held"))
    x = np.arange(len(summ))
    for i, (m, pre, label) in enumerate(metrics):
        v = np.array([r[m] for r in summ], float)
        lo = np.array([r[pre + "_lo"] for r in summ], float)
        hi = np.array([r[pre + "_hi"] for r in summ], float)
        ax.bar(x + (i - 1) * 0.27, v, 0.25, yerr=[v - lo, hi - v], capsize=3, label=label)
    ax.axhline(0.9, color="k", lw=0.6, ls="--")
    ax.axhline(0.8, color="k", lw=0.6, ls=":")
    ax.set_xticks(x, [f"{r['kind']}\n(n={r['n']})" for r in summ])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("share of scenes (95 % Wilson)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    from mjxgrasp.scene import generated

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--split", choices=sorted(generated.SPLITS), default="design")
    ap.add_argument("--seeds", type=int, nargs="+", help="a subset of the split's seeds")
    ap.add_argument("--limit", type=int, default=0, help="only the first N seeds of the split")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--out", help="default results/ivc/faces_heldout[_design].csv")
    ap.add_argument("--scene-dir", default=str(ROOT / "build" / "heldout_scenes"))
    ap.add_argument("--pictures", help="folder for the pictures of scenes without a best face")
    ap.add_argument("--pictures-all", action="store_true")
    ap.add_argument("--note", default="", help="recorded in the .meta.json (e.g. which pipeline "
                                               "code ran, when it is not this checkout's)")
    args = ap.parse_args(argv)
    seeds = list(generated.SPLITS[args.split])
    if args.seeds:
        bad = sorted(set(args.seeds) - set(seeds))
        if bad:
            ap.error(f"--seeds {bad} are not in the {args.split} split")
        seeds = [s for s in seeds if s in set(args.seeds)]
    if args.limit > 0:
        seeds = seeds[:args.limit]
    out = Path(args.out or ROOT / "results" / "ivc" / (
        "faces_heldout.csv" if args.split == "evaluation" else "faces_heldout_design.csv"))
    partial = out.with_name(out.name + ".partial")
    rows = list(csv.DictReader(open(partial))) if partial.exists() else []
    done = {(int(r["seed"]), int(r["run"])) for r in rows}
    pics = Path(args.pictures) if args.pictures else None
    if pics:
        pics.mkdir(parents=True, exist_ok=True)

    from mjxgrasp import execute
    from mjxgrasp.sim.model import build_model

    t_all = time.perf_counter()
    for i, seed in enumerate(seeds):
        todo = [r for r in range(args.runs) if (seed, r) not in done]
        if not todo:
            continue
        t0 = time.perf_counter()
        path, spec, rendered = render(seed, Path(args.scene_dir))
        runner = execute.make_runner(build_model(str(path), seed=0), "c")
        for run in todo:
            row, extra = run_scene(seed, run, rendered, spec, runner, args.split)
            if pics and extra is not None and (args.pictures_all or not row["best_face"]):
                picture(pics / f"{spec.name}_run{run}.png", row, *extra)
            write_csv(partial, [row], COLUMNS, append=True)
            rows.append({k: str(v) for k, v in row.items()})
            print(f"[{i + 1}/{len(seeds)}] seed {seed:4d} {spec.kind:>8} run {run}: "
                  f"best {'FACE' if row['best_face'] else 'no (' + row['best_why'] + ')':<16} "
                  f"top2 {str(row['top2_faces']):<5} held {row['held']}/{row['grasps']} "
                  f"fix {row['fixated'] or '-':<13} ({time.perf_counter() - t0:.1f} s)"
                  + (f" ERROR {row['error']}" if row["error"] else ""), flush=True)
    keep = {(s, r) for s in seeds for r in range(args.runs)}
    rows = [r for r in rows if (int(r["seed"]), int(r["run"])) in keep]
    rows.sort(key=lambda r: (seeds.index(int(r["seed"])), int(r["run"])))
    final = write_csv(out, rows, COLUMNS)
    config = {"split": args.split, "seeds": [seeds[0], seeds[-1]] if seeds else [],
              "n_seeds": len(seeds), "runs": args.runs,
              "face_test": {"on_tol_m": ON_TOL, "angle_tol_deg": ANGLE_TOL,
                            "offset_tol_m": OFFSET_TOL, "on_frac": ON_FRAC, "visible_px": VIS_PX,
                            "visible_frac": VIS_FRAC},
              "backend": "c", "grasps": "five best reachable planes (ivc.grasps defaults)",
              "noise": "vision.extract.SEED_NOISE, Generator (scene seed, run, 7)",
              "render": "640 x 480, 4 multisamples, generated.apply_lighting",
              "note": args.note}
    write_meta(final, config)
    summ = summary_rows(rows, args.split)
    sp = write_csv(out.with_name(out.stem + "_summary.csv"), summ, SUMMARY_COLUMNS)
    write_meta(sp, {**config, "intervals": "95 % Wilson (mjxgrasp.stats.wilson)"})
    png = out.with_suffix(".png")
    plot(png, summ, f"IVC on held-out generated scenes, {args.split} split "
                    f"({len(rows)} scene runs)")
    write_meta(png, config)
    partial.unlink(missing_ok=True)
    for r in summ:
        print(f"{r['kind']:>8} n={r['n']:3d} best face {r['best_face']:.2f} "
              f"[{r['best_lo']:.2f},{r['best_hi']:.2f}]  top2 {r['top2_faces']:.2f} "
              f"[{r['top2_lo']:.2f},{r['top2_hi']:.2f}]  best held {r['best_held']:.2f}  "
              f"held {r['held']}/{r['grasps']} = {r['held_share']:.2f}  "
              f"{r['seconds_mean']:.1f} s/scene")
    print(f"wrote {final}, {sp}, {png} ({time.perf_counter() - t_all:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
