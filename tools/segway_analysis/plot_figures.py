#!/usr/bin/python3
"""PNG figures for segway-analysis and for demo runs (Debian's python3-matplotlib).

Usage: plot_figures.py KIND CSV PNG [--title T]
KIND: limit-angle (Fig. 3), transient (Fig. 4), doa (Fig. 2), domain, spring, telemetry (a demo run),
sensors (segway-analysis sensors: basin against encoder resolution and IMU noise), rider (rider-study).
"""
import argparse
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"plot_figures: {path} has no rows")
    return rows


def col(rows, name):
    return [float(r[name]) for r in rows]


def finish(fig, ax, png, dpi=120):
    """Grid, legend, layout, and the PNG."""
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=dpi)


def limit_angle(rows, png, title):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    b0s = sorted({float(r["b0"]) for r in rows})
    for i, b0 in enumerate(b0s):
        sub = [r for r in rows if float(r["b0"]) == b0]
        finite = [r for r in sub if r["c0"] != "inf" and r["limit_angle_deg"] != "nan"]
        rigid = [r for r in sub if r["c0"] == "inf"]
        line, = ax.plot(col(finite, "c0"), col(finite, "limit_angle_deg"), marker="o", ms=3,
                        label=f"{i + 1}) b0 = {b0:g} N·m·s")
        if rigid and i == 0:
            ax.axhline(float(rigid[0]["limit_angle_deg"]), color="gray", ls="--",
                       label=f"c0 → ∞ asymptote: {float(rigid[0]['limit_angle_deg']):.2f}°")
    ax.set_xlabel("inter-link stiffness c0 [N·m/rad]")
    ax.set_ylabel("limit angle φ1⁰ [deg]")
    ax.set_title(title or "Fig. 3: limit angle of the first link against the joint stiffness")
    finish(fig, ax, png)


def limit_speed(rows, png, title):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    v = col(rows, "speed")
    ax.plot(v, col(rows, "limit_positive_deg"), marker="o", ms=3, label="φ1 > 0 side")
    ax.plot(v, col(rows, "limit_negative_deg"), marker="s", ms=3, label="φ1 < 0 side")
    ax.plot(v, col(rows, "narrow_deg"), color="black", lw=2, alpha=0.35, label="narrow side")
    ax.set_xlabel("steady speed v of the wheel centre [m/s]")
    ax.set_ylabel("limit angle about the steady motion [deg]")
    ax.set_title(title or "limit angle on each side of a steady motion against its speed")
    finish(fig, ax, png)


