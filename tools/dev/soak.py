#!/usr/bin/python3
"""The soak: the loop with hot standby for M minutes, random faults on top of it, every
service's resources sampled, every period accounted for. Run it as tools/dev/soak.sh (--help)."""
import argparse
import csv
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
sys.path.insert(0, here)
from summarize import load  # noqa: E402  (a summary file, or None when absent or not JSON)

# The fault table: what each kind does, how often it is drawn (weight). A kind that restarts a
# process restarts it after a pause; a kill of one controller is never injected while the other
# is down (the hot-standby pair tolerates one controller fault at a time, docs/faults.md).
KINDS = {
    "stop_primary": ("SIGSTOP controller 1 for 0.3-1.5 s, then SIGCONT", 2),
    "stop_backup": ("SIGSTOP controller 2 for 0.3-1.5 s, then SIGCONT", 2),
    "kill_primary": ("SIGKILL controller 1, restart after 1-3 s", 1),
    "kill_backup": ("SIGKILL controller 2, restart after 1-3 s", 1),
    "supervisor_restart": ("SIGKILL the supervisor, restart after 0.5-2 s", 1),
    "plant_restart": ("SIGINT the plant, restart it at once: a new run from the initial state", 1),
    "flood": ("segway-flood: garbage on segway/command at 10 kHz for 2-5 s", 2),
    "push": ("a torque pulse on the rider (the plant's signalled push, SIGUSR1)", 3),
    "cpu_hog": ("stress-ng: one CPU hog at normal priority for 3-8 s", 2),
    "link_down": ("--hosts netns only: the controllers' host's link down for 200 ms", 2),
    "corrupt_burst": ("--plant serial only: 3 SENSOR frames in a row corrupted (the board emulator's SIGUSR1; below "
                      "the bridge's frame timeout of 5 periods)", 2),
    "board_disconnect": ("--plant serial only: SIGKILL the board emulator (the machine is gone: a backend fault, "
                         "an expected SAFE_STOP), then a new board, a new plant run and the operator's reset", 1),
}
CONTROLLER_FAULTS = ("stop_primary", "stop_backup", "kill_primary", "kill_backup", "link_down")
# The board emulator's faults take the plant with them: not while a plant or board fault is
# in progress, and no plant restart during one.
PLANT_FAULTS = ("plant_restart", "board_disconnect")
PUSH_SCENARIO = "push:torque=30,ms=100,link=2"


def mono():
    return time.monotonic_ns()


def log(msg):
    print(f"soak: {msg}", flush=True)


