#!/usr/bin/env python3
"""KB-API benchmark, issue 12: `fleetkb agent serve --kb-api` against PyPI
KnowledgeCore 2.8.10 (the maintained server of the protocol, ORO's
successor), both driven by the same PyPI pykb client in the same run.

For each server it measures, through pykb:

- the time to add 10,000 facts, one `add` call each;
- find p50/p99 at 10k and at 100k facts (`?x isOn tableN`, `?x rdf:type
  Mug`);
- fact added (on one connection) to event delivered (on another), for a
  subscription on `?y isIn eventBox`: delivered is when pykb has read and
  decoded the event off its socket (its reader thread puts it on its
  internal queue; the script timestamps that put). pykb then hands events
  to callbacks from a thread that polls that queue at 20 Hz
  (`EVENT_POLLING_RATE`), which adds up to 50 ms for any server; the
  callback time is printed too;

and prints the figures, KnowledgeCore/fleetkb ratios and the issue's
targets (find at 100k p50 <= 1 ms, event <= 5 ms).

KnowledgeCore runs as `pip install KnowledgeCore==2.8.10` installs it:
without its optional reasoner (`reasonable`), which is how the issue
measured it (`--no-reasoner` makes that so even where `reasonable` is
installed). With `--reasoner`, KnowledgeCore reasons and both servers are
asked for `Tableware` instead of `Mug` (Mug, Cup and Plate are Tableware,
found by inference on both); KnowledgeCore then re-materializes its whole
model on every `add`, so only `--smoke` sizes finish (the 10k one-call load
was 3,400 facts after 19 minutes, docs/benchmarks.md).

Run (release build first):

    cargo build --release --locked -p fleetkb --bins
    python3 -m pip install pykb==2.5.0 KnowledgeCore==2.8.10
    python3 agent/benches/kb_api_vs_knowledgecore.py [--fleetkb target/release/fleetkb]

`--smoke` runs a few hundred facts in seconds (what CI can afford);
`--kc-budget S` caps the seconds KnowledgeCore may take to load (default
600): past it, the sizes it did not reach are reported as not measured.

KnowledgeCore 2.8.10's launcher calls `ros.step()` even with `--no-ros`;
the script runs a temporary copy with that one line guarded (never a
change to the installed package or to this repository).
"""

import argparse
import os
import queue
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time

import kb

CLASSES = ["Mug", "Cup", "Plate", "Banana", "Apple", "Box"]
TABLEWARE = ["Mug", "Cup", "Plate"]
COLOURS = ["red", "blue", "green"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port, proc, what, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if proc.poll() is not None:
            sys.exit(f"{what} exited with {proc.returncode} before listening")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.1)
    sys.exit(f"{what} did not listen on {port} within {timeout} s")


def facts(start, end, tables):
    """Four facts per object, as agent/benches/service.rs loads them."""
    out = []
    for i in range(start, end):
        o = f"obj{i}"
        out.append(f"{o} rdf:type {CLASSES[i % len(CLASSES)]}")
        out.append(f"{o} isOn table{i % tables}")
        out.append(f"{o} hasColor {COLOURS[i % 3]}")
        out.append(f"{o} isVisible {'true' if i % 4 else 'false'}")
    return out


def ms(seconds):
    return seconds * 1000.0


def pct(samples, q):
    s = sorted(samples)
    return s[round((len(s) - 1) * q)]


