#!/usr/bin/python3
"""The loop's round trip at several rates, beside its two baselines run in the same session at
the same rate, priority and payload: a raw UDP ping-pong (bench/udp_pingpong) and a bare Fast
DDS ping-pong with the loop's types and QoS (bench/dds_pingpong). Writes DIR/bench.json
(schema in docs/performance.md), DIR/bench_loop.png, and prints a table.

Called by tools/dev/bench.sh --loop; see --help."""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.path.join(ROOT, "build")
PLANT_STATE_BYTES = 120  # the serialized PlantState (CDR), the UDP baseline's payload


FAILED = []  # loop runs that measured nothing: {"hz", "run_dir", "outcome", "reason"}


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def prefix(rt):
    return ["chrt", "-f", str(rt)] if rt > 0 else []


def rt_permitted(rt):
    return rt == 0 or subprocess.run(["chrt", "-f", str(rt), "true"], capture_output=True).returncode == 0


def dist(d):
    """The rtt_us block of the schema from a service summary or a baseline's output."""
    if "p50_us" in d:  # a baseline
        return {k: d.get(k + "_us") for k in ("p50", "p90", "p99", "p999", "max")}
    return {k: d.get(k) for k in ("p50", "p90", "p99", "p999", "max")}


def baseline(kind, hz, seconds, rt, profile, domain, sets=(), extra=()):
    exe = os.path.join(BUILD, "bench", kind)
    if kind == "udp_pingpong":
        cmd = [exe, "--rate", str(hz), "--duration", str(seconds), "--payload", str(PLANT_STATE_BYTES)]
    else:
        cmd = [exe, "--rate", str(hz), "--duration", str(seconds), "--domain", str(domain), "--qos-profile", profile,
               "--qos-file", os.path.join(ROOT, "deploy", "qos", "segway_qos.xml")]
        if "dds.data_sharing=true" in sets:
            cmd.append("--data-sharing")
        cmd += list(extra)
    if kind == "wakeup_latency":
        cmd = [exe, "--rate", str(hz), "--duration", str(seconds)]
    out = subprocess.run(prefix(rt) + cmd, capture_output=True, text=True, timeout=seconds + 60)
    if out.returncode != 0:
        log(f"  {kind} at {hz} Hz failed ({out.returncode}): {out.stderr.strip()[-300:]}")
        return None
    j = json.loads(out.stdout.strip().splitlines()[-1])
    if kind == "wakeup_latency":
        return {"hz": hz, "late_us": {k: j[k + "_us"] for k in ("p50", "p99", "p999", "max")},
                "later_than_a_period": j["later_than_a_period"]}
    r = {"hz": hz, "rtt_us": dist(j), "lost": j["lost"], "quantiles": j.get("quantiles", [])}
    if "switches" in j:
        r["switches_per_round_trip"] = {side: j["switches"][side]["total"] for side in ("ping", "pong")}
        r["threads"] = j["switches"]
    return r


DDSPERF_LINE = re.compile(r"size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us "
                          r"99% ([\d.]+)us max ([\d.]+)us cnt (\d+)")