class Service:
    """One of the loop's processes: started by launch.sh, restarted here with the argv, the
    scheduling, the CPUs and the namespace it had, its files numbered by generation (name.N.*)."""

    def __init__(self, out, name):
        self.out, self.name, self.gen = out, name, 0
        self.pid = int(open(os.path.join(out, name + ".pid")).read())
        self.proc = None  # a Popen once restarted here
        self.argv = open(f"/proc/{self.pid}/cmdline", "rb").read().split(b"\0")[:-1]
        self.argv = [a.decode() for a in self.argv]
        policy = os.sched_getscheduler(self.pid)
        self.wrap = []
        ns = subprocess.run(["ip", "netns", "identify", str(self.pid)], capture_output=True, text=True).stdout.strip()
        if ns:  # --hosts netns: restarted in the same namespace
            self.wrap = ["ip", "netns", "exec", ns]
        cpus = os.sched_getaffinity(self.pid)
        if cpus != os.sched_getaffinity(0):  # pinned (taskset, launch.sh): restarted on the same CPUs
            self.wrap += ["taskset", "-c", ",".join(str(c) for c in sorted(cpus))]
        if policy == os.SCHED_FIFO:
            self.wrap += ["chrt", "-f", str(os.sched_getparam(self.pid).sched_priority)]
        elif os.getpriority(os.PRIO_PROCESS, self.pid) < 0:
            self.wrap += ["nice", "-n", str(os.getpriority(os.PRIO_PROCESS, self.pid))]
        self.lives = [{"gen": 0, "pid": self.pid, "start_ns": mono(), "end_ns": None, "samples": []}]

    def files(self, gen):
        suffix = "" if gen == 0 else f".{gen}"
        return {"events": os.path.join(self.out, f"{self.name}{suffix}.jsonl"),
                "summary": os.path.join(self.out, f"{self.name}{suffix}.json"),
                "telemetry": os.path.join(self.out, f"telemetry{suffix}.csv")}

    def alive(self):
        if self.proc is not None:
            return self.proc.poll() is None
        try:  # started by launch.sh: not our child; a zombie is dead
            return open(f"/proc/{self.pid}/stat").read().rsplit(") ", 1)[1][0] != "Z"
        except (OSError, IndexError):
            return False

    def signal(self, sig):
        try:
            os.kill(self.pid, sig)
        except OSError:
            pass

    def wait(self, timeout):
        end = time.time() + timeout
        while time.time() < end and self.alive():
            time.sleep(0.02)
        self.lives[-1]["end_ns"] = mono()
        return not self.alive()

    def stop(self, timeout=10):
        self.signal(signal.SIGINT)
        if not self.wait(timeout):
            log(f"{self.name} did not stop on SIGINT within {timeout} s: SIGKILL")
            self.signal(signal.SIGKILL)
            self.wait(5)

    def restart(self):
        self.gen += 1
        argv = list(self.argv)
        files = self.files(self.gen)
        for i, a in enumerate(argv[:-1]):
            for opt in ("events", "summary", "telemetry"):
                if a == "--" + opt:
                    argv[i + 1] = files[opt]
        logf = open(os.path.join(self.out, self.name + ".log"), "a")
        logf.write(f"\n--- soak: restart {self.gen} ---\n")
        logf.flush()
        self.proc = subprocess.Popen(self.wrap + argv, stdout=logf, stderr=subprocess.STDOUT)
        self.pid = self.proc.pid
        self.lives.append({"gen": self.gen, "pid": self.pid, "start_ns": mono(), "end_ns": None, "samples": []})

    def sample(self, t_s):
        """RSS [kB], open fds, threads and CPU seconds of the live process."""
        try:
            status = open(f"/proc/{self.pid}/status").read()
            field = {l.split(":")[0]: l.split()[1] for l in status.splitlines() if l.split()[1:2]}
            rss = int(field["VmRSS"])
            # RSS in its parts: the heap and stacks, mapped files (libraries), shared memory (Fast
            # DDS's transport segments): a step in one says where it comes from.
            parts = {k.lower()[3:] + "_kb": int(field[k]) for k in ("RssAnon", "RssFile", "RssShmem") if k in field}
            threads = int(field["Threads"])
            fds = len(os.listdir(f"/proc/{self.pid}/fd"))
            stat = open(f"/proc/{self.pid}/stat").read().split(") ")[1].split()
            cpu = (int(stat[11]) + int(stat[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, KeyError, ValueError, IndexError):
            return
        self.lives[-1]["samples"].append({"t_s": round(t_s, 1), "rss_kb": rss, **parts, "fds": fds,
                                          "threads": threads, "cpu_s": cpu})


# What the loop, its restarts and the faults run: every soak needs these, the serial path the
# board emulator; the snapshot copies whichever of all of them the build has.
REQUIRED_EXES = ("plant_service/segway-plant", "controller_service/segway-controller", "supervisor/segway-supervisor",
                 "tools/segway_flood/segway-flood")
BOARD_SIM = "tools/segway_board_sim/segway-board-sim"
SNAPSHOT_EXES = REQUIRED_EXES + (BOARD_SIM, "bridge_service/segway-bridge", "tools/segway_drive/segway-drive")


def parse():
    ap = argparse.ArgumentParser(
        prog="tools/dev/soak.sh",
        description="The soak: the three services with hot standby (two controllers) for M minutes and, with "
        "--faults random, a fault at random intervals (seeded) from the fault table. Writes OUT/soak.json "
        "(every fault with its time, recovery and extra tilt; per minute each service's RSS, fds, threads and "
        "CPU; the totals of every period), OUT/soak.png and prints a verdict; exit 0 when it holds.",
        epilog="Fault kinds: " + "; ".join(f"{k}: {v[0]}" for k, v in KINDS.items()) +
        ". Targets: no fall and no unexpected SAFE_STOP; every period accounted for; after the first minute each "
        "process's RSS and fd count grow <= 2% with no monotone trend. Needs a built tree (tools/dev/build.sh).")
    ap.add_argument("--minutes", type=float, required=True, help="how long [min]")
    ap.add_argument("--faults", choices=["random", "none"], default="random")
    ap.add_argument("--seed", type=int, default=1, help="seed of the fault schedule")
    ap.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz] (loop.period_us = 1e6/rate)")
    ap.add_argument("--mean-interval", type=float, default=30.0, help="mean time between faults [s]")
    ap.add_argument("--kinds", default=None,
                    help="the fault kinds to draw from, comma-separated (default: all that apply to --hosts and --plant)")
    ap.add_argument("--plant", choices=["simulated", "serial"], default="simulated",
                    help="simulated: segway-plant integrates the model (adds push); serial: the plant is the bridge to "
                    "the board emulator on a pty (adds corrupt_burst and board_disconnect)")
    ap.add_argument("--hosts", choices=["local", "netns"], default="local",
                    help="local: every service on loopback (the default QoS family); netns: each in its own network "
                    "namespace over UDP (deploy/hosts.sh, root), which adds link_down")
    ap.add_argument("--out", default=None, help="run directory (default runs/soak-<time>)")
    ap.add_argument("--domain", type=int, default=42)
    ap.add_argument("--bin", default=os.path.join(root, "build"),
                    help="build tree (its executables are copied into DIR/bin and run from there)")
    ap.add_argument("--config", default=os.path.join(root, "deploy", "config", "segway.yaml"),
                    help="the services' config (copied, with its folder's sibling qos/, into DIR/deploy; --set overrides "
                         "on top)")
    ap.add_argument("--rt-priority", type=int, default=None,
                    help="SCHED_FIFO priority of plant and controllers (default 10 as root, else 0)")
    ap.add_argument("--log-level", default="info", help="the services' log level")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for every service, after the soak's own (repeatable; recorded in "
                         "soak.json), e.g. plant.serial.frame_timeout_periods=15")
    ap.add_argument("--no-record", action="store_true",
                    help="no segway-bridge recording OUT/run.mcap beside the loop (by default it records, and its "
                         "process is sampled with the others)")
    a = ap.parse_args()
    for s in a.sets:
        if "=" not in s or not s.split("=", 1)[0].strip():
            ap.error(f"--set {s!r}: expected KEY=VALUE")
    if a.minutes <= 0:
        ap.error("--minutes must be > 0")
    if not 10 <= a.rate <= 10000:
        ap.error("--rate must be in [10, 10000] Hz")
    if a.mean_interval < 1:
        ap.error("--mean-interval must be >= 1 s")
    only = {"link_down": a.hosts == "netns", "push": a.plant == "simulated",
            "corrupt_burst": a.plant == "serial", "board_disconnect": a.plant == "serial"}
    applicable = [k for k in KINDS if only.get(k, True)]
    kinds = [k for k in (a.kinds or ",".join(applicable)).split(",") if k]
    bad = [k for k in kinds if k not in applicable]
    if bad or not kinds:
        ap.error(f"--kinds: unknown or not with --hosts {a.hosts} --plant {a.plant}: {','.join(bad) or '(none)'}; "
                 f"known: {','.join(applicable)}")
    a.kinds = kinds
    for exe in REQUIRED_EXES + ((BOARD_SIM,) if a.plant == "serial" else ()):
        if not os.access(os.path.join(a.bin, exe), os.X_OK):
            ap.error(f"{os.path.join(a.bin, exe)} is missing: build first (tools/dev/build.sh) or give --bin")
    if not os.path.isfile(a.config):
        ap.error(f"--config {a.config}: no such file")
    if a.rt_priority is None:
        a.rt_priority = 10 if os.geteuid() == 0 else 0
    a.out = os.path.abspath(a.out or os.path.join(root, "runs", time.strftime("soak-%Y%m%d-%H%M%S")))
    return a