def start_fleetkb(binary, work):
    folder = os.path.join(work, "kb")
    subprocess.run(
        [binary, "agent", "init", "--kb", folder, "--hub", "http://127.0.0.1:1",
         "--fleet", "bench", "--robot", "jido", "--token", "bench-token"],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    port = free_port()
    proc = subprocess.Popen(
        [binary, "agent", "serve", "--kb", folder, "--listen", "127.0.0.1:0",
         "--kb-api", f"127.0.0.1:{port}", "--sync-every", "0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=work,
    )
    wait_port(port, proc, "fleetkb agent serve")
    return proc, port, []


def start_knowledgecore(work, reasoner):
    launcher = shutil.which("knowledge_core")
    if launcher is None:
        sys.exit("knowledge_core not found: python3 -m pip install KnowledgeCore==2.8.10")
    text = open(launcher).read()
    guarded = text.replace(
        "            ros.step()\n", "            if args.no_ros:\n                ros.step()\n"
    )
    if guarded == text:
        sys.exit(f"{launcher}: the ros.step() line to guard is not where 2.8.10 has it")
    copy = os.path.join(work, "knowledge_core_no_ros.py")
    with open(copy, "w") as f:
        f.write(guarded)
    port = free_port()
    flags = [] if reasoner else ["--no-reasoner"]
    proc = subprocess.Popen(
        [sys.executable, copy, "--no-ros", *flags, "-q", "-p", str(port)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=work,
    )
    wait_port(port, proc, "KnowledgeCore")
    # KnowledgeCore starts with no ontology: the same class hierarchy
    # fleetkb's bundled ontology has, so both infer the same Tableware.
    schema = [f"{c} rdfs:subClassOf Tableware" for c in TABLEWARE] if reasoner else []
    return proc, port, schema


def stamp_arrivals(client):
    """A queue of (time, event) as pykb's reader thread receives events:
    the put on its internal event queue is wrapped, nothing else."""
    arrivals = queue.Queue()
    internal = client._client._events
    put = internal.put

    def stamped(item, *args, **kwargs):
        arrivals.put((time.perf_counter(), item))
        put(item, *args, **kwargs)

    internal.put = stamped
    return arrivals


def measure(name, port, schema, sizes, finds, rounds, budget, cls):
    """Returns {metric: value} for one server."""
    out = {}
    k = kb.KB(port=port)
    sub = kb.KB(port=port)
    arrivals = stamp_arrivals(sub)
    events = queue.Queue()
    subscribed = False
    if schema:
        k += schema
    objects_max = max(sizes) // 4
    tables = max(objects_max // 20, 1)

    # 10k facts, one add call each.
    first = min(sizes)
    t = time.perf_counter()
    for stmt in facts(0, first // 4, tables):
        k.add([stmt])
    out["add10k_s"] = time.perf_counter() - t
    print(f"  {name}: {first} facts added one call each in {out['add10k_s']:.2f} s", flush=True)

    loaded = first
    load_start = time.perf_counter()
    for size in sorted(sizes):
        while loaded < size:
            if time.perf_counter() - load_start > budget:
                print(f"  {name}: load budget of {budget} s spent at {loaded} facts; "
                      f"{size} not measured", flush=True)
                k.close()
                sub.close()
                return out
            step = min(size - loaded, 4000)
            k.add(facts(loaded // 4, (loaded + step) // 4, tables))
            loaded += step
        # Find.
        samples, hits = [], 0
        find_start = time.perf_counter()
        for i in range(finds):
            # At most a minute of finds (at least 50) for a slow server.
            if i >= 50 and time.perf_counter() - find_start > 60:
                break
            q = [f"?x isOn table{i % tables}", f"?x rdf:type {cls}"]
            t = time.perf_counter()
            r = k.find(q, ["?x"])
            samples.append(time.perf_counter() - t)
            hits += len(r)
        out[f"find{size}_p50"] = pct(samples, 0.5)
        out[f"find{size}_p99"] = pct(samples, 0.99)
        print(f"  {name} at {size} facts: find p50 {ms(out[f'find{size}_p50']):.3f} ms, "
              f"p99 {ms(out[f'find{size}_p99']):.3f} ms "
              f"({len(samples)} finds, {hits / len(samples):.1f} bindings each)", flush=True)
        # Add -> event, through inference.
        if not subscribed:
            # Only the benchmark's own objects match (not the bulk loads).
            pattern = ["?y isIn eventBox"] + ([f"?y rdf:type {cls}"] if cls == "Tableware" else [])
            sub.subscribe(pattern, lambda e: events.put((time.perf_counter(), e)))
            subscribed = True
        delivered, called = [], []
        for i in range(rounds):
            want = f"new{size}_{i}"
            stmts = [f"{want} isIn eventBox", f"{want} rdf:type Mug"]
            t = time.perf_counter()
            k.add(stmts)
            at, got = arrivals.get(timeout=60)
            delivered.append(at - t)
            cb_at, cb_got = events.get(timeout=60)
            called.append(cb_at - t)
            if want not in str(got) or want not in str(cb_got):
                sys.exit(f"{name}: event {got!r} / {cb_got!r} is not about {want}")
        out[f"event{size}_p50"] = pct(delivered, 0.5)
        out[f"event{size}_p99"] = pct(delivered, 0.99)
        out[f"callback{size}_p50"] = pct(called, 0.5)
        print(f"  {name} at {size} facts: add -> event delivered p50 "
              f"{ms(out[f'event{size}_p50']):.2f} ms, p99 {ms(out[f'event{size}_p99']):.2f} ms; "
              f"at pykb's callback p50 {ms(out[f'callback{size}_p50']):.2f} ms", flush=True)
    k.close()
    sub.close()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fleetkb", default="target/release/fleetkb")
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--kc-budget", type=float, default=600.0)
    ap.add_argument("--only", choices=["fleetkb", "knowledgecore"])
    ap.add_argument("--reasoner", action="store_true",
                    help="KnowledgeCore with its reasoner; finds and events through inference")
    args = ap.parse_args()
    sizes = [400, 800] if args.smoke else [10_000, 100_000]
    finds = 50 if args.smoke else 1000
    rounds = 10 if args.smoke else 100
    binary = os.path.abspath(args.fleetkb)
    results = {}
    with tempfile.TemporaryDirectory(prefix="kbapi-bench-") as work:
        for name, starter, budget in [
            ("fleetkb", lambda: start_fleetkb(binary, work), float("inf")),
            ("KnowledgeCore", lambda: start_knowledgecore(work, args.reasoner), args.kc_budget),
        ]:
            if args.only and args.only != name.lower():
                continue
            proc, port, schema = starter()
            try:
                cls = "Tableware" if args.reasoner else "Mug"
                results[name] = measure(name, port, schema, sizes, finds, rounds, budget, cls)
            finally:
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()

    ours, theirs = results.get("fleetkb", {}), results.get("KnowledgeCore", {})
    print()
    print(f"{'metric':<34} {'fleetkb':>12} {'KnowledgeCore':>14} {'KC / fleetkb':>13}")
    rows = [(f"add {min(sizes)} facts, one call each (s)", "add10k_s", 1.0)]
    for size in sizes:
        rows += [
            (f"find p50 at {size} (ms)", f"find{size}_p50", 1000.0),
            (f"find p99 at {size} (ms)", f"find{size}_p99", 1000.0),
            (f"add -> event p50 at {size} (ms)", f"event{size}_p50", 1000.0),
            (f"add -> event p99 at {size} (ms)", f"event{size}_p99", 1000.0),
            (f"  at pykb's callback p50 (ms)", f"callback{size}_p50", 1000.0),
        ]
    for label, key, scale in rows:
        a, b = ours.get(key), theirs.get(key)
        fa = f"{a * scale:12.3f}" if a is not None else f"{'-':>12}"
        fb = f"{b * scale:14.3f}" if b is not None else f"{'not measured':>14}"
        ratio = f"{b / a:12.1f}x" if a and b else f"{'-':>13}"
        print(f"{label:<34} {fa} {fb} {ratio}")
    big = max(sizes)
    if ours:
        find = ours.get(f"find{big}_p50")
        event = ours.get(f"event{big}_p50")
        print()
        print(f"target: fleetkb find at {big} facts p50 <= 1 ms: "
              f"{ms(find):.3f} ms, {'ok' if find <= 0.001 else 'MISSED'}")
        print(f"target: fleetkb add -> event p50 <= 5 ms: "
              f"{ms(event):.2f} ms, {'ok' if event <= 0.005 else 'MISSED'}")


if __name__ == "__main__":
    main()
