#!/usr/bin/env python3
"""The soak: `follower run --dry-run --loop` on the bundled recording and `follower step` on a
long rendered walk, side by side, with a busy loop holding the other core, for a given
duration. Every interval it samples each process's resident memory, open file descriptors
and threads (/proc/PID/status, /proc/PID/fd) and its latency p99 over that interval (the
daemon's SIGUSR1 report line; for `step`, the time from writing a frame to reading its
answer, measured here), prints one table row per sample, and ends with a verdict on growth
(docs/faults.md, "The soak", explains the tolerances). Exit status 0 when nothing grows, 1
when something does, 2 on a setup failure.

Usage: soak.py --bin target/release/follower [--duration 3600] [--every 60] [--work DIR]
"""

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time

# Tolerances (justified in docs/faults.md, "The soak").
RSS_SLACK_KIB = 2048  # the latency window (512 KiB) and its copy per report, allocator slack
P99_FACTOR = 3.0  # the last third's median p99 against the first third's ...
P99_SLACK_MS = 10.0  # ... plus this: minute-to-minute p99 varies 3x on a shared machine


def proc_sample(pid):
    """RSS (KiB), open fds and threads of `pid`, or None once it is gone."""
    try:
        rss = threads = None
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    rss = int(line.split()[1])
                elif line.startswith("Threads:"):
                    threads = int(line.split()[1])
        fds = len(os.listdir(f"/proc/{pid}/fd"))
        return rss, fds, threads
    except (FileNotFoundError, ProcessLookupError):
        return None


