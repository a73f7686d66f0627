#!/usr/bin/env python3
"""Run apsis's exported Table 2 campaign in GMAT and compare with apsis (issue 7, must-show 3).

Needs gmatpy 0.2.1 (GMAT R2026a engine, CPython >= 3.12):
    bash /work/shared/peers/gmat/install_gmatpy.sh VENV
    VENV/bin/python tests/interop/gmat_run_campaign.py [--dir results/fermi-2022-table2/gmat]

The folder holds `campaign.script` and `apsis_expected.csv`, both written by
`apsis::campaign::gmat_export::gmat_export` (regenerate with
`cargo test --test campaign_gmat_export -- --ignored write_table2_gmat_script`).
The script is run unchanged from the repository root (its CSSI path is relative to it);
GMAT writes `campaign_report.txt` beside the script. This program then compares every
report row (start, each burn start and end, end) with apsis's and writes `comparison.txt`.
Exit status 1 when the final orbit differs by 1 km or more (position, osculating or mean
perigee/apogee radius, semi-major axis).
"""
import argparse
import csv
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
R_EARTH_KM = 6378.1363  # apsis constants::R_EARTH_KM, for altitudes
TOL_KM = 1.0  # issue 7: the same final orbit within 1 km
# Issue 24 item 7: bounds within about 10x of what is achieved (comparison.txt of the
# R2026a run: 9.1 m in position, 0.02 m in osculating and mean SMA at the end, 0.23 m in
# a mean or osculating apsis radius over all rows), each within the 1 km.
FINAL_TOL_KM = {
    "position": 0.1,
    "osculating SMA": 2e-4,
    "mean SMA": 2e-4,
    "mean perigee": 2e-3,
    "mean apogee": 2e-3,
    "osculating perigee": 2e-3,
    "osculating apogee": 2e-3,
}

# Columns of the script's ReportFile (the `% RF columns:` line of campaign.script).
GMAT_COLUMNS = ["utc", "utc_mjd", "x", "y", "z", "vx", "vy", "vz", "sma", "ecc", "mass", "fuel",
                "pressure", "elapsed", "mean_sma", "mean_ecc", "rad_per", "rad_apo"]


def read_gmat(path):
    rows = []
    with open(path) as fh:
        for line in fh:
            parts = [p.strip() for p in line.split(",")]
            if len(parts) != len(GMAT_COLUMNS):
                raise SystemExit(f"{path}: unexpected row {line!r}")
            row = {"utc": parts[0]}
            row.update({k: float(v) for k, v in zip(GMAT_COLUMNS[1:], parts[1:])})
            rows.append(row)
    return rows


