#!/usr/bin/env python3
"""The developer scripts' small reports, one subcommand each (they were inline blocks):

    report.py gbench GBENCH.json              the micro-benchmarks as ratios to their baseline (bench.sh)
    report.py linearize LINEARIZE.json        the linear analysis at the paper's values (figures.sh)
    report.py demo-note LINEARIZE.json        the demo's line on the law, and the strip on stderr (demo.sh)
    report.py security-rtt PLAIN.json SECURED.json   the round trip plain and secured (demo.sh --security)
    report.py faults OUT                      faults.jsonl -> faults.json and its table (faults.sh)
    report.py identify IDENTIFY.json TRUTH    the true (simulated) and identified values side by side
                                              (demo.sh --identify; TRUTH: "key=value,key=value")
"""
import json
import os
import sys


def gbench(path):
    j = json.load(open(path))
    rows = {b["run_name"]: b for b in j["benchmarks"] if b.get("aggregate_name") == "median"}
    unit = {"ns": 1, "us": 1e3, "ms": 1e6}
    ns = {k: b["real_time"] * unit[b["time_unit"]] for k, b in rows.items()}
    base = ns["BM_Baseline"]

    def human(v):
        return f"{v:.1f} ns" if v < 1e4 else (f"{v / 1e3:.1f} us" if v < 1e7 else f"{v / 1e6:.1f} ms")

    print(f"{'benchmark':44s} {'median':>12s} {'x baseline':>14s}")
    for k, v in ns.items():
        print(f"{k:44s} {human(v):>12s} {v / base:14.1f}")
    print(f"(baseline: 6x6 matrix-vector product, {base:.1f} ns on this machine now; host: {j['context']['host_name']},"
          f" {j['context']['num_cpus']} cpus)")


def linearize(path):
    j = json.load(open(path))
    ev = ", ".join(f"{e['re']:.4g}{'+' if e['im'] >= 0 else '-'}{abs(e['im']):.3g}i" if e['im'] else f"{e['re']:.4g}"
                   for e in j["eigenvalues"])
    print(f"eigenvalues of A6: {ev}")
    print(f"unstable: {j['unstable_count']}, lambda1 = {j['lambda1']:.4f} 1/s, beta = {j['beta']:.5f}")
    print(f"strip |e.q| < {j['strip_bound']:.4f}; limit angle phi1_0 = {j['limit_angle_deg']:.3f} deg, "
          f"omega1_0 = {j['limit_rate']:.4f} rad/s")
    print(f"c0 -> inf asymptote: {j['stiff_limit']['limit_angle_deg']:.3f} deg; rigid pendulum tilt limit "
          f"{j['rigid_pendulum']['tilt_limit_deg']:.3f} deg")
    print("shipped law:", j["controller"]["description"])


def demo_note(path):
    j = json.load(open(path))
    if j.get("lambda1") is None:  # two unstable modes: the null-controllable region, no strip
        ev = ", ".join(f"{e['re']:.4f}" for e in j["eigenvalues"] if e["re"] > 1e-9)
        print(f"  {j['unstable_count']} unstable eigenvalues ({ev} 1/s): the two-mode null-controllable region; "
              f"limit angle phi1_0 = {j['limit_angle_deg']:.2f} deg", file=sys.stderr)
        print("controller: " + j["controller"]["description"] + ".")
        return
    print(f"  one unstable eigenvalue lambda1 = {j['lambda1']:.4f} 1/s; controllability strip |e.q| < {j['strip_bound']:.4f};"
          f" limit angle phi1_0 = {j['limit_angle_deg']:.2f} deg (c0 -> inf: {j['stiff_limit']['limit_angle_deg']:.2f} deg)",
          file=sys.stderr)
    print("controller: " + j["controller"]["description"] + ".")


def security_rtt(plain, secured):
    p, s = (json.load(open(f))["rtt_us"] for f in (plain, secured))
    print(f"  round trip, the same run: plain UDP p50 {p['p50']:.0f} us, p99 {p['p99']:.0f} us;"
          f" DDS Security (AES-GCM, signed and encrypted) p50 {s['p50']:.0f} us, p99 {s['p99']:.0f} us")


def faults(out):
    path = os.path.join(out, "faults.jsonl")
    rows = [json.loads(line) for line in open(path)] if os.path.exists(path) else []
    json.dump(rows, open(os.path.join(out, "faults.json"), "w"), indent=2)

    def f(v, fmt):
        return "-" if v is None else fmt.format(v)

    print(f"{'fault':<66} {'survived':>8} {'recovery ms':>11} {'extra tilt':>10} {'unanswered':>10}")
    for r in rows:
        print(f"{r['fault']:<66} {('yes' if r['survived'] else 'NO'):>8} {f(r['recovery_ms'], '{:.2f}'):>11}"
              f" {f(r['extra_tilt_deg'], '{:.3f}'):>10} {f(r['unanswered_states'], '{}'):>10}")
    print(f"wrote {os.path.join(out, 'faults.json')} ({len(rows)} faults); ctest log: {os.path.join(out, 'ctest.log')}")
    if not rows:
        # No fault case reported a row: an empty table is no evidence that faults are survived.
        sys.exit(f"faults.sh: no fault case reported a result (see {os.path.join(out, 'ctest.log')})")


def identify(path, truth):
    j = json.load(open(path))
    want = dict(kv.split("=", 1) for kv in truth.split(",") if kv)
    print(f"{'parameter':<32} {'config':>9} {'true':>9} {'identified':>22} {'error':>8}")
    worst = 0.0
    for p in j["physical"]:
        true = float(want[p["key"]]) if p["key"] in want else p["prior"]
        got = p["value"]
        err = None if got is None else 100 * abs(got - true) / abs(true)
        if err is not None and p["key"] in want:
            worst = max(worst, err)
        ident = "-" if got is None else f"{got:.5g} +- {p['se']:.2g}"
        print(f"{p['key']:<32} {p['prior']:>9.4g} {true:>9.4g} {ident:>22} {('-' if err is None else f'{err:.2f} %'):>8}"
              f"{'' if p['identified'] else '  (not identified)'}")
    print(f"largest error of the parameters set away from the config: {worst:.2f} % "
          f"({j['samples']} samples over {j['seconds']:.1f} s, fitted in {j['fit_seconds']:.1f} s)")
    for n in j["notes"]:
        print(f"note: {n}")


COMMANDS = {"identify": (identify, 2), "gbench": (gbench, 1), "linearize": (linearize, 1), "demo-note": (demo_note, 1),
            "security-rtt": (security_rtt, 2), "faults": (faults, 1)}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help") or sys.argv[1] not in COMMANDS:
        print(__doc__.strip(), file=sys.stderr if len(sys.argv) >= 2 and sys.argv[1] not in ("-h", "--help") else sys.stdout)
        sys.exit(0 if len(sys.argv) >= 2 and sys.argv[1] in ("-h", "--help") else 2)
    fn, n = COMMANDS[sys.argv[1]]
    if len(sys.argv) != 2 + n:
        sys.exit(f"report.py {sys.argv[1]}: takes {n} argument{'s' if n > 1 else ''} (see --help)")
    fn(*sys.argv[2:])