def quantile(values, q):
    """Nearest-rank quantile (as follower_core::stats)."""
    if not values:
        return None
    s = sorted(values)
    rank = max(1, -(-int(q * len(s) * 1000) // 1000))
    return s[min(len(s), rank) - 1]


class Daemon:
    """`follower run --dry-run --loop`; its stderr read for report lines."""

    def __init__(self, binary):
        self.proc = subprocess.Popen(
            [binary, "run", "--dry-run", "--loop", "--motor-log", os.devnull],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.reports = []
        self.other = []
        self.cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stderr:
            line = line.strip()
            try:
                obj = json.loads(line)
            except ValueError:
                obj = None
            with self.cond:
                if isinstance(obj, dict) and obj.get("kind") == "report":
                    self.reports.append(obj)
                else:
                    self.other.append(line)
                self.cond.notify_all()

    def report(self, timeout=5.0):
        """Asks for a report (SIGUSR1) and waits for it."""
        with self.cond:
            n = len(self.reports)
            self.proc.send_signal(signal.SIGUSR1)
            self.cond.wait_for(lambda: len(self.reports) > n, timeout)
            return self.reports[-1] if len(self.reports) > n else None


def raw_frames(path):
    """The frames of a raw recording (crates/capture/src/rawfile.rs): (width, height, [bytes])."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"FLWRRAW\0":
        raise ValueError(f"{path}: not a raw recording")
    width, height = struct.unpack_from("<II", data, 12)
    frames, pos = [], 32
    while data[pos : pos + 4] == b"FRAM":
        length = struct.unpack_from("<I", data, pos + 20)[0]
        frames.append(data[pos + 24 : pos + 24 + length])
        pos += 24 + length
    return width, height, frames


class Step:
    """`follower step` fed the rendered walk again and again at `fps` frames per second of
    real time, timestamps continuing at the walk's 15 fps; each answer's delay measured."""

    def __init__(self, binary, raw, fps):
        self.width, self.height, self.frames = raw_frames(raw)
        self.proc = subprocess.Popen(
            [binary, "step"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        self.period = 1.0 / fps
        self.lock = threading.Lock()
        self.sent = []  # write times of frames not answered yet
        self.delays = []  # this interval's answer delays, ms
        self.answered = 0
        self.bad_lines = 0
        self.running = True
        threading.Thread(target=self._read, daemon=True).start()
        self.writer = threading.Thread(target=self._write, daemon=True)
        self.writer.start()

    def _write(self):
        n, start = 0, time.monotonic()
        try:
            while self.running:
                frame = self.frames[n % len(self.frames)]
                header = struct.pack("<IIQ", self.width, self.height, n * 1_000_000 // 15)
                with self.lock:
                    self.sent.append(time.monotonic())
                self.proc.stdin.write(header + frame)
                self.proc.stdin.flush()
                n += 1
                wait = start + n * self.period - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            self.proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass

    def _read(self):
        for line in self.proc.stdout:
            now = time.monotonic()
            try:
                ok = "left" in json.loads(line)
            except ValueError:
                ok = False
            with self.lock:
                if not ok:
                    self.bad_lines += 1
                if self.sent:
                    self.delays.append((now - self.sent.pop(0)) * 1e3)
                self.answered += 1

    def interval(self):
        """(answers so far, p99 of this interval's delays in ms), and a new interval."""
        with self.lock:
            d, self.delays = self.delays, []
            return self.answered, quantile(d, 0.99)

    def stop(self):
        self.running = False
        self.writer.join(timeout=5)
        try:
            return self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return None


def verdict(name, rows, columns):
    """Growth checks over `rows` (dicts); returns the failures."""
    fails = []
    if len(rows) < 3:
        return [f"{name}: only {len(rows)} samples"]
    first, last = rows[0], rows[-1]
    half = len(rows) // 2
    rss_growth = last["rss_kib"] - first["rss_kib"]
    late_growth = last["rss_kib"] - rows[half]["rss_kib"]
    print(
        f"  {name}: RSS {first['rss_kib']} -> {last['rss_kib']} KiB ({rss_growth:+d}, "
        f"{late_growth:+d} over the second half); fds {first['fds']} -> {last['fds']}; "
        f"threads {first['threads']} -> {last['threads']}"
    )
    if rss_growth > RSS_SLACK_KIB:
        fails.append(f"{name}: RSS grew {rss_growth} KiB > {RSS_SLACK_KIB}")
    if late_growth > RSS_SLACK_KIB // 2:
        fails.append(f"{name}: RSS grew {late_growth} KiB over the second half")
    if max(r["fds"] for r in rows) > first["fds"]:
        fails.append(f"{name}: open fds grew to {max(r['fds'] for r in rows)}")
    if max(r["threads"] for r in rows) > first["threads"]:
        fails.append(f"{name}: threads grew to {max(r['threads'] for r in rows)}")
    p99 = [r[columns] for r in rows if r[columns] is not None]
    third = max(1, len(p99) // 3)
    if len(p99) >= 3:
        early, late = quantile(p99[:third], 0.5), quantile(p99[-third:], 0.5)
        print(f"  {name}: p99 median of the first third {early:.2f} ms, of the last {late:.2f} ms")
        if late > early * P99_FACTOR + P99_SLACK_MS:
            fails.append(f"{name}: p99 grew from {early:.2f} to {late:.2f} ms")
    else:
        fails.append(f"{name}: too few latency samples")
    return fails


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--duration", type=float, default=3600.0, help="seconds")
    ap.add_argument("--every", type=float, default=60.0, help="seconds between samples")
    ap.add_argument("--walk-frames", type=int, default=150, help="frames of the rendered walk")
    ap.add_argument("--step-fps", type=float, default=30.0)
    ap.add_argument("--work", help="directory for the rendered walk (default: a temporary one)")
    args = ap.parse_args()

    work = args.work or tempfile.mkdtemp(prefix="follower-soak-")
    walk, raw = os.path.join(work, "walk"), os.path.join(work, "raw")
    try:
        subprocess.run(
            [args.bin, "render", "--out", walk, "--count", str(args.walk_frames), "--path", "walk"],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        subprocess.run(
            [args.bin, "record", "--source", f"frames:{walk}", "--out", raw, "--format", "raw"],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"soak: cannot render the walk: {e}", file=sys.stderr)
        return 2

    # The other core: a busy loop (the daemon and step share the remaining one).
    busy = subprocess.Popen(["sh", "-c", "while :; do :; done"])
    daemon = Daemon(args.bin)
    step = Step(args.bin, os.path.join(raw, "frames.raw"), args.step_fps)
    print(
        f"soak: {args.duration:.0f} s, a sample every {args.every:.0f} s; daemon pid "
        f"{daemon.proc.pid}, step pid {step.proc.pid}, busy loop pid {busy.pid}",
        flush=True,
    )
    print(
        f"{'t_s':>6} | {'run RSS KiB':>11} {'fds':>4} {'thr':>4} {'frames':>8} {'p99 ms':>7} "
        f"{'max ms':>7} | {'step RSS KiB':>12} {'fds':>4} {'thr':>4} {'frames':>8} {'p99 ms':>7}",
        flush=True,
    )
    drows, srows, fails = [], [], []
    start = time.monotonic()
    try:
        k = 1
        while True:
            wait = start + k * args.every - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            t = time.monotonic() - start
            ds, ss = proc_sample(daemon.proc.pid), proc_sample(step.proc.pid)
            if ds is None or daemon.proc.poll() is not None:
                fails.append(f"the daemon exited: {daemon.other[-5:]}")
                break
            if ss is None or step.proc.poll() is not None:
                fails.append("follower step exited")
                break
            rep = daemon.report()
            if rep is None:
                fails.append("the daemon did not report on SIGUSR1")
                break
            p99 = rep["interval_latency_p99_us"]
            mx = rep["interval_latency_max_us"]
            drow = {"t": t, "rss_kib": ds[0], "fds": ds[1], "threads": ds[2], "frames": rep["frames"],
                    "p99": None if p99 is None else p99 / 1e3, "max": None if mx is None else mx / 1e3}
            answered, sp99 = step.interval()
            srow = {"t": t, "rss_kib": ss[0], "fds": ss[1], "threads": ss[2], "frames": answered, "p99": sp99}
            drows.append(drow)
            srows.append(srow)
            fmt = lambda v: "-" if v is None else f"{v:.2f}"
            print(
                f"{t:6.0f} | {ds[0]:11d} {ds[1]:4d} {ds[2]:4d} {rep['frames']:8d} {fmt(drow['p99']):>7} "
                f"{fmt(drow['max']):>7} | {ss[0]:12d} {ss[1]:4d} {ss[2]:4d} {answered:8d} {fmt(sp99):>7}",
                flush=True,
            )
            if t + 1e-6 >= args.duration:
                break
            k += 1
    finally:
        code = step.stop()
        daemon.proc.send_signal(signal.SIGTERM)
        try:
            daemon.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            daemon.proc.kill()
            fails.append("the daemon did not stop on SIGTERM within 10 s")
        busy.kill()
        busy.wait()
    if code != 0:
        fails.append(f"follower step exited with {code} at the end of its input")
    if step.bad_lines:
        fails.append(f"follower step answered {step.bad_lines} lines that are not its JSON")
    if daemon.proc.returncode != 0:
        fails.append(f"the daemon exited with {daemon.proc.returncode} on SIGTERM")
    print("verdict:")
    fails += verdict("run", drows, "p99") + verdict("step", srows, "p99")
    summary = [l for l in daemon.other if l.startswith("{")]
    if summary:
        print(f"  run's summary: {summary[-1]}")
    for f in fails:
        print(f"  FAIL {f}")
    print("  PASS: nothing grows" if not fails else f"  {len(fails)} failure(s)")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
