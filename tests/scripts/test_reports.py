#!/usr/bin/python3
"""The run reports (tools/dev/bench_loop.py, tools/dev/summarize.py) claim nothing of a loop that did
not run: a bench run whose plant never started gets no row and is listed in failed_runs; a
figure that was not measured prints as '-', not 0; a summary of a failed service is read
without a crash. The services' summaries here are what segway-plant writes for such a run
(the common fields of service/outcome.h)."""
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import types

ROOT = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print(f"FAIL: {what}")


spec = importlib.util.spec_from_file_location("bench_loop", os.path.join(ROOT, "tools/dev/bench_loop.py"))
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)

common = {"config_digest": None, "cpu_seconds": 0.05, "events_dropped": 0}
no_peer_plant = dict(common, process="plant", outcome="no_peer", exit_code=1, loop_ran=False, stabilized=False,
                     reason="no controller matched within 30000 ms: the loop never started", states_published=0,
                     wall_seconds=0.0, deadline_misses={}, rtt_us={"count": 0, "p50": None})
no_peer_ctl = dict(common, process="controller", outcome="no_peer", exit_code=0, reason="no plant state received",
                   deadline_misses={})
no_peer_sup = dict(common, process="supervisor", outcome="no_peer", exit_code=0, reason="no plant state seen",
                   deadline_misses={"segway/state": 0}, liveliness_changes={"segway/state": 0}, final_mode="DEGRADED",
                   safe_stop_reason="", mode_changes=0, mode_seconds={"RUN": 0, "DEGRADED": 0, "SAFE_STOP": 0},
                   max_margin=None, states_seen=0)

with tempfile.TemporaryDirectory() as tmp:
    # 1. bench_loop: launch.sh "ran" a loop whose plant never matched a controller.
    def fake_run(args, **kw):
        run = args[2]
        os.makedirs(run, exist_ok=True)
        for name, j in (("plant", no_peer_plant), ("controller", no_peer_ctl), ("supervisor", no_peer_sup)):
            json.dump(j, open(os.path.join(run, name + ".json"), "w"))
        return types.SimpleNamespace(returncode=1, stdout="", stderr="")

    class FakePopen:  # launch.sh run, as loop_run starts it
        def __init__(self, args, **kw):
            self.returncode = fake_run(args).returncode

        def communicate(self, timeout=None):
            return "", ""

        def kill(self):
            pass

    bench.subprocess = types.SimpleNamespace(run=fake_run, Popen=FakePopen, PIPE=-1, STDOUT=-2,
                                             TimeoutExpired=Exception)
    lp = bench.loop_run(1000, 1, 0, "default", 232, os.path.join(tmp, "loop"), [])
    check(lp is None, f"bench_loop made a row of a loop that did not run: {lp}")
    check(len(bench.FAILED) == 1 and bench.FAILED[0]["outcome"] == "no_peer" and "never started" in bench.FAILED[0]["reason"],
          f"bench_loop did not list the run that did not run: {bench.FAILED}")

    # 2. bench_loop --markdown: a figure that was not measured is '-', never 0.
    row = {"hz": 1000, "rtt_us": {k: None for k in ("p50", "p90", "p99", "p999", "max")}, "unanswered_fraction": None,
           "missed_periods_fraction": None, "deadline_misses": {"plant": 0}, "stages_us": {},
           "wakeup_jitter_us": {"p50": None, "p99": None}, "cpu_percent": {"plant": None, "controller": None, "supervisor": None},
           "baseline_p50_ratio": {"raw_udp": None, "fastdds_pingpong": None},
           "baselines": {"raw_udp": None, "fastdds_pingpong": None, "timer_wakeup": None}}
    md = bench.markdown({"rates": [row], "variants": [], "settings": {"seconds": 1}})
    line = [l for l in md.splitlines() if l.startswith("| default | 1000")][0]
    check("| - % | - % |" in line and "- / - / -" in line, f"unmeasured figures printed as numbers: {line}")

    # 3. summarize.py: the plant's loop did not run -> outcome and reason, no figures, exit 1.
    run = os.path.join(tmp, "run")
    os.makedirs(run)
    for name, j in (("plant", no_peer_plant), ("controller", no_peer_ctl), ("supervisor", no_peer_sup)):
        json.dump(j, open(os.path.join(run, name + ".json"), "w"))
    out = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tools/dev/summarize.py"), run], capture_output=True, text=True)
    check(out.returncode == 1, f"summarize.py exited {out.returncode} for a loop that did not run: {out.stdout}{out.stderr}")
    check("outcome: no_peer" in out.stdout, f"summarize.py did not say the outcome: {out.stdout}")
    s = json.load(open(os.path.join(run, "summary.json")))
    check(s["outcome"] == "no_peer" and s["stabilized"] is False and "rtt_us" not in s, f"summary.json claims a result: {s}")

    # 4. summarize.py: a loop that ran, beside a controller whose summary is a failure's.
    ran = dict(no_peer_plant, outcome="fell", exit_code=4, loop_ran=True, reason="a link passed horizontal", fell=True,
               states_published=10, max_abs_phi1_deg=95.0, max_abs_phi2_deg=3.0,
               final_state={"t": 0.01, "phi0": 0, "phi1_deg": 95.0, "phi2_deg": 3.0, "omega0": 0, "omega1": 0, "omega2": 0},
               rtt_us={"count": 0, "p50": None, "p99": None, "max": None}, deadline_misses={"segway/command": 0},
               liveliness_changes={}, commands_applied=0, commands_rejected={"stale": 0}, stale_periods=10,
               saturated_periods=0, loop_overruns=0, safe_stop=False, backend={"name": "simulated"}, backend_fault=None)
    json.dump(ran, open(os.path.join(run, "plant.json"), "w"))
    json.dump(dict(common, process="controller", outcome="error", exit_code=1, reason="DDS entities refused"),
              open(os.path.join(run, "controller.json"), "w"))
    out = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tools/dev/summarize.py"), run], capture_output=True, text=True)
    check(out.returncode == 0, f"summarize.py failed on a failed controller's summary: {out.stderr}")
    check("outcome: fell" in out.stdout and "stabilized: NO" in out.stdout and "controller: error" in out.stdout,
          f"summarize.py hid how the run ended: {out.stdout}")
    check("max controllability margin n/a" in out.stdout and "supervisor: no_peer" in out.stdout,
          f"summarize.py printed a margin nobody measured: {out.stdout}")

print(f"test_reports: {len(failures)} failures")
sys.exit(1 if failures else 0)