def read_apsis(path):
    with open(path) as fh:
        return [{k: (v if k in ("label", "utc_iso", "utc_gmat") else float(v)) for k, v in r.items()}
                for r in csv.DictReader(fh)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dir", default=str(ROOT / "results/fermi-2022-table2/gmat"))
    args = ap.parse_args()
    folder = Path(args.dir).resolve()
    script = folder / "campaign.script"
    report = folder / "campaign_report.txt"
    if report.exists():
        report.unlink()

    import gmatpy
    os.chdir(ROOT)  # the script's CSSI path is relative to the repository root
    t0 = time.perf_counter()
    gmatpy.epoch_mjd("2022-08-07T04:36:09Z")  # engine setup
    t1 = time.perf_counter()
    gmatpy.run_script(script, outputs={"Sat": ("X",)})
    t2 = time.perf_counter()

    g = read_gmat(report)
    a = read_apsis(folder / "apsis_expected.csv")
    if len(g) != len(a):
        raise SystemExit(f"GMAT wrote {len(g)} rows, apsis expects {len(a)}")

    out = [f"GMAT R2026a (gmatpy {getattr(gmatpy, '__version__', '?')}) run of {script.relative_to(ROOT)}",
           f"engine setup {t1 - t0:.2f} s, script {t2 - t1:.2f} s",
           "",
           "Differences GMAT - apsis at every report row (dr km, dv m/s; SMA, radii km; fuel kg):",
           f"{'row':<14} {'GMAT UTC':<25} {'|dr|':>9} {'|dv|':>9} {'dSMA osc':>9} {'dSMA mean':>10} "
           f"{'dECC mean':>10} {'dRp mean':>9} {'dRa mean':>9} {'dRp osc':>9} {'dRa osc':>9} {'dfuel':>10}"]
    worst = {}
    for gr, ar in zip(g, a):
        dr = math.dist((gr["x"], gr["y"], gr["z"]), (ar["x_km"], ar["y_km"], ar["z_km"]))
        dv = 1e3 * math.dist((gr["vx"], gr["vy"], gr["vz"]), (ar["vx_kms"], ar["vy_kms"], ar["vz_kms"]))
        d = {
            "dr_km": dr, "dv_ms": dv,
            "dsma_osc_km": gr["sma"] - ar["sma_km"],
            "dsma_mean_km": gr["mean_sma"] - ar["brouwer_short_sma_km"],
            "decc_mean": gr["mean_ecc"] - ar["brouwer_short_ecc"],
            "drp_mean_km": gr["mean_sma"] * (1 - gr["mean_ecc"])
            - ar["brouwer_short_sma_km"] * (1 - ar["brouwer_short_ecc"]),
            "dra_mean_km": gr["mean_sma"] * (1 + gr["mean_ecc"])
            - ar["brouwer_short_sma_km"] * (1 + ar["brouwer_short_ecc"]),
            "drp_osc_km": gr["rad_per"] - ar["sma_km"] * (1 - ar["ecc"]),
            "dra_osc_km": gr["rad_apo"] - ar["sma_km"] * (1 + ar["ecc"]),
            "dfuel_kg": gr["fuel"] - ar["fuel_kg"],
        }
        assert abs(gr["elapsed"] - ar["elapsed_s"]) < 1e-3 or ar["label"] == "start", (gr, ar)
        for k, v in d.items():
            worst[k] = max(worst.get(k, 0.0), abs(v))
        out.append(f"{ar['label']:<14} {gr['utc']:<25} {dr:9.4f} {dv:9.5f} {d['dsma_osc_km']:9.4f} "
                   f"{d['dsma_mean_km']:10.4f} {d['decc_mean']:10.2e} {d['drp_mean_km']:9.4f} "
                   f"{d['dra_mean_km']:9.4f} {d['drp_osc_km']:9.4f} {d['dra_osc_km']:9.4f} {d['dfuel_kg']:10.6f}")
    gf, af = g[-1], a[-1]
    hp = lambda sma, e: sma * (1 - e) - R_EARTH_KM
    ha = lambda sma, e: sma * (1 + e) - R_EARTH_KM
    fuel0 = a[0]["fuel_kg"]
    out += ["",
            f"Final orbit at {gf['utc']} UTC (GMAT) / {af['utc_gmat']} UTC (apsis):",
            f"  state GMAT  {gf['x']:.6f} {gf['y']:.6f} {gf['z']:.6f} km  {gf['vx']:.9f} {gf['vy']:.9f} {gf['vz']:.9f} km/s",
            f"  state apsis {af['x_km']:.6f} {af['y_km']:.6f} {af['z_km']:.6f} km  {af['vx_kms']:.9f} {af['vy_kms']:.9f} {af['vz_kms']:.9f} km/s",
            f"  osculating SMA {gf['sma']:.6f} / {af['sma_km']:.6f} km, ECC {gf['ecc']:.8f} / {af['ecc']:.8f}",
            f"  mean (Brouwer short) SMA {gf['mean_sma']:.6f} / {af['brouwer_short_sma_km']:.6f} km, "
            f"ECC {gf['mean_ecc']:.8f} / {af['brouwer_short_ecc']:.8f}",
            f"  mean perigee x apogee altitude {hp(gf['mean_sma'], gf['mean_ecc']):.4f} x {ha(gf['mean_sma'], gf['mean_ecc']):.4f} km"
            f" / {hp(af['brouwer_short_sma_km'], af['brouwer_short_ecc']):.4f} x {ha(af['brouwer_short_sma_km'], af['brouwer_short_ecc']):.4f} km",
            f"  osculating perigee x apogee radius {gf['rad_per']:.4f} x {gf['rad_apo']:.4f} km"
            f" / {af['sma_km'] * (1 - af['ecc']):.4f} x {af['sma_km'] * (1 + af['ecc']):.4f} km",
            f"  fuel used {fuel0 - gf['fuel']:.6f} / {fuel0 - af['fuel_kg']:.6f} kg, tank {gf['pressure']:.4f} / {af['pressure_kpa']:.4f} kPa",
            "",
            "Worst over all rows: " + ", ".join(f"{k} {v:.3g}" for k, v in worst.items())]
    final = {
        "position": math.dist((gf["x"], gf["y"], gf["z"]), (af["x_km"], af["y_km"], af["z_km"])),
        "osculating SMA": abs(gf["sma"] - af["sma_km"]),
        "mean SMA": abs(gf["mean_sma"] - af["brouwer_short_sma_km"]),
        "mean perigee": abs(hp(gf["mean_sma"], gf["mean_ecc"]) - hp(af["brouwer_short_sma_km"], af["brouwer_short_ecc"])),
        "mean apogee": abs(ha(gf["mean_sma"], gf["mean_ecc"]) - ha(af["brouwer_short_sma_km"], af["brouwer_short_ecc"])),
        "osculating perigee": abs(gf["rad_per"] - af["sma_km"] * (1 - af["ecc"])),
        "osculating apogee": abs(gf["rad_apo"] - af["sma_km"] * (1 + af["ecc"])),
    }
    bad = [k for k, v in final.items() if not v < TOL_KM]
    out.append(f"Final orbit within {TOL_KM} km: " + ("YES" if not bad else "NO (" + ", ".join(bad) + ")"))
    tight = [f"{k} {v:.3g} km (bound {FINAL_TOL_KM[k]:g})" for k, v in final.items() if not v < FINAL_TOL_KM[k]]
    out.append("Final orbit within the regression bounds (about 10x of the R2026a run): "
               + ("YES" if not tight else "NO (" + ", ".join(tight) + ")"))
    bad += tight
    text = "\n".join(out) + "\n"
    (folder / "comparison.txt").write_text(text)
    print(text, end="")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