def cyclone_baseline(hz, seconds, rt, domain):
    """Cyclone DDS's own ping-pong (Debian's cyclonedds-tools: ddsperf), best effort over UDP
    on loopback as the loop's state and command topics are, with the PlantState's payload, at
    the same rate and priority. ddsperf prints its round-trip statistics once a second; the
    run's p50/p90/p99 are the medians of those per-second figures (the first second, which
    includes matching, left out), max the largest; p99.9 is not printed by ddsperf."""
    exe = shutil.which("ddsperf")
    if not exe:
        log("  ddsperf not installed (tools/dev/install-deps.sh installs cyclonedds-tools): no Cyclone baseline")
        return None
    env = dict(os.environ, CYCLONEDDS_URI="<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
                                          "</General>")
    rate = f"{hz}Hz"
    pong = subprocess.Popen(prefix(rt) + [exe, "-i", str(domain), "-u", "-D", str(int(seconds + 5)), "pong"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        time.sleep(0.5)
        out = subprocess.run(prefix(rt) + [exe, "-i", str(domain), "-u", "-D", str(int(seconds + 1)), "ping", rate, "size",
                                           str(PLANT_STATE_BYTES)], capture_output=True, text=True, timeout=seconds + 30,
                             env=env)
    finally:
        pong.terminate()
        pong.wait()
    rows = [tuple(float(x) for x in m.groups()) for m in DDSPERF_LINE.finditer(out.stdout)]
    if len(rows) < 2:
        log(f"  ddsperf at {hz} Hz measured nothing ({out.returncode}): {(out.stdout + out.stderr).strip()[-300:]}")
        return None
    rows = rows[1:]
    med = lambda i: statistics.median(r[i] for r in rows)
    count = int(sum(r[7] for r in rows))
    return {"hz": hz, "rtt_us": {"p50": med(3), "p90": med(4), "p99": med(5), "p999": None, "max": max(r[6] for r in rows)},
            "lost": max(0, int(round(hz * len(rows))) - count), "count": count, "seconds": len(rows),
            "aggregation": "median of ddsperf's per-second statistics", "quantiles": []}


def observers(url, seconds, run, clients):
    """One browser on the live page and `clients` Foxglove protocol clients, for `seconds`."""
    node = shutil.which("node")
    here = os.path.join(ROOT, "tests", "clients")
    if not node or not os.path.isdir(os.path.join(here, "node_modules")):
        log("bench_loop: the bridge variant needs node and npm ci --prefix tests/clients; none started")
        return []
    procs = [subprocess.Popen([node, os.path.join(here, "browser_view.mjs"), "--url", url.replace("ws://", "http://") + "/",
                               "--seconds", str(seconds)], stdout=open(os.path.join(run, "browser.out"), "w"),
                              stderr=subprocess.STDOUT)]
    for i in range(clients):
        procs.append(subprocess.Popen([node, os.path.join(here, "foxglove_client.mjs"), "--url", url, "--seconds",
                                       str(seconds)], stdout=open(os.path.join(run, f"client{i}.out"), "w"),
                                      stderr=subprocess.STDOUT))
    return procs


def loop_run(hz, seconds, rt, profile, domain, run, sets, observe=False):
    period_us = int(round(1e6 / hz))
    shutil.rmtree(run, ignore_errors=True)
    port = 18000 + domain % 1000
    # Without the bridge unless this is its variant: the loop's own cost, comparable to the
    # runs before the bridge existed. With it: segway-bridge recording and serving the live
    # page to a browser and 20 protocol clients on this machine, all of them up and connected
    # before the loop starts (a browser and 20 Node processes take seconds to start beside a
    # real-time loop) and for the whole of its run.
    sets_args = ["--set", f"loop.period_us={period_us}", "--set", f"loop.deadline_us={period_us + 2000}",
                 "--set", f"loop.command_timeout_us={max(3000, 3 * period_us)}",
                 # near upright: the loop's cost, not the Fig. 4 transient's
                 "--set", "simulation.initial_state.phi1_deg=1", "--set", "simulation.initial_state.phi2_deg=0",
                 "--set", "simulation.initial_state.omega0=0"]
    for s_ in sets:
        sets_args += ["--set", s_]
    args = [os.path.join(ROOT, "deploy", "launch.sh"), "run", run, "--domain", str(domain), "--duration", str(seconds),
            "--rt-priority", str(rt), "--qos-profile", profile, "--no-record", "--"] + sets_args
    bridge_proc, watchers = None, []
    if observe:
        os.makedirs(run, exist_ok=True)
        bridge_proc = subprocess.Popen(["nice", "-n", "-5", os.path.join(ROOT, "build", "bridge_service", "segway-bridge"),
                                   "--config", os.path.join(ROOT, "deploy", "config", "segway.yaml"), "--domain",
                                   str(domain), "--qos-profile", profile, *sets_args, "--port", str(port), "--record",
                                   os.path.join(run, "run.mcap"), "--events", os.path.join(run, "bridge.jsonl"),
                                   "--summary", os.path.join(run, "bridge.json")],
                                  stdout=open(os.path.join(run, "bridge.log"), "w"), stderr=subprocess.STDOUT)
        time.sleep(1)
        watchers = observers(f"ws://127.0.0.1:{port}", seconds + 25, run, 20)
        time.sleep(10)  # every client up and connected
    launch = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        launch.communicate(timeout=seconds + 120)
    except subprocess.TimeoutExpired:
        launch.kill()
        launch.communicate()
    rc = launch.returncode
    if bridge_proc:
        bridge_proc.send_signal(2)
        try:
            bridge_proc.wait(20)
        except subprocess.TimeoutExpired:
            bridge_proc.kill()
    for w in watchers:
        try:
            w.wait(60)
        except subprocess.TimeoutExpired:
            w.kill()
    try:
        p = json.load(open(os.path.join(run, "plant.json")))
        c = json.load(open(os.path.join(run, "controller.json")))
        s = json.load(open(os.path.join(run, "supervisor.json")))
    except (OSError, ValueError) as e:
        log(f"  loop at {hz} Hz: no summaries ({e}); see {run}")
        FAILED.append({"hz": hz, "run_dir": os.path.relpath(run, ROOT), "outcome": None, "reason": f"no summaries ({e})"})
        return None
    states = p["states_published"]
    if not p.get("loop_ran"):
        # No state was measured: report how it ended, and no figure that would read as a result.
        log(f"  loop at {hz} Hz did not run: {p.get('outcome')}: {p.get('reason')}; see {run}")
        FAILED.append({"hz": hz, "run_dir": os.path.relpath(run, ROOT), "outcome": p.get("outcome"),
                       "reason": p.get("reason")})
        return None
    applied = p["commands_applied"]
    wall = p["wall_seconds"]
    misses = {}
    for who, j in (("plant", p), ("controller", c), ("supervisor", s)):
        misses[who] = sum(j["deadline_misses"].values())
    bridge = None
    if observe:
        try:
            b = json.load(open(os.path.join(run, "bridge.json")))
            live = b.get("live", {})
            # over the loop's run: the bridge idles before and after it
            bridge = {"cpu_percent": 100.0 * b["cpu_seconds"] / wall if wall > 0 else None,
                      "clients": live.get("clients"), "frames_sent": live.get("frames_sent"),
                      "frames_per_second": live.get("frames_sent", 0) / wall if wall > 0 else None,
                      "frames_dropped": live.get("frames_dropped"), "recorded": b.get("record", {}).get("messages"),
                      "record_bytes": b.get("record", {}).get("bytes"), "plant_runs": b.get("plant_runs"),
                      "clients_ok": sum(1 for i in range(20)
                                        if '"failures": []' in open(os.path.join(run, f"client{i}.out")).read())
                      if os.path.exists(os.path.join(run, "client0.out")) else 0}
        except (OSError, ValueError, KeyError) as e:
            log(f"  the bridge's summary: {e}")
    return {
        "hz": hz,
        "exit_code": rc,
        "bridge": bridge,
        "outcome": p["outcome"],
        "reason": p["reason"],
        "stabilized": p["stabilized"],
        "states": states,
        "rtt_us": dist(p["rtt_us"]),
        "unanswered_fraction": max(0, states - applied) / states,
        "deadline_misses": misses,
        "wakeup_jitter_us": {"p50": p["wakeup_jitter_us"]["p50"], "p99": p["wakeup_jitter_us"]["p99"]},
        "cpu_percent": {who: (100.0 * j["cpu_seconds"] / wall if wall > 0 and "cpu_seconds" in j else None)
                        for who, j in (("plant", p), ("controller", c), ("supervisor", s))},
        "stages_us": {k: {"p50": v["p50"], "p99": v["p99"]} for k, v in p.get("stages_us", {}).items()},
        "loop_overruns": p["loop_overruns"],
        # periods the plant's own loop did not make (its timer woke more than half a period
        # late): no state was published for them, so they are not in unanswered_fraction
        "missed_periods_fraction": p["loop_overruns"] / (states + p["loop_overruns"]),
        "dispatch": c.get("dispatch"),
        "control_thread": c.get("control_thread"),
        "quantiles": p["rtt_us"].get("quantiles", []),
        "run_dir": os.path.relpath(run, ROOT),
    }


# The parts of the bare round trip, each run on its own (tools/dev/bench.sh --parts): name, QoS
# family, dds_pingpong's flags.
PARTS = [
    ("loop QoS (default family: all UDP loopback; no liveliness lease)", "default", []),
    ("no deadline", "default", ["--no-deadline"]),
    ("liveliness MANUAL_BY_TOPIC, 100 ms lease (the loop's until 2026-12-24)", "default", ["--liveliness", "manual"]),
    ("liveliness AUTOMATIC, 100 ms lease", "default", ["--liveliness", "automatic"]),
    ("Fast DDS's threads at normal priority, the delivering ones adopted", "default", ["--housekeeping"]),
    ("data-sharing on (dds.data_sharing: true)", "default", ["--data-sharing"]),
    ("shared-memory transport", "default", ["--shm-transport"]),
    ("WaitSet on the pong", "default", ["--waitset", "pong"]),
    ("WaitSet on the ping", "default", ["--waitset", "ping"]),
    ("WaitSet on both", "default", ["--waitset", "both"]),
    ("no deadline, data-sharing on", "default", ["--no-deadline", "--data-sharing"]),
    ("udp family: loop QoS", "udp", []),
    ("udp family: no deadline", "udp", ["--no-deadline"]),
]


def run_parts(hz, seconds, rt, rounds, domain, out_dir):
    """Each part of PARTS, raw UDP and Cyclone's ddsperf, `rounds` times in turn (the machine's
    noise moves between minutes, so every variant is measured in each round). Writes
    OUT/parts.json and prints the markdown table of docs/performance.md."""
    runs = {name: [] for name, _, _ in PARTS}
    runs["raw UDP"], runs["Cyclone DDS ddsperf"] = [], []
    t0 = time.time()
    for k in range(rounds):
        for name, family, flags in PARTS:
            domain += 1
            log(f"== round {k + 1}/{rounds}: {name} ({time.time() - t0:.0f} s so far)")
            r = baseline("dds_pingpong", hz, seconds, rt, family, domain, extra=flags)
            if r:
                r["family"], r["flags"] = family, flags
                runs[name].append(r)
        runs["raw UDP"].append(baseline("udp_pingpong", hz, seconds, rt, "default", domain))
        runs["Cyclone DDS ddsperf"].append(cyclone_baseline(hz, seconds, rt, domain + 1))
        domain += 1
    med = lambda rs, k: statistics.median(r["rtt_us"][k] for r in rs) if rs and all(r["rtt_us"][k] is not None for r in rs) else None
    rows = []
    for name, rs in runs.items():
        rs = [r for r in rs if r]
        sw = [r["switches_per_round_trip"] for r in rs if "switches_per_round_trip" in r]
        rows.append({"name": name, "runs": rs, "p50": med(rs, "p50"), "p99": med(rs, "p99"),
                     "switches_ping": statistics.median(x["ping"] for x in sw) if sw else None,
                     "switches_pong": statistics.median(x["pong"] for x in sw) if sw else None,
                     "lost": sum(r["lost"] for r in rs)})
    cy = next(r for r in rows if r["name"] == "Cyclone DDS ddsperf")["p50"]
    full = rows[0]["p50"]
    result = {"machine": {"cpus": os.cpu_count(), "host": os.uname().nodename, "kernel": os.uname().release},
              "settings": {"hz": hz, "seconds": seconds, "rt_priority": rt, "rounds": rounds},
              "parts": rows, "seconds_total": time.time() - t0}
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "parts.json")
    with open(path, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    ratio = lambda v, b: f"{v / b:.2f}" if v and b else "-"
    print(f"| round trip at {hz} Hz, {'SCHED_FIFO ' + str(rt) if rt else 'normal priority'}, median of {rounds} runs of "
          f"{seconds:.0f} s | p50 [µs] | p99 [µs] | p50 × Cyclone | p50 × loop QoS | thread switches per round trip, "
          f"ping / pong | lost |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        sw = f"{r['switches_ping']:.1f} / {r['switches_pong']:.1f}" if r["switches_ping"] is not None else "-"
        print(f"| {r['name']} | {fmt(r['p50'])} | {fmt(r['p99'])} | {ratio(r['p50'], cy)} | {ratio(r['p50'], full)} | {sw} | "
              f"{r['lost']} |")
    log(f"wrote {path} ({result['seconds_total']:.0f} s)")


def fmt(v):
    return "-" if v is None else f"{v:.0f}"


def pct(v, width=0):
    """A fraction as a percentage; '-' when it was not measured."""
    return f"{'-':>{width}s}" if v is None else f"{100 * v:{width}.3f}"


def markdown(result):
    """The tables of docs/performance.md from a bench.json."""
    rows = result["rates"] + result["variants"]
    # runs from before the Cyclone baseline (docs/figures/bench_loop*.json) keep their columns
    has_cy = any(lp["baselines"].get("cyclone_ddsperf") for lp in rows)
    out = ["| run | Hz | s | loop p50 | p90 | p99 | p99.9 | max | unanswered | periods missed | deadline misses | "
           "bare DDS p50 / p99 | " + ("Cyclone p50 / p99 | " if has_cy else "") + "raw UDP p50 / p99 | p50 × DDS | "
           "p50 × UDP | wake jitter p50 / p99 | CPU % plant / ctl / sup |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|" if has_cy else "")]
    for lp in rows:
        d, u = lp["baselines"]["fastdds_pingpong"], lp["baselines"]["raw_udp"]
        cy = lp["baselines"].get("cyclone_ddsperf")
        r, c, w = lp["baseline_p50_ratio"], lp["cpu_percent"], lp["wakeup_jitter_us"]
        q = lp["rtt_us"]
        out.append(f"| {lp.get('name', 'default')} | {lp['hz']} | {result.get('settings', {}).get('seconds', '-')} | {fmt(q['p50'])} | "
                   f"{fmt(q['p90'])} | {fmt(q['p99'])} | "
                   f"{fmt(q['p999'])} | {fmt(q['max'])} | {pct(lp['unanswered_fraction'])} % | "
                   f"{pct(lp.get('missed_periods_fraction'))} % | "
                   f"{sum(lp['deadline_misses'].values())} | {fmt(d and d['rtt_us']['p50'])} / {fmt(d and d['rtt_us']['p99'])} | "
                   + (f"{fmt(cy and cy['rtt_us']['p50'])} / {fmt(cy and cy['rtt_us']['p99'])} | " if has_cy else "") +
                   f"{fmt(u and u['rtt_us']['p50'])} / {fmt(u and u['rtt_us']['p99'])} | "
                   f"{(r['fastdds_pingpong'] or 0):.2f} | {(r['raw_udp'] or 0):.2f} | {fmt(w['p50'])} / {fmt(w['p99'])} | "
                   f"{fmt(c['plant'])} / {fmt(c['controller'])} / {fmt(c['supervisor'])} |")
    out += ["", "| run | Hz | timer wake-up lateness p50 / p99 / max | wake-ups later than a period |", "|---|---|---|---|"]
    for lp in rows:
        wk = lp["baselines"].get("timer_wakeup")
        if wk:
            out.append(f"| {lp.get('name', 'default')} | {lp['hz']} | {fmt(wk['late_us']['p50'])} / "
                       f"{fmt(wk['late_us']['p99'])} / {fmt(wk['late_us']['max'])} | {wk['later_than_a_period']} |")
    out += ["", "| run | Hz | plant publish | state → controller | controller work | command → plant | command → motor |",
            "|---|---|---|---|---|---|---|"]
    for lp in rows:
        st = lp["stages_us"]
        cell = lambda k: f"{fmt(st[k]['p50'])} / {fmt(st[k]['p99'])}" if k in st else "-"
        out.append(f"| {lp.get('name', 'default')} | {lp['hz']} | {cell('plant_publish')} | {cell('to_controller')} | "
                   f"{cell('controller_work')} | {cell('to_plant')} | {cell('plant_apply')} |")
    return "\n".join(out)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--markdown":
        print(markdown(json.load(open(sys.argv[2]))))
        return
    ap = argparse.ArgumentParser(description=__doc__ + "\n\n--markdown BENCH.json prints the docs' tables of a run.",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rates", default=None,
                    help="loop rates [Hz], comma-separated (default 100,1000,2000,5000,10000; with --parts 1000)")
    ap.add_argument("--seconds", type=float, default=10, help="seconds per run (the targets are stated for 60)")
    ap.add_argument("--rt-priority", type=int, default=20, help="SCHED_FIFO priority (0: normal scheduling)")
    ap.add_argument("--qos-profile", default="default", help="QoS/transport family (default, udp)")
    ap.add_argument("--variants", default="bridge,listener,spin,rk4,pmqos,normal,ds,udp,stress",
                    help="extra runs at 1 kHz (rk4 at 5 and 10 kHz): any of bridge (segway-bridge with a browser on "
                         "the live page, 20 Foxglove clients and the recording), listener, spin, rk4, pmqos, "
                         "housekeeping (dds.housekeeping_normal at 5 kHz, and with rk4 at 10 kHz; not in the "
                         "default list), normal, ds (data-sharing on), udp, stress; '' for none")
    ap.add_argument("--domain", type=int, default=180)
    ap.add_argument("--parts", action="store_true",
                    help="take the bare Fast DDS round trip apart instead (each part on its own, beside raw UDP and "
                         "Cyclone's ddsperf): OUT/parts.json and a table; the first of --rates")
    ap.add_argument("--rounds", type=int, default=2, help="with --parts: runs of each part, in turn")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    if a.rates is None:
        a.rates = "1000" if a.parts else "100,1000,2000,5000,10000"
    try:
        rates = [int(r) for r in a.rates.split(",") if r]
    except ValueError:
        sys.exit(f"bench_loop: --rates must be integers in Hz, got '{a.rates}'")
    if any(r < 10 or r > 20000 for r in rates):
        sys.exit("bench_loop: --rates must be within 10..20000 Hz")
    variants = [v for v in a.variants.split(",") if v]
    for v in variants:
        if v not in ("bridge", "listener", "spin", "rk4", "pmqos", "housekeeping", "normal", "ds", "udp", "stress"):
            sys.exit(f"bench_loop: unknown variant '{v}' (bridge, listener, spin, rk4, pmqos, housekeeping, normal, ds, "
                     "udp, stress)")
    rt = a.rt_priority
    if not rt_permitted(rt):
        log(f"bench_loop: SCHED_FIFO {rt} not permitted here; running at normal priority")
        rt = 0
    os.makedirs(a.out, exist_ok=True)
    subprocess.run(["fastdds", "shm", "clean"], capture_output=True)
    if a.parts:
        if a.rounds < 1:
            sys.exit("bench_loop: --rounds must be at least 1")
        run_parts(rates[0], a.seconds, rt, a.rounds, a.domain, a.out)
        return
    result = {"machine": {"cpus": os.cpu_count(), "host": os.uname().nodename, "kernel": os.uname().release},
              "settings": {"seconds": a.seconds, "rt_priority": rt, "qos_profile": a.qos_profile},
              "rates": [], "baselines": {"raw_udp": [], "fastdds_pingpong": [], "cyclone_ddsperf": []}, "variants": []}
    domain = a.domain
    t0 = time.time()

    def one_rate(hz, prio, profile, sets=(), stress=False, name=None, observe=False):
        nonlocal domain
        domain += 1
        tag = name or "default"
        log(f"== {hz} Hz, {tag}: raw UDP, bare Fast DDS, the loop ({a.seconds:.0f} s each; {time.time() - t0:.0f} s so far)")
        hog = None
        if stress:
            hog = subprocess.Popen(["stress-ng", "--cpu", "1", "--timeout", str(int(3 * a.seconds + 90))],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(1)
        try:
            wk = baseline("wakeup_latency", hz, min(a.seconds, 5), prio, profile, domain)
            u = baseline("udp_pingpong", hz, a.seconds, prio, profile, domain)
            d = baseline("dds_pingpong", hz, a.seconds, prio, profile, domain - 100, sets)  # its own domain
            cy = cyclone_baseline(hz, a.seconds, prio, domain - 50)
            lp = loop_run(hz, a.seconds, prio, profile, domain, os.path.join(a.out, f"loop_{tag}_{hz}hz"), list(sets),
                          observe)
        finally:
            if hog:
                hog.terminate()
                hog.wait()
        if lp:
            p50 = lp["rtt_us"]["p50"]
            lp["baseline_p50_ratio"] = {
                "raw_udp": (p50 / u["rtt_us"]["p50"]) if p50 is not None and u and u["rtt_us"]["p50"] else None,
                "fastdds_pingpong": (p50 / d["rtt_us"]["p50"]) if p50 is not None and d and d["rtt_us"]["p50"] else None,
                "cyclone_ddsperf": (p50 / cy["rtt_us"]["p50"]) if p50 is not None and cy and cy["rtt_us"]["p50"] else None}
            lp["baselines"] = {"raw_udp": u, "fastdds_pingpong": d, "cyclone_ddsperf": cy, "timer_wakeup": wk}
            if lp.get("bridge"):
                br = lp["bridge"]
                log(f"   bridge: {fmt(br['cpu_percent'])} % CPU, {fmt(br['frames_per_second'])} frames/s to "
                    f"{br['clients']} clients ({br['clients_ok']} of 20 protocol clients without failure), "
                    f"{br['frames_dropped']} dropped, {br['recorded']} recorded")
            log(f"   loop p50 {fmt(lp['rtt_us']['p50'])} p99 {fmt(lp['rtt_us']['p99'])} us, unanswered "
                f"{pct(lp['unanswered_fraction'])} %, outcome {lp['outcome']}; bare DDS p50 {fmt(d and d['rtt_us']['p50'])}, "
                f"UDP p50 {fmt(u and u['rtt_us']['p50'])}, Cyclone p50 {fmt(cy and cy['rtt_us']['p50'])}")
        return u, d, cy, lp

    for hz in rates:
        u, d, cy, lp = one_rate(hz, rt, a.qos_profile)
        if u:
            result["baselines"]["raw_udp"].append(u)
        if d:
            result["baselines"]["fastdds_pingpong"].append(d)
        if cy:
            result["baselines"]["cyclone_ddsperf"].append(cy)
        if lp:
            result["rates"].append(lp)
    plan = []
    if "bridge" in variants:  # the default run again, with the bridge, a browser, 20 clients and the recording
        plan.append(("bridge_view_record", 1000, rt, a.qos_profile, [], False))
    if "listener" in variants:  # the default is the listener: the variant is the controller's own thread
        plan.append(("waitset", 1000, rt, a.qos_profile, ["controller.dispatch=waitset"], False))
    if "rk4" in variants:
        plan += [("rk4", hz, rt, a.qos_profile, ["simulation.integrator=rk4"], False) for hz in (5000, 10000)]
    if "spin" in variants:
        # the spin is the WaitSet thread's (the listener runs when Fast DDS calls it)
        plan.append(("waitset_spin_50us", 1000, rt, a.qos_profile, ["controller.dispatch=waitset", "controller.spin_us=50"],
                     False))
    if "pmqos" in variants:
        plan.append(("pmqos", 1000, rt, a.qos_profile, ["loop.cpu_dma_latency_us=0"], False))
    if "housekeeping" in variants and rt > 0:  # Fast DDS's own threads at normal priority (docs/performance.md)
        plan += [("housekeeping_normal", 5000, rt, a.qos_profile, ["dds.housekeeping_normal=true"], False),
                 ("housekeeping_normal_rk4", 10000, rt, a.qos_profile,
                  ["dds.housekeeping_normal=true", "simulation.integrator=rk4"], False)]
    if "normal" in variants and rt > 0:
        plan.append(("normal_priority", 1000, 0, a.qos_profile, [], False))
    if "ds" in variants:
        plan.append(("data_sharing", 1000, rt, a.qos_profile, ["dds.data_sharing=true"], False))
    if "udp" in variants and a.qos_profile != "udp":
        plan.append(("udp_transport", 1000, rt, "udp", [], False))
    if "stress" in variants:
        if shutil.which("stress-ng"):
            plan.append(("stress_other_core", 1000, rt, a.qos_profile, [], True))
        else:
            log("bench_loop: stress-ng not installed (tools/dev/install-deps.sh installs it); no stress variant")
    for name, hz, prio, profile, sets, stress in plan:
        u, d, cy, lp = one_rate(hz, prio, profile, sets, stress, name, observe=name == "bridge_view_record")
        if lp:
            lp["name"] = name
            lp["settings"] = {"rt_priority": prio, "qos_profile": profile, "sets": sets, "stress": stress}
            result["variants"].append(lp)
    result["seconds_total"] = time.time() - t0
    result["failed_runs"] = FAILED
    path = os.path.join(a.out, "bench.json")
    with open(path, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")

    print(f"loop round trip (plant clock) vs baselines in the same run; SCHED_FIFO {rt}" if rt else
          "loop round trip (plant clock) vs baselines in the same run; normal priority")
    print(f"{'run':>22s} {'hz':>6s} | {'loop p50':>8s} {'p99':>6s} {'p999':>6s} {'unans %':>8s} {'missed %':>8s} "
          f"{'misses':>6s} | "
          f"{'DDS p50':>7s} {'p99':>5s} | {'Cyc p50':>7s} {'p99':>5s} | {'UDP p50':>7s} {'p99':>5s} | {'x DDS':>5s} {'x UDP':>5s} | "
          f"cpu % p/c/s")
    for lp in result["rates"] + result["variants"]:
        d, u = lp["baselines"]["fastdds_pingpong"], lp["baselines"]["raw_udp"]
        cy = lp["baselines"].get("cyclone_ddsperf")
        r = lp["baseline_p50_ratio"]
        cpu = lp["cpu_percent"]
        print(f"{lp.get('name', 'default'):>22s} {lp['hz']:6d} | {fmt(lp['rtt_us']['p50']):>8s} {fmt(lp['rtt_us']['p99']):>6s} "
              f"{fmt(lp['rtt_us']['p999']):>6s} {pct(lp['unanswered_fraction'], 8)} "
              f"{pct(lp['missed_periods_fraction'], 8)} {sum(lp['deadline_misses'].values()):6d} | "
              f"{fmt(d and d['rtt_us']['p50']):>7s} {fmt(d and d['rtt_us']['p99']):>5s} | "
              f"{fmt(cy and cy['rtt_us']['p50']):>7s} {fmt(cy and cy['rtt_us']['p99']):>5s} | "
              f"{fmt(u and u['rtt_us']['p50']):>7s} {fmt(u and u['rtt_us']['p99']):>5s} | "
              f"{(r['fastdds_pingpong'] or 0):5.2f} {(r['raw_udp'] or 0):5.2f} | "
              f"{fmt(cpu['plant'])}/{fmt(cpu['controller'])}/{fmt(cpu['supervisor'])}")
    if result["rates"]:
        ran = [x["hz"] for x in result["rates"]]
        st = result["rates"][ran.index(1000)]["stages_us"] if 1000 in ran else result["rates"][0]["stages_us"]
        print("stages at " + ("1 kHz" if 1000 in ran else f"{result['rates'][0]['hz']} Hz") + " (p50/p99 us): " +
              ", ".join(f"{k} {fmt(v['p50'])}/{fmt(v['p99'])}" for k, v in st.items()))
    print(f"wrote {path} ({result['seconds_total']:.0f} s)")
    plot(result, os.path.join(a.out, "bench_loop.png"))
    if FAILED:
        sys.exit(f"bench_loop: {len(FAILED)} loop run(s) measured nothing: " +
                 "; ".join(f"{f['hz']} Hz: {f['outcome']}: {f['reason']}" for f in FAILED))


def plot(result, png):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("bench_loop: no matplotlib; no PNG")
        return
    runs = result["rates"]
    if not runs:
        return
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.6), sharey=True, squeeze=False)
    for ax, lp in zip(axes[0], runs):
        for label, q, style in (("loop", lp["quantiles"], "-"),
                                ("bare Fast DDS", (lp["baselines"]["fastdds_pingpong"] or {}).get("quantiles", []), "--"),
                                ("raw UDP", (lp["baselines"]["raw_udp"] or {}).get("quantiles", []), ":")):
            if q:
                ax.plot([v for _, v in q], [p for p, _ in q], style, label=label)
        cy = lp["baselines"].get("cyclone_ddsperf")
        if cy and cy["rtt_us"]["p50"]:
            ax.plot([cy["rtt_us"]["p50"], cy["rtt_us"]["p99"]], [0.5, 0.99], "x", label="Cyclone ddsperf p50, p99")
        ax.set_xscale("log")
        ax.set_title(f"{lp['hz']} Hz")
        ax.set_xlabel("round trip [µs]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("fraction of round trips ≤")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("state → command → plant, against the baselines of the same run")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    log(f"bench_loop: {png}")


if __name__ == "__main__":
    main()