def schedule(a):
    """The faults as (offset [s], kind, parameters), drawn from the seed: exponential intervals
    of the given mean, starting after 20 s (the loop settled), none in the last 15 s; the first
    ones are every kind once (in a seeded order), the rest drawn by weight."""
    rng = random.Random(a.seed)
    weights = [KINDS[k][1] for k in a.kinds]
    first = rng.sample(a.kinds, len(a.kinds))  # every kind once, in a seeded order, then by weight
    out, t = [], 20.0
    while a.faults == "random":
        t += rng.expovariate(1.0 / a.mean_interval)
        if t > a.minutes * 60 - 15:
            break
        kind = first[len(out)] if len(out) < len(first) else rng.choices(a.kinds, weights)[0]
        p = {"stop_s": rng.uniform(0.3, 1.5), "down_s": rng.uniform(1, 3), "sup_down_s": rng.uniform(0.5, 2),
             "flood_s": rng.uniform(2, 5), "hog_s": rng.uniform(3, 8)}
        out.append((t, kind, p))
    return out


class Soak:
    def __init__(self, a):
        self.a = a
        self.faults = []       # what was injected
        self.pending = []      # (due_ns, action)
        self.helpers = []      # flood / hog processes
        self.t0 = None

    def t(self):
        return (mono() - self.t0) * 1e-9

    def snapshot(self):
        """Copies the executables and the config the soak starts with into DIR, and runs those:
        a restart an hour in (from its argv) then runs what the soak started, whatever the
        checkout has become meanwhile. An edited deploy/config/segway.yaml once ended a plant
        run of an hour's soak in config_error, the older binary refusing the newer key."""
        a = self.a
        snap = os.path.join(a.out, "bin")
        for exe in SNAPSHOT_EXES:
            src = os.path.join(a.bin, exe)
            if os.access(src, os.X_OK):
                os.makedirs(os.path.dirname(os.path.join(snap, exe)), exist_ok=True)
                shutil.copy2(src, os.path.join(snap, exe))
        # The config keeps its place beside the QoS profiles its dds.qos_file names relatively
        # (../qos/segway_qos.xml): DIR/deploy/config/<file> and DIR/deploy/qos/.
        here = os.path.dirname(os.path.abspath(a.config))
        self.config = os.path.join(a.out, "deploy", "config", os.path.basename(a.config))
        os.makedirs(os.path.dirname(self.config), exist_ok=True)
        shutil.copy2(a.config, self.config)
        qos = os.path.join(os.path.dirname(here), "qos")
        if os.path.isdir(qos):
            shutil.copytree(qos, os.path.join(a.out, "deploy", "qos"), dirs_exist_ok=True)
        a.bin = snap

    def start(self):
        a = self.a
        os.makedirs(a.out, exist_ok=True)
        self.snapshot()
        subprocess.run(["fastdds", "shm", "clean"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        period_us = int(round(1e6 / a.rate))
        sets = [f"loop.period_us={period_us}", f"loop.deadline_us={period_us + 2000}",
                f"loop.command_timeout_us={max(3000, 3 * period_us)}",
                "simulation.initial_state.phi1_deg=1", "simulation.initial_state.phi2_deg=0",
                "simulation.initial_state.omega0=0"]
        cmd = [os.path.join(root, "deploy", "launch.sh"), "start", a.out, "--standby", "--domain", str(a.domain),
               "--config", self.config, "--bin", a.bin, "--rt-priority", str(a.rt_priority), "--duration", "0",
               "--hosts", a.hosts, "--plant", a.plant] + (["--no-record"] if a.no_record else [])
        if a.plant == "simulated":
            cmd += ["--plant-args", f"--scenario {PUSH_SCENARIO}"]
        cmd += ["--"]
        for s in sets + a.sets:
            cmd += ["--set", s]
        cmd += ["--log-level", a.log_level]
        log(f"starting the loop in {a.out} (rate {a.rate:g} Hz, hot standby, domain {a.domain})")
        subprocess.run(cmd, check=True)
        names = ["supervisor", "controller", "controller-backup", "plant"] + (["board-sim"] if a.plant == "serial" else [])
        if not a.no_record:
            names.append("bridge")  # the recorder: sampled like the others, never a fault's target
        self.svc = {n: Service(a.out, n) for n in names}
        self.t0 = mono()

    def down(self, name):
        return not self.svc[name].alive()

    def inject(self, kind, p):
        """Starts one fault; returns its record, or None when it is not injected now."""
        s = self.svc
        now = self.t()
        rec = {"t_s": round(now, 3), "kind": kind, "what": KINDS[kind][0]}
        busy = any(r["kind"] in CONTROLLER_FAULTS and r["end_s"] is None for r in self.faults)
        if kind in CONTROLLER_FAULTS and busy:
            return None  # one controller fault at a time: the pair tolerates one
        if kind in PLANT_FAULTS and any(r["kind"] in PLANT_FAULTS and r["end_s"] is None for r in self.faults):
            return None
        if kind in ("stop_primary", "stop_backup"):
            name = "controller" if kind == "stop_primary" else "controller-backup"
            s[name].signal(signal.SIGSTOP)
            rec["duration_s"] = round(p["stop_s"], 3)
            self.later(p["stop_s"], lambda: (s[name].signal(signal.SIGCONT), self.end(rec)))
        elif kind in ("kill_primary", "kill_backup"):
            name = "controller" if kind == "kill_primary" else "controller-backup"
            s[name].signal(signal.SIGKILL)
            s[name].wait(5)
            rec["duration_s"] = round(p["down_s"], 3)
            self.later(p["down_s"], lambda: (s[name].restart(), self.end(rec)))
        elif kind == "supervisor_restart":
            if self.down("supervisor"):
                return None
            s["supervisor"].signal(signal.SIGKILL)
            s["supervisor"].wait(5)
            rec["duration_s"] = round(p["sup_down_s"], 3)
            self.later(p["sup_down_s"], lambda: (s["supervisor"].restart(), self.end(rec)))
        elif kind == "plant_restart":
            s["plant"].stop()
            s["plant"].restart()
            rec["duration_s"] = 0.0
            self.end(rec)
        elif kind == "push":
            s["plant"].signal(signal.SIGUSR1)
            rec["duration_s"] = 0.1
            self.end(rec)
        elif kind == "flood":
            f = os.path.join(self.a.out, f"flood.{len(self.faults)}")
            # The controllers' config, domain, family and network (their host, with --hosts netns).
            ctl, net = s["controller"], []
            for i, arg in enumerate(ctl.argv[:-1]):
                if arg in ("--config", "--domain", "--qos-profile", "--address", "--peer", "--set"):
                    net += [arg, ctl.argv[i + 1]]
            where = ctl.wrap[:4] if ctl.wrap[:3] == ["ip", "netns", "exec"] else []
            proc = subprocess.Popen(where + [os.path.join(self.a.bin, "tools/segway_flood/segway-flood")] + net +
                                    ["--rate", "10000", "--duration", f"{p['flood_s']:.2f}", "--summary", f + ".json"],
                                    stdout=open(f + ".log", "w"), stderr=subprocess.STDOUT)
            self.helpers.append(proc)
            rec["duration_s"] = round(p["flood_s"], 3)
            rec["summary"] = os.path.basename(f + ".json")
            self.later(p["flood_s"] + 1.0, lambda: self.end(rec))
        elif kind == "link_down":
            net = subprocess.run([os.path.join(root, "deploy", "hosts.sh"), "ns", "ctl"], capture_output=True, text=True)
            bridge = net.stdout.strip().rsplit("-", 1)[0] + "-net"
            subprocess.run(["ip", "-n", bridge, "link", "set", "ctl", "down"], check=True)
            rec["duration_s"] = 0.2
            self.later(0.2, lambda: (subprocess.run(["ip", "-n", bridge, "link", "set", "ctl", "up"], check=True),
                                     self.end(rec)))
        elif kind == "corrupt_burst":
            s["board-sim"].signal(signal.SIGUSR1)
            rec["duration_s"] = 0.05
            self.end(rec)
        elif kind == "board_disconnect":
            # The board (and its physics) is gone: the bridge must see it at once (a backend
            # fault, exit 3) and the supervisor stop the loop. Then a new board, a new plant run
            # once the pty is there, and the operator's reset of the latch (SIGUSR1).
            s["board-sim"].signal(signal.SIGKILL)
            s["board-sim"].wait(5)
            rec["plant_exited"] = s["plant"].wait(5)
            s["plant"].stop()  # in case it did not
            rec["expected_safe_stop"] = True
            tty = os.path.join(self.a.out, "board.tty")
            try:
                os.remove(tty)
            except OSError:
                pass
            s["board-sim"].restart()
            for _ in range(100):
                if os.path.exists(tty):
                    break
                time.sleep(0.05)
            s["plant"].restart()
            rec["duration_s"] = None
            self.later(2.0, lambda: (s["supervisor"].signal(signal.SIGUSR1), self.end(rec)))
        elif kind == "cpu_hog":
            proc = subprocess.Popen(["stress-ng", "--cpu", "1", "--timeout", f"{p['hog_s']:.1f}s", "--quiet"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            self.helpers.append(proc)
            rec["duration_s"] = round(p["hog_s"], 3)
            self.later(p["hog_s"], lambda: self.end(rec))
        rec.setdefault("end_s", None)
        if rec["end_s"] is None and kind in ("push", "plant_restart"):
            rec["end_s"] = rec["t_s"]
        return rec

    def end(self, rec):
        rec["end_s"] = round(self.t(), 3)

    def later(self, seconds, action):
        self.pending.append((mono() + int(seconds * 1e9), action))

    def run(self):
        a = self.a
        plan = schedule(a)
        log(f"{len(plan)} faults planned over {a.minutes:g} min (seed {a.seed}, mean interval {a.mean_interval:g} s)")
        end_s, next_sample, next_progress = a.minutes * 60, 0.0, 60.0
        i = 0
        while self.t() < end_s:
            now = self.t()
            for due, action in [x for x in self.pending if x[0] <= mono()]:
                self.pending.remove((due, action))
                action()
            if i < len(plan) and now >= plan[i][0]:
                _, kind, p = plan[i]
                i += 1
                rec = self.inject(kind, p)
                if rec is None:
                    self.faults.append({"t_s": round(now, 3), "kind": kind, "skipped": True, "end_s": round(now, 3),
                                        "why": "another controller fault in progress" if kind in CONTROLLER_FAULTS
                                        else "a plant fault in progress" if kind in PLANT_FAULTS
                                        else "the supervisor was down"})
                else:
                    self.faults.append(rec)
                    log(f"t = {now:7.1f} s: {kind}")
            if now >= next_sample:
                for sv in self.svc.values():
                    if sv.alive():
                        sv.sample(now)
                next_sample += 1.0
            if now >= next_progress:
                log(f"{now / 60:.0f} of {a.minutes:g} min, {sum(1 for f in self.faults if not f.get('skipped'))} faults")
                next_progress += 60.0
            for sv in self.svc.values():  # a service that died on its own is a finding, not restarted
                if sv.lives[-1]["end_ns"] is None and not sv.alive() and not any(
                        f.get("end_s") is None for f in self.faults):
                    sv.lives[-1]["end_ns"] = mono()
                    sv.lives[-1]["died"] = True
                    log(f"{sv.name} (pid {sv.pid}) exited on its own")
            time.sleep(0.05)
        while self.pending:  # restarts still due
            due, action = self.pending.pop(0)
            time.sleep(max(0.0, (due - mono()) * 1e-9))
            action()
        for h in self.helpers:
            try:
                h.wait(15)
            except subprocess.TimeoutExpired:
                h.kill()
        # The board emulator too, last: a restarted one (board_disconnect) is no longer in
        # launch.sh's pid file, and was left running at SCHED_FIFO after the soak.
        # The bridge after the plant, so that its recording holds the last plant run to its end.
        for n in ("plant", "controller", "controller-backup", "supervisor", "board-sim", "bridge"):
            if n in self.svc:
                self.svc[n].stop()
        for n in self.svc:
            try:
                os.remove(os.path.join(a.out, n + ".pid"))
            except OSError:
                pass


def events(path):
    out = []
    try:
        for line in open(path):
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
    except OSError:
        pass
    return out


def analyse(soak):
    a, out = soak.a, soak.a.out
    t0 = soak.t0
    plant = soak.svc["plant"]
    # Each plant run: its summary, its periods, and its telemetry on the soak's clock.
    runs, series = [], []  # series: (t_s, |phi1| deg, |phi2| deg, answered)
    for life in plant.lives:
        f = plant.files(life["gen"])
        s = load(f["summary"]) or {}
        evs = events(f["events"])
        start = [e["mono_ns"] for e in evs if e.get("event") == "loop_start"]
        r = {"gen": life["gen"], "outcome": s.get("outcome"), "fell": s.get("fell"), "safe_stop": s.get("safe_stop"),
             "states_published": s.get("states_published"), "periods": s.get("periods"),
             "commands_rejected": s.get("commands_rejected"), "commands_applied": s.get("commands_applied"),
             "pushes": (s.get("backend", {}).get("scenario") or {}).get("pushes_signalled"),
             "max_abs_phi1_deg": s.get("max_abs_phi1_deg"), "plant_epoch": s.get("plant_epoch"),
             "controller_switches": s.get("controller_switches"),
             "controller_switch_events": sum(1 for e in evs if e.get("event") == "controller_switch")}
        life_end = life["end_ns"] if life["end_ns"] is not None else mono()
        r["board_gone"] = any(f["kind"] == "board_disconnect" and not f.get("skipped") and
                              life["start_ns"] <= t0 + f["t_s"] * 1e9 <= life_end for f in soak.faults)
        p = r["periods"] or {}
        parts = sum(p.get(k, 0) for k in ("answered", "late", "held", "stale", "safe_stop"))
        r["accounted"] = bool(p) and parts == p.get("decided") and \
            p.get("decided") in (r["states_published"], (r["states_published"] or 0) - 1)
        runs.append(r)
        if start and os.path.exists(f["telemetry"]):
            origin = (start[0] - t0) * 1e-9
            with open(f["telemetry"]) as fh:
                for row in csv.DictReader(fh):
                    try:
                        # Answered: a command applied for this state, in its period or late (a
                        # round trip measured); held, stale and SAFE_STOP periods have none.
                        series.append((origin + float(row["t"]), abs(math.degrees(float(row["phi1"]))),
                                       abs(math.degrees(float(row["phi2"]))), math.isfinite(float(row["rtt_us"]))))
                    except (ValueError, KeyError):
                        pass
    series.sort()
    ts = [x[0] for x in series]

    def window(a_s, b_s):
        import bisect
        return series[bisect.bisect_left(ts, a_s):bisect.bisect_right(ts, b_s)]

    for f in soak.faults:
        if f.get("skipped"):
            continue
        start, stop = f["t_s"], f["end_s"] if f["end_s"] is not None else f["t_s"]
        before = window(start - 2.0, start)
        during = window(start, stop + 2.0)
        base = max((x[1] for x in before), default=0.0)
        f["extra_tilt_deg"] = round(max((x[1] for x in during), default=0.0) - base, 3) if during else None
        # Recovery: from the fault to the first of 100 consecutive answered periods after its start.
        run, rec = 0, None
        for x in window(start, stop + 30.0):
            run = run + 1 if x[3] else 0
            if run == 100:
                rec = x[0]
                break
        f["recovery_ms"] = None if rec is None else round(max(0.0, (rec - start) * 1e3 - 100 * 1e3 / a.rate), 1)
        f["unanswered_periods"] = sum(1 for x in during if not x[3])
        f["held"] = bool(during) and max(x[1] for x in during) < 30.0 and rec is not None
    # Resources per process life, per minute (the last sample in each minute).
    resources = {}
    for name, sv in soak.svc.items():
        resources[name] = []
        for life in sv.lives:
            per_min = {}
            for smp in life["samples"]:
                per_min[int(smp["t_s"] // 60)] = smp
            mins = [dict(minute=m, **per_min[m]) for m in sorted(per_min)]
            v = {"gen": life["gen"], "pid": life["pid"], "died_on_its_own": life.get("died", False), "per_minute": mins}
            flat = [m for m in mins if m["minute"] >= 1 + mins[0]["minute"]] if mins else []
            if len(flat) >= 2:
                for key in ("rss_kb", "fds"):
                    first, last = flat[0][key], flat[-1][key]
                    vals = [m[key] for m in flat]
                    growth = (last - first) / first if first else 0.0
                    monotone = len(vals) >= 5 and all(b > c for b, c in zip(vals[1:], vals))
                    v[key + "_growth"] = round(growth, 4)
                    v[key + "_monotone"] = monotone
                # Where RSS grew: kB after the first minute, by part (reported, not judged).
                v["rss_growth_kb_by_part"] = {k: flat[-1][k] - flat[0][k] for k in ("anon_kb", "file_kb", "shmem_kb")
                                              if k in flat[0] and k in flat[-1]}
            resources[name].append(v)
    # SAFE_STOPs: from the supervisors' summaries, every generation.
    # SAFE_STOPs: every supervisor's mode changes to SAFE_STOP, on the soak's clock; one is
    # expected for each board disconnect (within 5 s of it), any other is not.
    sup = soak.svc["supervisor"]
    safe_stops = []
    disconnects = [f["t_s"] for f in soak.faults if f["kind"] == "board_disconnect" and not f.get("skipped")]
    for life in sup.lives:
        for e in events(sup.files(life["gen"])["events"]):
            if e.get("event") == "mode_change" and e.get("to") == "SAFE_STOP":
                t_s = (e["mono_ns"] - t0) * 1e-9
                expected = any(0 <= t_s - d <= 5.0 for d in disconnects)
                safe_stops.append({"gen": life["gen"], "t_s": round(t_s, 3), "reason": e.get("reason"),
                                   "expected": expected})
    for d in disconnects:
        if not any(x["expected"] and 0 <= x["t_s"] - d <= 5.0 for x in safe_stops):
            safe_stops.append({"gen": None, "t_s": d, "reason": "a board disconnect the supervisor did not stop",
                               "expected": False})
    return runs, series, resources, safe_stops


def verdict(soak, runs, resources, safe_stops):
    bad = []
    for r in runs:
        if r["fell"]:
            bad.append(f"plant run {r['gen']} fell")
        ok = ("stabilized", "stopped", "unsettled") + (("backend_fault",) if r.get("board_gone") else ())
        if r["outcome"] not in ok and r["outcome"] is not None:
            bad.append(f"plant run {r['gen']} ended {r['outcome']}")
        if r["outcome"] is None:
            bad.append(f"plant run {r['gen']} left no summary")
        if r["controller_switches"] != r["controller_switch_events"]:
            bad.append(f"plant run {r['gen']}: {r['controller_switches']} controller switches counted, "
                       f"{r['controller_switch_events']} in its events")
        if not r["accounted"]:
            bad.append(f"plant run {r['gen']}: its periods do not add up ({r['periods']}, published {r['states_published']})")
    epochs = [r["plant_epoch"] for r in runs]
    if len(set(epochs)) != len(epochs):
        bad.append("two plant runs announced the same epoch")
    for s in safe_stops:  # only a board disconnect is one the loop may not ride through
        if not s["expected"]:
            bad.append(f"unexpected SAFE_STOP at {s['t_s']} s (supervisor {s['gen']}): {s['reason']}")
    for f in soak.faults:
        if not f.get("skipped") and not f.get("held"):
            bad.append(f"fault {f['kind']} at {f['t_s']} s was not held (extra tilt {f.get('extra_tilt_deg')}, "
                       f"recovery {f.get('recovery_ms')} ms)")
    for name, lives in resources.items():
        for v in lives:
            if v["died_on_its_own"]:
                bad.append(f"{name} (generation {v['gen']}) exited on its own")
            for key in ("rss_kb", "fds"):
                if v.get(key + "_growth", 0) > 0.02:
                    bad.append(f"{name} (generation {v['gen']}): {key} grew {100 * v[key + '_growth']:.1f}% after its first minute")
                if v.get(key + "_monotone"):
                    bad.append(f"{name} (generation {v['gen']}): {key} rose every minute")
    return bad


def plot(soak, series, resources, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("no matplotlib: no plot")
        return
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    step = max(1, len(series) // 20000)
    ax.plot([x[0] / 60 for x in series[::step]], [x[1] for x in series[::step]], lw=0.6, color="tab:blue",
            label="|phi1| (lower link)")
    ax.plot([x[0] / 60 for x in series[::step]], [x[2] for x in series[::step]], lw=0.6, color="tab:orange",
            alpha=0.7, label="|phi2| (rider)")
    colors = {"stop_primary": "C0", "stop_backup": "C1", "kill_primary": "C3", "kill_backup": "C4",
              "supervisor_restart": "C5", "plant_restart": "k", "flood": "C6", "push": "C2", "cpu_hog": "C7",
              "link_down": "C8", "corrupt_burst": "C9", "board_disconnect": "m"}
    seen = set()
    for f in soak.faults:
        if f.get("skipped"):
            continue
        ax.axvline(f["t_s"] / 60, color=colors.get(f["kind"], "grey"), lw=0.8, alpha=0.6,
                   label=f["kind"] if f["kind"] not in seen else None)
        seen.add(f["kind"])
    ax.set_ylabel("tilt [deg]")
    ax.set_title(f"soak: {soak.a.minutes:g} min at {soak.a.rate:g} Hz, {sum(1 for f in soak.faults if not f.get('skipped'))} faults (seed {soak.a.seed})")
    ax.legend(fontsize=7, ncol=4, loc="upper right")
    ax.grid(alpha=0.3)
    svc_color = {"supervisor": "tab:blue", "controller": "tab:red", "controller-backup": "tab:purple",
                 "plant": "tab:green"}
    for name, lives in resources.items():
        first = True
        for v in lives:
            xs = [m["t_s"] / 60 for m in v["per_minute"]]
            ys = [m["rss_kb"] / 1024 for m in v["per_minute"]]
            if xs:
                bx.plot(xs, ys, marker=".", lw=1, color=svc_color.get(name), label=name if first else None)
                first = False
    bx.set_ylabel("RSS [MiB], per minute")
    bx.set_xlabel("time [min]")
    bx.legend(fontsize=7, ncol=4)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    a = parse()
    soak = Soak(a)
    def on_term(*_):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)
    try:
        soak.start()
        soak.run()
    except KeyboardInterrupt:
        log("interrupted: stopping the loop")
        for sv in getattr(soak, "svc", {}).values():
            sv.signal(signal.SIGCONT)
            sv.stop()
        return 130
    runs, series, resources, safe_stops = analyse(soak)
    totals = {k: sum((r["periods"] or {}).get(k, 0) for r in runs)
              for k in ("decided", "answered", "late", "held", "stale", "safe_stop")}
    totals["states_published"] = sum(r["states_published"] or 0 for r in runs)
    totals["commands_rejected"] = {}
    for r in runs:
        for k, n in (r["commands_rejected"] or {}).items():
            totals["commands_rejected"][k] = totals["commands_rejected"].get(k, 0) + n
    totals["plant_runs"] = len(runs)
    totals["controller_switches"] = sum(r["controller_switches"] or 0 for r in runs)
    floods = [load(os.path.join(a.out, f["summary"])) or {} for f in soak.faults if f.get("summary")]
    totals["garbage_sent"] = sum(f.get("sent", 0) for f in floods)
    totals["garbage_rejected"] = sum(totals["commands_rejected"].get(k, 0)
                                     for k in ("non_finite", "out_of_range", "unknown_controller", "unknown_state"))
    totals["pushes_applied"] = sum(r["pushes"] or 0 for r in runs)
    totals["safe_stops_expected"] = sum(1 for x in safe_stops if x["expected"])
    totals["safe_stops_unexpected"] = sum(1 for x in safe_stops if not x["expected"])
    bad = verdict(soak, runs, resources, safe_stops)
    # The recording: per plant run it saw, the states it holds and how many are missing between
    # its first and last (reported; a flood or a CPU hog may cost the bridge, which runs below
    # the loop by design, some states: that is the recording's account, not the loop's).
    recording = None
    if not a.no_record:
        b = load(os.path.join(a.out, "bridge.json")) or {}
        recording = {"file": os.path.join(a.out, "run.mcap"), "outcome": b.get("outcome"),
                     "record": b.get("record"), "plant_runs": b.get("plant_runs", [])}
        if not b:
            bad.append("the bridge wrote no summary: the recording's account is missing")
        elif (b.get("record") or {}).get("error"):
            bad.append(f"the recording failed: {b['record']['error']}")
        for r in recording["plant_runs"]:
            if r.get("missing", 0) < 0:  # more states than the run's seq span: the account counts one twice
                bad.append(f"the recording's account of plant run {r.get('plant_epoch')} holds {-r['missing']} "
                           f"states more than its seq span")
    injected = [f for f in soak.faults if not f.get("skipped")]
    result = {"minutes": a.minutes, "rate_hz": a.rate, "seed": a.seed, "mean_interval_s": a.mean_interval,
              "faults_mode": a.faults, "kinds": a.kinds, "plant": a.plant, "hosts": a.hosts, "sets": a.sets,
              "faults": soak.faults, "plant_runs": runs,
              "resources": resources, "safe_stops": safe_stops, "totals": totals, "recording": recording,
              "verdict": {"held": not bad, "problems": bad}}
    with open(os.path.join(a.out, "soak.json"), "w") as f:
        json.dump(result, f, indent=2)
    plot(soak, series, resources, os.path.join(a.out, "soak.png"))
    print(f"{'t [s]':>8} {'fault':<20} {'held':>5} {'recovery ms':>11} {'extra tilt':>10} {'unanswered':>10}")
    for f in soak.faults:
        if f.get("skipped"):
            print(f"{f['t_s']:8.1f} {f['kind']:<20} {'skip':>5}  ({f['why']})")
            continue
        rec = "-" if f["recovery_ms"] is None else f"{f['recovery_ms']:.1f}"
        tilt = "-" if f["extra_tilt_deg"] is None else f"{f['extra_tilt_deg']:.3f}"
        print(f"{f['t_s']:8.1f} {f['kind']:<20} {'yes' if f['held'] else 'NO':>5} {rec:>11} {tilt:>10} "
              f"{f['unanswered_periods']:>10}")
    d = totals["decided"] or 1
    print(f"periods: {totals['decided']} decided over {len(runs)} plant run(s): answered {totals['answered']} "
          f"({100 * totals['answered'] / d:.3f}%), late {totals['late']}, held {totals['held']}, stale {totals['stale']}, "
          f"SAFE_STOP {totals['safe_stop']}; {len(injected)} faults injected, {totals['pushes_applied']} pushes applied, "
          f"{totals['controller_switches']} controller switches; garbage: {totals['garbage_sent']} sent, "
          f"{totals['garbage_rejected']} rejected for cause")
    for name, lives in resources.items():
        for v in lives:
            if v["per_minute"]:
                m0, m1 = v["per_minute"][0], v["per_minute"][-1]
                parts = ", ".join(f"{k[:-3]} {d:+d} kB" for k, d in v.get("rss_growth_kb_by_part", {}).items())
                print(f"{name:<18} gen {v['gen']:>2}: RSS {m0['rss_kb'] / 1024:.1f} -> {m1['rss_kb'] / 1024:.1f} MiB"
                      f"{' (after minute 1: ' + parts + ')' if parts else ''}, fds "
                      f"{m0['fds']} -> {m1['fds']}, threads {m1['threads']}, CPU {m1['cpu_s']:.1f} s")
    if recording:
        held = sum(r.get("states", 0) for r in recording["plant_runs"])
        missing = sum(r.get("missing", 0) for r in recording["plant_runs"])
        print(f"recording: {recording['file']}: {held} states of {len(recording['plant_runs'])} plant run(s), "
              f"{missing} missing between each run's first and last, "
              f"{sum(r.get('repeated', 0) for r in recording['plant_runs'])} repeats of a run's flagged last state; "
              f"{(recording['record'] or {}).get('messages', 0)} "
              f"messages, {(recording['record'] or {}).get('bytes', 0) / 1e6:.1f} MB")
    print(f"wrote {os.path.join(a.out, 'soak.json')} and soak.png")
    if bad:
        print("VERDICT: NOT HELD")
        for b in bad:
            print("  - " + b)
        return 1
    print("VERDICT: HELD (no fall, no unexpected SAFE_STOP, every period accounted for, resources flat)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