def drive(rows, png, title, R=0.2):
    """A driving run from the plant's telemetry: speed and position of the wheel centre, the
    links' angles and the voltage against time."""
    t = col(rows, "t")
    v = [-R * w for w in col(rows, "omega0")]
    x = [-R * p for p in col(rows, "phi0")]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    ax[0].plot(t, v, label="speed v = -R·ω0 [m/s]")
    ax[0].plot(t, x, label="position x_O = -R·φ0 [m]")
    ax[0].legend()
    ax[0].grid(True, alpha=0.3)
    ax[1].plot(t, [math.degrees(a) for a in col(rows, "phi1")], label="φ1 [deg]")
    ax[1].plot(t, [math.degrees(a) for a in col(rows, "phi2")], label="φ2 [deg]")
    ax[1].legend()
    ax[1].grid(True, alpha=0.3)
    ax[2].plot(t, col(rows, "u"), label="u [V]", color="C3")
    ax[2].set_xlabel("plant time t [s]")
    ax[2].legend()
    ax[2].grid(True, alpha=0.3)
    ax[0].set_title(title or "driving at a commanded speed")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def transient(rows, png, title):
    t = col(rows, "t")
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    axes[0].plot(t, col(rows, "phi1_deg"), label="φ1")
    axes[0].plot(t, col(rows, "phi2_deg"), label="φ2")
    axes[0].set_ylabel("angle [deg]")
    axes[1].plot(t, col(rows, "phi0"), label="φ0 (wheel)")
    axes[1].set_ylabel("φ0 [rad]")
    for name, lab in (("omega0", "ω0"), ("omega1", "ω1"), ("omega2", "ω2")):
        axes[2].plot(t, col(rows, name), label=lab)
    axes[2].set_ylabel("rate [rad/s]")
    axes[3].plot(t, col(rows, "u"), color="k", label="u")
    if rows and "rec_phi1_deg" in rows[0]:  # transient --from: the recorded run beside the model
        axes[0].plot(t, col(rows, "rec_phi1_deg"), "--", label="φ1 recorded")
        axes[0].plot(t, col(rows, "rec_phi2_deg"), "--", label="φ2 recorded")
        axes[1].plot(t, col(rows, "rec_phi0"), "--", label="φ0 recorded")
        axes[3].plot(t, col(rows, "rec_u"), "--", color="tab:red", label="u recorded")
        title = title or "the model's prediction (solid) against the recorded run (dashed)"
    axes[3].set_ylabel("voltage [V]")
    axes[3].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    axes[0].set_title(title or "Fig. 4: transient of the nonlinear closed loop")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def doa(rows, png, title, column="success", label="basin of attraction (simulated)"):
    phi = sorted({float(r["phi1_deg"]) for r in rows})
    om = sorted({float(r["omega1"]) for r in rows})
    n, m = len(phi), len(om)
    succ = [[0.0] * n for _ in range(m)]
    strip = [[0.0] * n for _ in range(m)]
    for k, r in enumerate(rows):
        j, i = divmod(k, n)
        succ[j][i] = float(r[column])
        strip[j][i] = float(r["inside_strip"])
    fig, ax = plt.subplots(figsize=(7, 5.5))
    ax.contourf(phi, om, succ, levels=[0.5, 1.5], colors=["tab:green"], alpha=0.55)
    ax.contour(phi, om, strip, levels=[0.5], colors=["tab:red"], linewidths=2)
    ax.plot([], [], color="tab:green", lw=8, alpha=0.55, label=label)
    ax.plot([], [], color="tab:red", lw=2, label="controllability strip |e·q| < u0|β|/λ1")
    ax.set_xlabel("φ1 [deg]")
    ax.set_ylabel("ω1 [rad/s]")
    ax.set_title(title or "Fig. 2: controllability domain and basin of attraction", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def domain(rows, png, title):
    doa(rows, png, title, "recoverable", "recoverable by some |u| <= u0 (nonlinear model)")


def spring(rows, png, title):
    """Fig. 3-style: basin coverage of the strip against c0, one curve per b0 and law."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=False)
    laws = list(dict.fromkeys(r["law"].split(" tuned")[0] + (" tuned" if "tuned" in r["law"] else "") for r in rows))
    b0s = sorted({float(r["b0"]) for r in rows})
    styles = ["-", "--", ":"]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for li, law in enumerate(laws):
        for bi, b0 in enumerate(b0s):
            sub = [r for r in rows if float(r["b0"]) == b0 and
                   (r["law"] == law or (law.endswith(" tuned") and r["law"].startswith(law)))]
            sub.sort(key=lambda r: float(r["c0"]))
            c0 = [float(r["c0"]) for r in sub]
            axes[0].plot(c0, [float(r["coverage_strip"]) for r in sub], styles[bi % 3], marker="o", ms=3,
                         color=colors[li % len(colors)], label=f"{law}, b0 = {b0:g}")
            basin_area = [float(r["basin_points"]) / max(1.0, float(r["domain_points"])) * float(r["domain_area"])
                          for r in sub]
            axes[1].plot(c0, basin_area, styles[bi % 3], marker="o", ms=3, color=colors[li % len(colors)])
    for bi, b0 in enumerate(b0s):
        sub = sorted({(float(r["c0"]), float(r["domain_area"])) for r in rows if float(r["b0"]) == b0})
        axes[1].plot([a for a, _ in sub], [b for _, b in sub], styles[bi % 3], color="k", lw=2,
                     label=f"nonlinear domain, b0 = {b0:g}")
    axes[0].set_xlabel("c0 [N·m/rad]")
    axes[0].set_ylabel("basin / controllability strip")
    axes[0].set_title("basin coverage of the strip (grid points)", fontsize=9)
    axes[1].set_xlabel("c0 [N·m/rad]")
    axes[1].set_ylabel("area in the (φ1, ω1) plane [rad²/s]")
    axes[1].set_title("area: nonlinear domain (black) and each law's basin", fontsize=9)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=6, ncol=2, loc="lower left")
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle(title or "Spring study: how c0 and b0 change what a bounded voltage can catch", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def rider(rows, png, title):
    """Rider study: limit angle and unstable eigenvalues against m2; areas of the region, the
    nonlinear domain and each law's basin (a refused law has no points)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    masses = sorted({float(r["m2"]) for r in rows if r["limit_angle_deg"] != "nan"})
    first = {}
    for r in rows:
        first.setdefault(float(r["m2"]), r)
    plant = [first[m] for m in masses]
    ax = axes[0]
    ax.plot(masses, [float(r["limit_angle_deg"]) for r in plant], "o-", color="C0", label="limit angle φ1⁰")
    ax.set_xlabel("rider mass m2 [kg]")
    ax.set_ylabel("limit angle φ1⁰ [deg]", color="C0")
    ax.grid(True, alpha=0.3)
    tw = ax.twinx()
    tw.plot(masses, [float(r["lambda_a_re"]) for r in plant], "s--", color="C3", ms=4, label="λ (fast)")
    tw.plot(masses, [float(r["lambda_b_re"]) for r in plant], "^--", color="C1", ms=4, label="λ (second)")
    tw.set_ylabel("unstable eigenvalues (real part) [1/s]")
    ax.legend(loc="lower left", fontsize=7)
    tw.legend(loc="upper right", fontsize=7)
    ax.set_title("limit angle and unstable eigenvalues", fontsize=9)
    ax = axes[1]
    ax.plot(masses, [float(r["region_grid_area"]) for r in plant], "-", color="k", lw=2,
            label="linear null-controllable region (in the window)")
    ax.plot(masses, [float(r["domain_area"]) for r in plant], "--", color="k", lw=2,
            label="nonlinear domain (inner estimate)")
    laws = list(dict.fromkeys(r["law"] for r in rows if r["law"]))
    for i, law in enumerate(laws):
        sub = sorted((float(r["m2"]), float(r["basin_area"])) for r in rows
                     if r["law"] == law and r["basin_area"] != "nan")
        if sub:
            ax.plot([a for a, _ in sub], [b for _, b in sub], "o-", ms=3, color=f"C{i}", label=f"{law} basin")
    ax.set_xlabel("rider mass m2 [kg]")
    ax.set_ylabel("area in the (φ1, ω1) plane [rad²/s]")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("areas on each plant's grid (±1.5 φ1⁰ × ±1.5 ω1⁰)", fontsize=9)
    fig.suptitle(title or "Rider study: what a bounded voltage can catch as the rider gets heavier", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def telemetry(rows, png, title):
    t = col(rows, "t")
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    axes[0].plot(t, [math.degrees(v) for v in col(rows, "phi1")], label="φ1")
    axes[0].plot(t, [math.degrees(v) for v in col(rows, "phi2")], label="φ2")
    axes[0].set_ylabel("angle [deg]")
    axes[1].plot(t, col(rows, "omega0"), label="ω0")
    axes[1].plot(t, col(rows, "omega1"), label="ω1")
    axes[1].plot(t, col(rows, "omega2"), label="ω2")
    axes[1].set_ylabel("rate [rad/s]")
    axes[2].plot(t, col(rows, "u"), color="k", label="u applied")
    axes[2].set_ylabel("voltage [V]")
    rtt = [(a, float(r["rtt_us"])) for a, r in zip(t, rows) if r["rtt_us"] not in ("", "nan")]
    if rtt:
        axes[3].plot([a for a, _ in rtt], [b for _, b in rtt], ".", ms=1, label="loop round trip")
    axes[3].set_ylabel("RTT [µs]")
    axes[3].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    axes[0].set_title(title or "Three-process run over Fast DDS")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def sensors(rows, png, title):
    """Heat maps over wheel-encoder resolution x IMU noise: the fraction caught as a ratio to the
    ideal board, and the largest initial lean caught on the line omega1 = 0."""
    ideal = [r for r in rows if r["ideal"] == "1"]
    cells = [r for r in rows if r["ideal"] != "1"]
    cprs = sorted({int(r["wheel_cpr"]) for r in cells})
    sigmas = sorted({float(r["imu_noise_rad"]) for r in cells})
    noisy = [r for r in cells if float(r["imu_noise_rad"]) > 0]
    factor = float(noisy[0]["imu_rate_noise_rad_s"]) / float(noisy[0]["imu_noise_rad"]) if noisy else 0.0
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    panels = (("ratio", "caught / ideal board's caught", 0.0, 1.0, "{:.2f}"),
              ("phi1_max_deg", "largest φ1 caught on ω1 = 0 [deg]", 0.0,
               float(ideal[0]["phi1_max_deg"]) if ideal else None, "{:.1f}"))
    for ax, (key, label, vmin, vmax, fmt) in zip(axes, panels):
        grid = [[float("nan")] * len(sigmas) for _ in cprs]
        for r in cells:
            grid[cprs.index(int(r["wheel_cpr"]))][sigmas.index(float(r["imu_noise_rad"]))] = float(r[key])
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
        for i in range(len(cprs)):
            for j in range(len(sigmas)):
                v = grid[i][j]
                ax.text(j, i, fmt.format(v), ha="center", va="center", fontsize=9,
                        color="white" if v < 0.5 * (vmax or 1.0) else "black")
        ax.set_xticks(range(len(sigmas)), [f"{s:g}" for s in sigmas])
        ax.set_yticks(range(len(cprs)), [str(c) for c in cprs])
        ax.set_xlabel(f"IMU angle noise σ [rad] (rate noise {factor:g}σ rad/s)")
        ax.set_ylabel("wheel encoder [counts/rev] (joint: " + ("2×" if all(
            int(r["joint_cpr"]) == 2 * int(r["wheel_cpr"]) for r in cells) else "see the table") + ")")
        ax.set_title(label, fontsize=9)
        fig.colorbar(im, ax=ax)
    fig.suptitle(title or "How the board's sensors shape the basin", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["limit-angle", "transient", "doa", "domain", "spring", "telemetry",
                                       "sensors", "rider", "limit-speed", "drive"])
    ap.add_argument("csv")
    ap.add_argument("png")
    ap.add_argument("--title", default="")
    ap.add_argument("--radius", type=float, default=0.2, help="drive: the wheel radius R [m]")
    a = ap.parse_args()
    rows = read(a.csv)
    if a.kind == "drive":
        drive(rows, a.png, a.title, R=a.radius)
        return
    {"limit-angle": limit_angle, "transient": transient, "doa": doa, "domain": domain, "spring": spring,
     "telemetry": telemetry, "sensors": sensors, "rider": rider, "limit-speed": limit_speed}[a.kind](
        rows, a.png, a.title)


if __name__ == "__main__":
    main()
