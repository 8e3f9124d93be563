#!/usr/bin/env python3
"""Where the barrier's iterations go at large r (issue: rule-count scaling, item 3).

Runs `tsobs design --verbose` on the benchmark's synthetic lipschitz max-beta rows (model files
from `tsobs_bench --write-models`) in three configurations and writes, per iteration of the
primal-dual method, the phase, gap, dual residual, centring parameter, step lengths, the range of
the blocks' x·z/mu and whether the step was damped (CSV), and a per-run summary on stdout.

  python3 benchmarks/iteration_trace.py TSOBS MODEL_DIR OUT.csv [r ...]

The per-iteration lines are those path.cpp prints with --verbose; the summary's "short" counts
iterations whose smaller step is below 0.5, "gap factor" the geometric mean of gap_{k+1}/gap_k
over the first and the second half of the phase.
"""
import csv, json, re, subprocess, sys, time

IT = re.compile(r"barrier (phase \d) \(primal-dual\): c'x = (\S+)\s+gap = (\S+)\s+\|r\|_inf = (\S+)\s+bound = (\S+)\s+steps = (\d+)")
ST = re.compile(r"barrier (phase \d) \(primal-dual\):\s+sigma = (\S+)\s+step primal = (\S+)\s+dual = (\S+)\s+aff (\S+) (\S+)\s+"
                r"xz/mu in \[(\S+), (\S+)\]\s+worst block (\d+) \(size (\d+)\) reg (\d+) damped (\d+)")
CONFIGS = [
    ("full, ||W_i|| <= 10", ["--bound-p", "1e4", "--bound-w", "10", "--formulation", "full"]),
    ("full, W free, P <= 100", ["--bound-p", "100", "--bound-w", "none", "--formulation", "full"]),
    ("reduced, W free, P <= 100", ["--bound-p", "100", "--bound-w", "none", "--formulation", "reduced"]),
]


def main():
    tsobs, models, out = sys.argv[1], sys.argv[2], sys.argv[3]
    rules = [int(r) for r in sys.argv[4:]] or [64, 256, 1024, 4096]
    rows = []
    for r in rules:
        for name, opts in CONFIGS:
            cmd = [tsobs, "design", f"{models}/synthetic-r{r}.json", "-c", "lipschitz", "-o", "max-beta", *opts,
                   "--verbose", "--no-robustness", "--beta-evaluations", "1", "--json"]
            t0 = time.perf_counter()
            p = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            j = json.loads(p.stdout)
            last = {}
            its = []
            for line in p.stderr.splitlines():
                m = IT.search(line)
                if m:
                    last = {"phase": m.group(1), "gap": float(m.group(3)), "residual": float(m.group(4))}
                    continue
                m = ST.search(line)
                if m and last:
                    its.append({**last, "sigma": float(m.group(2)), "step_primal": float(m.group(3)),
                                "step_dual": float(m.group(4)), "xz_min": float(m.group(7)), "xz_max": float(m.group(8)),
                                "worst_block_size": int(m.group(10)), "damped": int(m.group(12))})
            primal_steps = sum(1 for line in p.stderr.splitlines() if "lambda^2" in line)
            for k, it in enumerate(its):
                rows.append({"rules": r, "config": name, "iteration": k + 1, **it})
            gaps = [it["gap"] for it in its]
            h = len(gaps) // 2

            def factor(a):
                return (a[-1] / a[0]) ** (1.0 / (len(a) - 1)) if len(a) > 1 and a[0] > 0 and a[-1] > 0 else float("nan")

            n = max(1, len(its))
            print(f"r={r:5d} {name:27s} {j.get('status'):10s} {j.get('verdict'):12s} iterations {j.get('iterations'):4d} "
                  f"(primal-dual {len(its)}, primal Newton {primal_steps}) wall {wall:6.2f} s | short {sum(1 for i in its if min(i['step_primal'], i['step_dual']) < 0.5):3d} "
                  f"mean step p {sum(i['step_primal'] for i in its) / n:.2f} d {sum(i['step_dual'] for i in its) / n:.2f} "
                  f"max xz/mu {max((i['xz_max'] for i in its), default=float('nan')):.1e} "
                  f"gap factor {factor(gaps[:h + 1]):.2f} / {factor(gaps[h:]):.2f}", flush=True)
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
