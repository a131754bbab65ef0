#!/usr/bin/env python3
"""Formats a `kiln bench` result (DIR/bench.json) as the Markdown table of the README.

    python3 bench/table.py bench-out/bench.json [--only WORD]

--only keeps the rows whose case name contains WORD (e.g. pareto). The verdicts of the run (Pareto
dominance, --compare) follow the table.
"""
import json
import sys


def number(value, digits):
    return "" if value is None or value < 0 else f"{value:.{digits}f}"


def main():
    args = sys.argv[1:]
    only = None
    if "--only" in args:
        i = args.index("--only")
        only = args[i + 1]
        del args[i:i + 2]
    data = json.load(open(args[0] if args else "bench-out/bench.json"))
    print(f"Machine: {data['machine']}.\n")
    print("| case | tool | configuration | seconds | cpu s | compute s | Mtexel/s | mean° | p99° | max° | note |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in data["rows"]:
        if only and only not in r["name"]:
            continue
        e = r["error"]
        has_error = e["texels"] > 0
        err = [f"{e[k]:.5f}" if has_error else "" for k in ("mean_deg", "p99_deg", "max_deg")]
        runs = f" (best of {r['runs']})" if r.get("runs", 1) > 1 else ""
        print(f"| {r['name']} | {r.get('tool', 'kiln')} | {r['config']} | {r['seconds']:.3f}{runs} | "
              f"{number(r.get('cpu_seconds'), 2)} | {number(r.get('compute_seconds'), 3)} | "
              f"{r['mtexel_per_s']:.1f} | {err[0]} | {err[1]} | {err[2]} | {r['note']} |")
    for line in data.get("summary", []):
        print(f"\n- {line}")


if __name__ == "__main__":
    main()
