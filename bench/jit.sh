#!/usr/bin/env bash
# jit.sh: where lavapipe's JIT-compiled shader spends its time, instruction by instruction. Mesa's release
# builds have no GALLIVM_DEBUG=asm, and perf sees the shader as anonymous memory with no symbols, so this
# starts a long bake, samples it with `perf record`, copies the process's anonymous executable mappings
# (the JIT code) out with gdb while it still runs, disassembles them with objdump and prints the hottest
# 100-instruction stretches, then the hottest stretch's code with each instruction's samples. A sample
# lands on the instruction after a stalled one (a load's consumer shows its latency).
#
#   bench/jit.sh "BAKE ARGS" [KILN] [--delay S] [--seconds S] [--out DIR]
#   e.g. bench/jit.sh "--mesh bench-out/solid/sphere.glb --solid /work/tmp/t.exr --pattern turbulence
#          --octaves 6 --size 8192 --samples 4 --format float --compression none --padding 0"
# The bake must run longer than delay + seconds (defaults 2.5 and 1.5). Needs perf, gdb and objdump
# (binutils); ptrace must be allowed (as root, or kernel.yama.ptrace_scope 0).
set -euo pipefail
[[ $# -ge 1 ]] || { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
args="$1"
shift
kiln="$(dirname "$here")/build/release/kiln"
delay=2.5 seconds=1.5 out=bench-out/jit
while [[ $# -gt 0 ]]; do
  case "$1" in
    --delay) delay="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    *) kiln="$1"; shift ;;
  esac
done
for tool in perf gdb objdump python3; do
  command -v "$tool" >/dev/null || { echo "error: $tool is not installed" >&2; exit 2; }
done
[[ -x "$kiln" ]] || { echo "error: $kiln: not an executable" >&2; exit 2; }
mkdir -p "$out"
rm -f "$out"/jit_*.bin

# shellcheck disable=SC2086
"$kiln" bake --force $args --quiet > "$out/kiln.log" 2>&1 &  # killed when copied: "cancelled"
pid=$!
trap 'kill "$pid" 2>/dev/null || true' EXIT
sleep "$delay"
kill -0 "$pid" 2>/dev/null || { echo "error: the bake ended within --delay $delay s; make it larger" >&2; exit 1; }
perf record -q -F 2000 -p "$pid" -o "$out/perf.data" -- sleep "$seconds" 2> /dev/null || true  # its status is sleep's or a signal's
kill -0 "$pid" 2>/dev/null || { echo "error: the bake ended while sampled; make it larger" >&2; exit 1; }
# Anonymous executable mappings, without the kernel's [vdso]: the JIT code.
while read -r range perms _ _ _ path; do
  [[ "$perms" == *x* && -z "${path:-}" ]] || continue
  gdb -p "$pid" -batch -ex "dump binary memory $out/jit_${range%-*}.bin 0x${range%-*} 0x${range#*-}" > "$out/gdb.log" 2>&1 || true
done < "/proc/$pid/maps"
kill "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
trap - EXIT
compgen -G "$out/jit_*.bin" > /dev/null || { echo "error: no anonymous executable mapping found" >&2; exit 1; }
: > "$out/jit.asm"
for bin in "$out"/jit_*.bin; do
  base="${bin##*/jit_}"
  objdump -b binary -m i386:x86-64 -D --adjust-vma="0x${base%.bin}" "$bin" >> "$out/jit.asm"
done
perf script -i "$out/perf.data" -F ip 2> /dev/null > "$out/ips.txt"

python3 - "$out" <<'EOF'
import collections, re, sys
out = sys.argv[1]
hits = collections.Counter(int(l, 16) for l in open(f"{out}/ips.txt") if l.strip())
code = []
for line in open(f"{out}/jit.asm"):
    m = re.match(r"\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(.*)", line)
    if m and m.group(2):
        code.append((int(m.group(1), 16), m.group(2)))
total = sum(hits.values())
in_jit = sum(hits[a] for a, _ in code)
print(f"{total} samples, {in_jit} ({100 * in_jit / max(total, 1):.1f} %) in {len(code)} JIT instructions")
ops = collections.Counter()
for a, text in code:
    ops[text.split()[0]] += hits[a]
print("by mnemonic:", ", ".join(f"{op} {100 * n / max(in_jit, 1):.1f} %" for op, n in ops.most_common(12)))
chunks = [(sum(hits[a] for a, _ in code[i:i + 100]), i) for i in range(0, len(code), 100)]
print("hottest stretches of 100 instructions (share of the JIT samples, first address):")
for n, i in sorted(chunks, reverse=True)[:6]:
    print(f"  {100 * n / max(in_jit, 1):5.1f} %  {code[i][0]:#x}")
_, best = max(chunks)
print(f"the hottest stretch (samples, address, instruction):")
for a, text in code[best:best + 100]:
    print(f"  {hits[a]:5d}  {a:#x}  {text}")
EOF
