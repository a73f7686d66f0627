"""The paper's Table 2 campaign from Python, beside the paper (Yu, Williams & Carpenter,
*Designing a Potential NASA Fermi Orbit Change*, Table 2).

Runs `apsis.evaluate` on problems/fermi-2022-table2.toml (the five burns with the full
Table 1 force model and the blow-down tank), prints the burns beside Table 2 and plots
the post-burn perigee and apogee altitudes and the fuel of each burn, apsis against the
paper, with matplotlib:

    python examples/table2_campaign.py [OUTPUT.png]     # default examples/table2_campaign.png

Needs the `apsis` package (`pip install ./python`) and matplotlib.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a file, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import apsis  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

# Paper Table 2, one row per burn: type, duration s, fuel kg, post-burn perigee and
# apogee altitude km (durations of burns 3-5: the table's minutes times 60).
TABLE2 = [
    ("PR", 10.0, 1.149, 508.1, 526.0),
    ("PR", 20.0, 2.242, 512.2, 526.0),
    ("PR", 70.8, 7.521, 526.0, 526.0),
    ("AR", 197.4, 20.033, 526.0, 563.0),
    ("PR", 208.8, 19.915, 563.0, 563.0),
]


def run():
    """The Table 2 campaign flown by apsis: its `evaluate` document (a dict)."""
    return apsis.evaluate(REPO / "problems/fermi-2022-table2.toml")


def plot(report, path):
    burns = report["burns"]
    n = np.arange(1, len(burns) + 1)
    paper = np.array([row[1:] for row in TABLE2])
    fig, (alt, fuel) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    alt.plot(n, [b["post_perigee_alt_km"] for b in burns], "o-", color="C0", label="perigee, apsis")
    alt.plot(n, [b["post_apogee_alt_km"] for b in burns], "s-", color="C1", label="apogee, apsis")
    alt.plot(n, paper[:, 2], "x", color="k", ms=9, label="Table 2 (paper)")
    alt.plot(n, paper[:, 3], "x", color="k", ms=9)
    alt.set_xticks(n, [f"{i}\n{b['type']}" for i, b in zip(n, burns)])
    alt.set_xlabel("burn")
    alt.set_ylabel("altitude after the burn (km, mean)")
    alt.set_title("Fermi orbit raise: post-burn apsides")
    alt.grid(alpha=0.3)
    alt.legend()
    w = 0.38
    fuel.bar(n - w / 2, [b["fuel_kg"] for b in burns], w, label=f"apsis ({report['total_fuel_kg']:.2f} kg)")
    fuel.bar(n + w / 2, paper[:, 1], w, color="0.6", label=f"Table 2 ({paper[:, 1].sum():.2f} kg)")
    fuel.set_xticks(n)
    fuel.set_xlabel("burn")
    fuel.set_ylabel("fuel (kg)")
    fuel.set_title("Fuel per burn")
    fuel.grid(axis="y", alpha=0.3)
    fuel.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(path=None):
    path = Path(path or Path(__file__).with_suffix(".png"))
    report = run()
    print(" #  type  dur (s) [paper]   fuel (kg) [paper]   perigee x apogee (km) [paper]")
    for b, p in zip(report["burns"], TABLE2):
        print(
            f" {b['index']}  {b['type']}    {b['duration_s']:6.1f} [{p[1]:6.1f}]  "
            f"{b['fuel_kg']:7.3f} [{p[2]:6.3f}]   {b['post_perigee_alt_km']:6.1f} x {b['post_apogee_alt_km']:6.1f} "
            f"[{p[3]:5.1f} x {p[4]:5.1f}]"
        )
    print(f"total fuel {report['total_fuel_kg']:.3f} kg (paper {sum(p[2] for p in TABLE2):.2f} kg)")
    plot(report, path)
    print(f"wrote {path}")
    return report, path


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
