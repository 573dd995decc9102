#!/usr/bin/python3
"""Merges the services' summaries of a run into RUN/summary.json, draws its PNG plots and
prints a short human summary. Usage: summarize.py RUN_DIR [--note TEXT]"""
import argparse
import json
import math
import os
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
plot = os.path.join(here, "..", "tools", "segway_analysis", "plot_figures.py")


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
    with open(os.path.join(run, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")

    tel = os.path.join(run, "telemetry.csv")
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
    for n in a.note:
        print(f"  note: {n}")
    print(f"  files: {run}/summary.json, telemetry.csv, telemetry.png, *.jsonl (events), *.log")


if __name__ == "__main__":
    main()
