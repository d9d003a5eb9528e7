"""MJX against MuJoCo C on `held`, grasp by grasp, for physics variants (issue 13, part 4).

On the committed `gr` hypotheses (results/erg/hypotheses/<scene>.gr.csv) MJX and C agree on
the code of 99.3-100 % of the grasps but less often on whether the object ends lifted. This
runs chosen rows of those sets in both engines for each variant (a name, `SimConfig`
overrides for the C model and for the MJX model) and compares each variant with the baseline
row by row.

Rows (`--rows`):
  candidates  every row where baseline C reached the target pose (code != R_fe) or lifted an
              object, plus `--control` random R_fe rows (seeded): the only rows where the two
              engines can differ on `held` or `lifted` unless MJX also differs on an R_fe code
              (the control rows check that). Rows not run in MJX count as MJX = C.
  study       the rows where the baseline engines disagree on `held` or `lifted`, plus at
              least `--control` candidate rows where they agree (seeded; as many more as fill
              the last MJX chunk of 32): for variants (needs the baseline's candidates run
              first).
C always runs the whole set (it is fast); MJX (chunks of 32 on a CPU) only the chosen rows.

Per-row results are cached in `results/sim/held_gap/<scene>.<variant>.<rows>.npz` (C and MJX
codes, held, lifted, lifted object, rise), MJX chunk by chunk, so an interrupted run resumes
where it stopped. The table `results/sim/held_gap.csv` gets one row per (scene, variant,
rows); a later run replaces rows of the same key.

Columns: grasps (rows compared), mjx_rows (rows run in MJX), held_c / held_mjx (held = code
R_g and lifted), held_agreement, lifted_c / lifted_mjx, lifted_agreement (lifted whatever the
code: the `held` of results/erg/agreement.csv, written before held became a subset of R_g),
code_agreement, rows_fixed / rows_broken (rows where the baseline engines disagreed on held or
lifted and this variant's agree, and the reverse), c_changed (rows whose C held/lifted/code
differ from baseline C), seconds (this variant's MJX time incl. compile).

    python experiments/held_gap.py --scenes box_cup_bottle --variants base --rows candidates
    python experiments/held_gap.py --scenes box_cup_bottle --variants base iter20 --rows study
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

from mjxgrasp import npzfile
from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
CACHE_HEADER = {"format": "mjxgrasp.experiments.held_gap", "version": 1}  # of its caches

X64 = "x64"  # in the MJX overrides: run MJX in float64 (MuJoCo C's precision)
# name -> (C overrides, MJX overrides): NAME=VALUE strings for `mjxgrasp.config.replace`
VARIANTS = {
    "base": ((), ()),
    "mjx_iter20": ((), ("iterations=20", "ls_iterations=20")),
    "mjx_contacts_all": ((), ("max_contact_points=-1",)),
    "mjx_sat": ((), ("mjx_box_depth=sat",)),
    "mjx_sat_iter20": ((), ("mjx_box_depth=sat", "iterations=20", "ls_iterations=20")),
    "mjx_sat_tc10": ((), ("mjx_box_depth=sat", "mjx_contact_timeconst=0.010")),
    "mjx_sat_x64": ((), ("mjx_box_depth=sat", X64)),
    "mjx_x64": ((), (X64,)),
    "mjx_tc10": ((), ("mjx_contact_timeconst=0.010",)),
    "mjx_tc12": ((), ("mjx_contact_timeconst=0.012",)),
}

COLUMNS = ["scene", "variant", "rows", "grasps", "mjx_rows", "held_c", "held_mjx",
           "held_agreement", "lifted_c", "lifted_mjx", "lifted_agreement", "code_agreement",
           "rows_fixed", "rows_broken", "c_changed", "c_overrides", "mjx_overrides",
           "seconds"]


def cache_path(root: Path, scene: str, variant: str, rows: str) -> Path:
    return root / f"{scene}.{variant}.{rows}.npz"


def run_variant(scene, g, variant, rows_idx, path, chunk=32, log=print):
    """Per-row C (all rows of g) and MJX (rows_idx) results of one variant, resumable."""
    import numpy as np

    from mjxgrasp.config import replace
    from mjxgrasp.execute import evaluate, make_runner, run_chunks
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.protocol import SimConfig
    from mjxgrasp.types import take

    c_over, m_over = VARIANTS[variant]
    x64 = X64 in m_over  # MJX in float64 (jax.enable_x64), not a SimConfig field
    m_over = tuple(o for o in m_over if o != X64)
    cfg = lambda over: replace(SimConfig(), dict(o.split("=", 1) for o in over))  # noqa: E731
    keys = ("code", "held", "lifted", "object_index", "rise")
    state = npzfile.read(path, "a held-gap cache")[0] if path.exists() else {}
    if state and not np.array_equal(state.get("rows_idx"), rows_idx):
        raise ValueError(f"{path}: cached for other rows; remove it to start over")
    if "c_code" not in state:
        sim_c = build_model(scene, cfg(c_over))
        out = evaluate(make_runner(sim_c, "c", early_exit=False), g)  # every row's `lifted`
        state.update({f"c_{k}": np.asarray(getattr(out, k)) for k in keys})
        state["rows_idx"] = np.asarray(rows_idx)
        state["done"] = np.zeros(len(rows_idx), bool)
        state["seconds"] = np.zeros(())
        for k in keys:
            state[f"m_{k}"] = np.zeros_like(state[f"c_{k}"][rows_idx])
        npzfile.write(path, state, CACHE_HEADER, compress=False)
    todo = np.flatnonzero(~state["done"])
    if todo.size:
        import contextlib

        import jax

        stack = contextlib.ExitStack()
        if x64:
            stack.enter_context(jax.enable_x64(True))
        sim_m = build_model(scene, cfg(m_over))
        runner = make_runner(sim_m, "mjx", chunk=chunk)
        sub = take(g, rows_idx[todo])
        t0 = time.perf_counter()
        for s0, s1, out in run_chunks(runner, sub):
            sel = todo[s0:s1]
            for k in keys:
                state[f"m_{k}"][sel] = np.asarray(getattr(out, k))
            state["done"][sel] = True
            state["seconds"] = np.asarray(float(state["seconds"]) + time.perf_counter() - t0)
            t0 = time.perf_counter()
            npzfile.write(path, state, CACHE_HEADER, compress=False)
            log(f"  {scene} {variant}: MJX {int(state['done'].sum())}/{len(rows_idx)} rows, "
                f"{float(state['seconds']):.0f} s")
        stack.close()
    return state


def full_view(state, key):
    """(C values, MJX values) over all rows: MJX = C where MJX was not run."""
    c = state[f"c_{key}"]
    m = c.copy()
    m[state["rows_idx"]] = state[f"m_{key}"]
    return c, m


def compare(scene, variant, rows, state, base, c_over, m_over):
    import numpy as np

    idx = state["rows_idx"]
    if rows == "candidates":
        sel = np.arange(state["c_code"].shape[0])  # the whole set (MJX = C where not run)
    else:
        sel = idx
    cc, mc = (a[sel] for a in full_view(state, "code"))
    ch, mh = (a[sel] for a in full_view(state, "held"))
    cl, ml = (a[sel] for a in full_view(state, "lifted"))
    bch, bmh = (a[sel] for a in full_view(base, "held"))
    bcl, bml = (a[sel] for a in full_view(base, "lifted"))
    bcc = base["c_code"][sel]
    was = (bch != bmh) | (bcl != bml)
    now = (ch != mh) | (cl != ml)
    return dict(scene=scene, variant=variant, rows=rows, grasps=int(sel.size),
                mjx_rows=int(idx.size), held_c=int(ch.sum()), held_mjx=int(mh.sum()),
                held_agreement=round(float((ch == mh).mean()), 4),
                lifted_c=int(cl.sum()), lifted_mjx=int(ml.sum()),
                lifted_agreement=round(float((cl == ml).mean()), 4),
                code_agreement=round(float((cc == mc).mean()), 4),
                rows_fixed=int((was & ~now).sum()), rows_broken=int((~was & now).sum()),
                c_changed=int(((ch != bch) | (cl != bcl) | (cc != bcc)).sum()),
                c_overrides=" ".join(c_over), mjx_overrides=" ".join(m_over),
                seconds=round(float(state["seconds"]), 1))


def choose_rows(rows, c_base, base_cand, control, seed):
    """Row indices (sorted) of `rows` ('candidates' or 'study')."""
    import numpy as np

    rng = np.random.default_rng(seed)
    code, lifted = c_base["c_code"], c_base["c_lifted"]
    if rows == "candidates":
        cand = np.flatnonzero((code != 1) | lifted)
        rest = np.setdiff1d(np.arange(code.size), cand)
        extra = rng.choice(rest, size=min(control, rest.size), replace=False)
        return np.sort(np.concatenate([cand, extra]))
    if base_cand is None:
        raise ValueError("--rows study needs the baseline candidates run first")
    ch, mh = full_view(base_cand, "held")
    cl, ml = full_view(base_cand, "lifted")
    bad = np.flatnonzero((ch != mh) | (cl != ml))
    ok = np.setdiff1d(base_cand["rows_idx"], bad)
    control = -(-(bad.size + control) // 32) * 32 - bad.size  # fill the last MJX chunk of 32
    extra = rng.choice(ok, size=min(control, ok.size), replace=False)
    return np.sort(np.concatenate([bad, extra]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--variants", nargs="+", default=["base"], choices=list(VARIANTS))
    ap.add_argument("--rows", default="study", choices=("candidates", "study"))
    ap.add_argument("--control", type=int, default=None,
                    help="extra rows (candidates: random R_fe rows, default 32; study: "
                         "agreeing rows, default 64)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grasps-dir", default=str(ROOT / "results" / "erg" / "hypotheses"))
    ap.add_argument("--cache", default=str(ROOT / "results" / "sim" / "held_gap"))
    ap.add_argument("--out", default=str(ROOT / "results" / "sim" / "held_gap.csv"))
    args = ap.parse_args(argv)
    control = args.control if args.control is not None else (32 if args.rows == "candidates"
                                                             else 64)

    import jax
    import numpy as np

    from mjxgrasp import io

    import tempfile

    jax.config.update("jax_compilation_cache_dir",
                      str(Path(tempfile.gettempdir()) / "mjxgrasp_jax_cache"))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    out_rows = []
    for scene in args.scenes:
        g = io.load_grasps_csv(Path(args.grasps_dir) / f"{scene}.gr.csv")
        cand_path = cache_path(cache, scene, "base", "candidates")
        base_cand = (npzfile.read(cand_path, "a held-gap cache")[0] if cand_path.exists()
                     else None)
        c_base = base_cand
        if c_base is None:  # C baseline alone to choose the rows
            from mjxgrasp.execute import evaluate, make_runner
            from mjxgrasp.sim.model import build_model

            o = evaluate(make_runner(build_model(scene), "c", early_exit=False), g)
            c_base = {"c_code": np.asarray(o.code), "c_lifted": np.asarray(o.lifted)}
        rows_idx = choose_rows(args.rows, c_base, base_cand, control, args.seed)
        print(f"{scene}: {args.rows} rows {rows_idx.size} of {g.m}", flush=True)
        base = None
        study_base = cache_path(cache, scene, "base", args.rows)
        if args.rows == "study" and base_cand is not None and not study_base.exists():
            # the baseline of the study rows is already in the candidates run
            pos = np.searchsorted(base_cand["rows_idx"], rows_idx)
            st = {k: v for k, v in base_cand.items() if not k.startswith("m_")}
            st.update({k: v[pos] for k, v in base_cand.items() if k.startswith("m_")})
            st.update(rows_idx=rows_idx, done=np.ones(rows_idx.size, bool))
            npzfile.write(study_base, st, CACHE_HEADER, compress=False)
        for variant in (["base"] if "base" not in args.variants else []) + args.variants:
            state = run_variant(scene, g, variant, rows_idx,
                                cache_path(cache, scene, variant, args.rows))
            if variant == "base":
                base = state
            if variant not in args.variants:
                continue
            c_over, m_over = VARIANTS[variant]
            row = compare(scene, variant, args.rows, state, base, c_over, m_over)
            out_rows.append(row)
            print(row, flush=True)
    out = Path(args.out)
    keep = []
    if out.exists():
        new = {(r["scene"], r["variant"], r["rows"]) for r in out_rows}
        with open(out, newline="") as f:
            keep = [r for r in csv.DictReader(f)
                    if (r["scene"], r["variant"], r["rows"]) not in new]
    write_csv(out, keep + out_rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "variants": {v: VARIANTS[v] for v in args.variants},
                     "rows": args.rows, "control": control, "seed": args.seed,
                     "grasps_dir": args.grasps_dir}, append=True)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
