#!/usr/bin/python3
"""Merges the services' summaries of a run into RUN/summary.json, draws its PNG plots and
prints a short human summary. Usage: summarize.py RUN_DIR [--note TEXT]"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
plot = os.path.join(here, "..", "segway_analysis", "plot_figures.py")


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def exit_code(run, name):
    try:
        return int(open(os.path.join(run, name + ".exit")).read().strip())
    except (OSError, ValueError):
        return None


def drive_summary(run, tel, drive, ctl, sup, plant):
    """The drive's run from the plant's telemetry: the distance, the speed error in steady
    cruise (where the profile has held one speed for 3 s; its last 2.5 s), the peak voltage,
    the least margin. The drive's clock started at its drive_start event."""
    # The wheel radius the plant integrated (a simulated plant reports it); a board does not:
    # then the paper's, and the summary says so.
    R = plant.get("backend", {}).get("model", {}).get("R")
    radius_note = None
    if R is None:
        R, radius_note = 0.2, "wheel radius not in the plant's summary: the paper's 0.2 m assumed"
    rows = list(csv.DictReader(open(tel)))
    t = [float(r["t"]) for r in rows]
    v = [-R * float(r["omega0"]) for r in rows]
    x = [-R * float(r["phi0"]) for r in rows]
    u = [abs(float(r["u"])) for r in rows]
    t0 = None
    events = lambda name: [json.loads(l) for l in open(os.path.join(run, name + ".jsonl")) if l.strip()]
    try:
        start = [e["mono_ns"] for e in events("plant") if e["event"] == "loop_start"][0]
        t0 = ([e["mono_ns"] for e in events("drive") if e["event"] == "drive_start"][0] - start) * 1e-9
    except (IndexError, OSError, KeyError):
        t0 = None
    points = []
    if drive.get("profile"):
        points = [tuple(float(c) for c in p.split(":")) for p in drive["profile"].split(",")]
    cruise = None
    if t0 is not None and len(points) >= 2:
        errs = []
        for (ta, va), (tb, vb) in zip(points, points[1:]):
            if va == vb and va != 0 and tb - ta >= 3.0:
                errs += [vi - va for ti, vi in zip(t, v) if t0 + tb - 2.5 <= ti <= t0 + tb]
        if errs:
            cruise = {"max_abs": max(abs(e) for e in errs), "mean": sum(errs) / len(errs), "seconds": len(errs) * 1e-3}
    dist = None
    if len(points) >= 2:
        dist = sum(0.5 * (va + vb) * (tb - ta) for (ta, va), (tb, vb) in zip(points, points[1:]))
    cd = (ctl or {}).get("drive", {})
    mm = (sup or {}).get("max_margin")
    out = {"mode": drive.get("mode"), "profile": drive.get("profile"), "distance_m": x[-1] - x[0],
           "profile_distance_m": None if dist is None else round(dist, 6), "peak_speed": max(abs(s) for s in v),
           "speed_limit": cd.get("speed_limit", float("nan")), "cruise_speed_error": cruise, "peak_voltage": max(u),
           "max_margin": mm if mm is not None else float("nan"),
           "least_margin_to_edge": 1 - mm if mm is not None else float("nan"),
           "clips": cd.get("clips"), "setpoints_lost": cd.get("setpoints_lost"), "figure": None,
           "radius_m": R, "radius_note": radius_note}
    png = os.path.join(run, "drive.png")
    if subprocess.run(["/usr/bin/python3", plot, "drive", tel, png, "--radius", str(R), "--title",
                       f"drive {drive.get('profile') or drive.get('mode')}"], check=False).returncode == 0:
        out["figure"] = png
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--note", action="append", default=[])
    a = ap.parse_args()
    run = a.run
    plant, ctl, sup = (load(os.path.join(run, n + ".json")) for n in ("plant", "controller", "supervisor"))
    if plant is None:
        sys.exit(f"summarize: no plant summary in {run} (see {run}/plant.log)")
    if "outcome" not in plant:
        sys.exit(f"summarize: {run}/plant.json has no outcome: a summary of an older segway-plant?")
    outcomes = {n: (j or {}).get("outcome") for n, j in (("plant", plant), ("controller", ctl), ("supervisor", sup))}
    codes = {n: exit_code(run, n) for n in ("plant", "controller", "supervisor")}
    if not plant.get("loop_ran"):
        # Nothing was measured: say how the run ended, and claim nothing else.
        summary = {"outcome": plant["outcome"], "reason": plant["reason"], "stabilized": False, "loop_ran": False,
                   "outcomes": outcomes, "exit_codes": codes, "notes": a.note}
        with open(os.path.join(run, "summary.json"), "w") as f:
            json.dump(summary, f, indent=2)
            f.write("\n")
        print(f"run: {run}")
        print(f"  outcome: {plant['outcome']}: {plant['reason']}")
        print(f"  nothing was measured; see {run}/plant.log")
        sys.exit(1)
    summary = {
        "outcome": plant["outcome"],
        "reason": plant["reason"],
        "stabilized": plant["stabilized"],
        "loop_ran": True,
        "outcomes": outcomes,
        "max_abs_phi1_deg": plant["max_abs_phi1_deg"],
        "max_abs_phi2_deg": plant["max_abs_phi2_deg"],
        "final_state": plant["final_state"],
        "rtt_us": plant["rtt_us"],
        "deadline_misses": {"plant": plant["deadline_misses"]},
        "liveliness_changes": {"plant": plant["liveliness_changes"]},
        "states_published": plant["states_published"],
        "commands_applied": plant["commands_applied"],
        "commands_rejected": plant["commands_rejected"],
        "stale_periods": plant["stale_periods"],
        "saturated_periods": plant["saturated_periods"],
        "loop_overruns": plant["loop_overruns"],
        "safe_stop": plant["safe_stop"],
        "wall_seconds": plant["wall_seconds"],
        "backend": plant.get("backend", {"name": "simulated"}),
        "backend_fault": plant.get("backend_fault"),
        "exit_codes": codes,
        "notes": a.note,
    }
    board = load(os.path.join(run, "board-sim.json"))
    if board:
        summary["board"] = board
        summary["exit_codes"]["board-sim"] = exit_code(run, "board-sim")
    if ctl and "deadline_misses" in ctl:
        summary["deadline_misses"]["controller"] = ctl["deadline_misses"]
        summary["controller"] = {k: ctl[k] for k in ("states_received", "commands_sent", "states_rejected", "states_lost")}
    if sup and "deadline_misses" in sup:
        summary["deadline_misses"]["supervisor"] = sup["deadline_misses"]
        summary["liveliness_changes"]["supervisor"] = sup["liveliness_changes"]
        summary["supervisor"] = {k: sup[k] for k in ("final_mode", "safe_stop_reason", "mode_changes", "mode_seconds",
                                                     "max_margin")}
    drive = load(os.path.join(run, "drive.json"))
    tel = os.path.join(run, "telemetry.csv")
    if drive and os.path.exists(tel):
        summary["drive"] = drive_summary(run, tel, drive, ctl, sup, plant)
    with open(os.path.join(run, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")

    if os.path.exists(tel):
        subprocess.run(["/usr/bin/python3", plot, "telemetry", tel, os.path.join(run, "telemetry.png")], check=False)

    r = plant["rtt_us"]
    fs = plant["final_state"]
    fmt = lambda v: "n/a" if v is None else f"{v:.0f}"
    print(f"run: {run}")
    if plant["outcome"] != "stabilized":
        print(f"  outcome: {plant['outcome']}: {plant['reason']}")
    print(f"  stabilized: {'yes' if plant['stabilized'] else 'NO'}"
          f"  (max |phi1| = {plant['max_abs_phi1_deg']:.2f} deg, max |phi2| = {plant['max_abs_phi2_deg']:.2f} deg;"
          f" final phi1 = {fs['phi1_deg']:.4f} deg, phi2 = {fs['phi2_deg']:.4f} deg at t = {fs['t']:.2f} s)")
    print(f"  loop: {plant['states_published']} states published, {plant['commands_applied']} commands applied,"
          f" {plant['stale_periods']} periods without a fresh command, {plant['saturated_periods']} saturated, "
          f"{plant['loop_overruns']} overruns")
    print(f"  round trip state->command (plant clock): p50 {fmt(r['p50'])} us, p99 {fmt(r['p99'])} us, max {fmt(r['max'])} us")
    dm = summary["deadline_misses"]
    print("  deadline misses: " + "; ".join(f"{p}: " + ", ".join(f"{t} {n}" for t, n in v.items()) for p, v in dm.items()))
    if sup and "mode_seconds" in sup:
        ms = sup["mode_seconds"]
        mm = "n/a (no state seen)" if sup["max_margin"] is None else f"{sup['max_margin']:.3f}"
        print(f"  supervisor: RUN {ms['RUN']:.2f} s, DEGRADED {ms['DEGRADED']:.2f} s, SAFE_STOP {ms['SAFE_STOP']:.2f} s"
              f" while the plant ran; max controllability margin {mm}"
              + (f", SAFE_STOP: {sup['safe_stop_reason']}" if sup["safe_stop_reason"] else ""))
    be = summary["backend"]
    if be.get("name") == "serial":
        fr = be["frames"]
        print(f"  backend: serial on {be['device']} (protocol v{be['protocol_version']}, {be['baud']} baud):"
              f" {fr['sensor']} sensor frames received, {fr['commands_sent']} commands sent, {fr['crc_errors']} CRC errors,"
              f" {fr['framing_errors']} framing errors, {fr['lost']} lost, board watchdog trips {be['watchdog_trips']}")
        if board:
            print(f"  board emulator: {board.get('frames_sent')} frames sent, {board.get('frames_dropped')} dropped,"
                  f" {board.get('frames_corrupted')} corrupted, {board.get('watchdog_trips')} watchdog trips")
    else:
        print(f"  backend: {be.get('name', 'simulated')}")
    if summary["backend_fault"]:
        f = summary["backend_fault"]
        print(f"  BACKEND FAULT: {f['error']} ({f['detail']})")
    rej = plant["commands_rejected"]
    if any(rej.values()):
        print("  commands rejected: " + ", ".join(f"{k} {v}" for k, v in rej.items()))
    for n in ("controller", "supervisor"):
        if outcomes[n] not in (None, "served", "safe_stop"):
            j = ctl if n == "controller" else sup
            print(f"  {n}: {outcomes[n]}: {j.get('reason', '')}")
    if "drive" in summary:
        d = summary["drive"]
        ce = d["cruise_speed_error"]
        cruise = ("n/a (no cruise of 3 s or more)" if ce is None else
                  f"{ce['max_abs']:.4f} m/s at worst, {ce['mean']:+.4f} m/s on average over {ce['seconds']:.1f} s")
        print(f"  drive: {d['profile'] or d['mode']}: {d['distance_m']:.3f} m covered (the profile: "
              f"{d['profile_distance_m'] if d['profile_distance_m'] is not None else 'n/a'} m), peak speed "
              f"{d['peak_speed']:.3f} m/s (envelope {d['speed_limit']:.3f} m/s), speed error in steady cruise {cruise};"
              f" peak |u| {d['peak_voltage']:.2f} V; least distance to the strip's edge {d['least_margin_to_edge']:.3f}"
              f" (max margin {d['max_margin']:.3f}); setpoints clipped {d['clips']}, lost {d['setpoints_lost']}")
        if d.get("radius_note"):
            print(f"  drive: {d['radius_note']}")
        if d.get("figure"):
            print(f"  drive figure: {d['figure']}")
    for n in a.note:
        print(f"  note: {n}")
    print(f"  files: {run}/summary.json, telemetry.csv, telemetry.png, *.jsonl (events), *.log")


if __name__ == "__main__":
    main()
