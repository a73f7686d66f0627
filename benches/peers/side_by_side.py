#!/usr/bin/env python3
"""apsis and satkit side by side on the peers' speed case, in one run.

Case (shared/peers/speed/README.md): Appendix A state 2022-08-07T04:36:09 UTC, EGM96 70x70
only, 1.25 days. Error = |r_final - GMAT R2026a variant b| (GMAT's Orekit/satkit agree within
0.3 m). Both tools are timed warm, around the propagation call only (median of REPS runs, one
thread); apsis through `cargo run --release --example peer_arc`, satkit 0.24.1 in-process
(RKV98 without interpolant, the peers' settings). The ratio is reported at equal error: for
each satkit setting, the fastest apsis setting whose error is not larger.

Run (satkit in a venv, e.g. /work/venvs/satkit: pip install satkit satkit-data astropy-iers-data):
    SATKIT_OFFLINE=1 SATKIT_DATA=<dir> /work/venvs/satkit/bin/python benches/peers/side_by_side.py [REPS]
SATKIT_DATA: satkit-data's data/ folder plus astropy_iers_data's finals2000A.all (the
script builds such a folder in a temporary directory when SATKIT_DATA is unset).
APSIS_PEER_ARC: paths of already built `peer_arc` executables, separated by ':' (for example
a build before and after a change); each is run in turn, beside satkit, instead of
`cargo run`, and its rows are labelled with its file name.
Timing is a measurement, not a test: nothing here asserts a time.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
EPOCH_UTC = (2022, 8, 7, 4, 36, 9.0)
R0_KM = np.array([-1368.95, -6097.89, 2910.01])
V0_KMS = np.array([7.46047, -1.35143, 0.685633])
DT_S = 108000.0
REF_KM = np.array([-4365.619085327, -4703.451847248, 2517.960050958])  # GMAT variant b
REPS = int(sys.argv[1]) if len(sys.argv) > 1 else 5
# REL,ABS,MAX_STEP_S[,COAST_STEP_S]: a fourth value 0 is DOP853 on the coast too; left out,
# the default Störmer-Cowell coast step.
APSIS_SETTINGS = ["1e-10,1e-10,60", "1e-10,1e-10,60,10", "1e-10,1e-10,60,20",
                  "1e-10,1e-10,60,25", "1e-10,1e-10,60,30",
                  "1e-10,1e-10,60,0", "1e-10,1e-10,90,0", "1e-11,1e-11,120,0", "1e-9,1e-9,60,0",
                  "1e-11,1e-9,300,0", "1e-12,1e-12,300,0"]
SATKIT_RELS = [1e-12, 1e-11, 1e-10, 1e-9, 1e-8]


def satkit_data_dir():
    if os.environ.get("SATKIT_DATA"):
        return os.environ["SATKIT_DATA"]
    import astropy_iers_data
    import satkit_data
    d = tempfile.mkdtemp(prefix="satkit-data-")
    src = Path(satkit_data.__file__).parent / "data"
    for f in src.iterdir():
        os.symlink(f, Path(d) / f.name)
    shutil.copy(Path(astropy_iers_data.__file__).parent / "data" / "finals2000A.all", d)
    os.environ["SATKIT_DATA"] = d
    os.environ["SATKIT_OFFLINE"] = "1"
    return d


def run_satkit():
    satkit_data_dir()
    import satkit as sk
    t0 = sk.time(*EPOCH_UTC)
    p, v = sk.frametransform.transform_state(sk.frame.EME2000, sk.frame.GCRF, t0, R0_KM * 1e3,
                                             V0_KMS * 1e3)
    state = np.concatenate([p, v])
    rows = []
    for rel in SATKIT_RELS:
        ps = sk.propsettings(abs_error=1e-8, rel_error=rel, gravity_degree=70, gravity_order=70,
                             gravity_model=sk.gravmodel.egm96, use_spaceweather=False,
                             use_sun_gravity=False, use_moon_gravity=False,
                             tide_model=sk.tidemodel.none, use_relativistic_correction=False,
                             enable_interp=False)
        run = lambda: sk.propagate(state, t0, duration_secs=DT_S, propsettings=ps)
        run()
        ts = []
        for _ in range(REPS):
            a = time.perf_counter()
            res = run()
            ts.append(time.perf_counter() - a)
        t1 = t0 + sk.duration.from_seconds(DT_S)
        pe, _ = sk.frametransform.transform_state(sk.frame.GCRF, sk.frame.EME2000, t1, res.pos,
                                                  res.vel)
        err = float(np.linalg.norm(np.asarray(pe) / 1e3 - REF_KM) * 1e3)
        rows.append((f"rel {rel:g}", float(np.median(ts)), res.stats.num_eval, err))
    return sk.utils.version(), rows


def run_apsis(exe=None):
    cmd = [exe] if exe else ["cargo", "run", "--release", "--quiet", "--example", "peer_arc",
                             "--"]
    cmd = cmd + [str(REPS)]
    out = subprocess.run(cmd + APSIS_SETTINGS, cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout
    rows = []
    for line in out.strip().splitlines()[1:]:
        rel, abs_, h, coast, med, n, x, y, z = line.split(",")
        err = float(np.linalg.norm(np.array([float(x), float(y), float(z)]) - REF_KM) * 1e3)
        setting = (f"Störmer-Cowell {coast} s" if float(coast) > 0
                   else f"DOP853 rel {rel} abs {abs_} max {h} s")
        rows.append((setting, float(med), int(n), err))
    return rows


def main():
    ver, sk_rows = run_satkit()
    exes = [e for e in os.environ.get("APSIS_PEER_ARC", "").split(":") if e]
    builds = [(f"apsis ({Path(e).name})", run_apsis(e)) for e in exes] or [("apsis", run_apsis())]
    print(f"EGM96 70x70, 1.25 d, error vs GMAT R2026a; median of {REPS} warm runs\n")
    print("| tool | setting | time s | force evaluations | error m |")
    print("|---|---|---|---|---|")
    for name, rows in builds + [(f"satkit {ver}", sk_rows)]:
        for s, t, n, e in rows:
            print(f"| {name} | {s} | {t:.4f} | {n} | {e:.3f} |")
    for name, ap_rows in builds:
        print(f"\n| satkit setting | satkit s, m | fastest {name} at <= that error | apsis s, m "
              "| ratio |")
        print("|---|---|---|---|---|")
        for s, t, _, e in sk_rows:
            ok = [r for r in ap_rows if r[3] <= e]
            if not ok:
                print(f"| {s} | {t:.4f}, {e:.3f} | none | - | - |")
                continue
            best = min(ok, key=lambda r: r[1])
            print(f"| {s} | {t:.4f}, {e:.3f} | {best[0]} | {best[1]:.4f}, {best[3]:.3f} | "
                  f"{t / best[1]:.2f}x |")


if __name__ == "__main__":
    main()
