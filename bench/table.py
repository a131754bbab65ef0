#!/usr/bin/env python3
"""Formats a `kiln bench` result (DIR/bench.json) as the Markdown table of the README.

    python3 bench/table.py bench-out/bench.json
"""
import json
import sys


def main():
    data = json.load(open(sys.argv[1] if len(sys.argv) > 1 else "bench-out/bench.json"))
    print(f"Machine: {data['machine']}.\n")
    print("| case | configuration | seconds | Mtexel/s | mean° | p99° | max° | note |")
    print("|---|---|---:|---:|---:|---:|---:|---|")
    for r in data["rows"]:
        e = r["error"]
        has_error = e["texels"] > 0
        err = [f"{e[k]:.5f}" if has_error else "" for k in ("mean_deg", "p99_deg", "max_deg")]
        print(f"| {r['name']} | {r['config']} | {r['seconds']:.3f} | {r['mtexel_per_s']:.1f} | "
              f"{err[0]} | {err[1]} | {err[2]} | {r['note']} |")


if __name__ == "__main__":
    main()
