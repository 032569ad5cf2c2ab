#!/usr/bin/env bash
# The EV3's cost of one control sample, by instruction counting under qemu-arm (BENCHMARKS.md,
# "On the EV3"). Runs build-ev3/ev3_update_cost for N samples and for 0 under
# `qemu-arm -d in_asm,exec,nochain` (every translated block's instructions, every execution of a
# block), and prints per sample: instructions, the share in libgcc's soft-float routines, and
# cycles at the ARM9E-S timings of ARM's TRM (ARM DDI 0165B, ch. 8; the ARM926EJ-S's core):
# a lower bound (every instruction its issue cycles, no interlocks, conditional branches not
# taken) and an upper one (every branch taken: 3 cycles; every load a 1-cycle interlock).
# Caches are not modelled (the loop's code and data are a few KB against 16 KB each). Usage:
#   scripts/ev3-cost.sh [nfoc|loc]... [--samples N]      (default: nfoc loc, 100 samples)
# Needs scripts/build-ev3.sh --no-run first, and python3.
set -euo pipefail
cd "$(dirname "$0")/.."
exe=build-ev3/ev3_update_cost
[ -x "$exe" ] || { echo "ev3-cost: $exe not built (scripts/build-ev3.sh --no-run)" >&2; exit 2; }
n=100
cases=()
while [ $# -gt 0 ]; do
  case $1 in
    --samples) n=$2; shift 2 ;;
    *) cases+=("$1"); shift ;;
  esac
done
[ ${#cases[@]} -gt 0 ] || cases=(nfoc loc)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for c in "${cases[@]}"; do
  qemu-arm -d in_asm,exec,nochain -D "$tmp/0.log" "$exe" "$c" 0 >/dev/null
  qemu-arm -d in_asm,exec,nochain -D "$tmp/n.log" "$exe" "$c" "$n" >"$tmp/out"
  python3 - "$tmp/0.log" "$tmp/n.log" "$n" "$c" "$(cat "$tmp/out")" <<'PY'
import re, sys
from collections import Counter

SOFT = re.compile(r'^(__aeabi_[dfli]|__(add|sub|mul|div|neg)[sd]f3|__(eq|ne|lt|le|gt|ge|un)[sd]f2|'
                  r'__fix|__float|__extend|__trunc|__cmp[sd]f2|__aeabi_cdc|__aeabi_cdr|__aeabi_dcmp|'
                  r'__ieee754|__kernel)')

BRANCH = re.compile(r'^(b|bl|bx|blx)(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)?$')
REGS = {'sb': 9, 'sl': 10, 'fp': 11, 'ip': 12, 'sp': 13, 'lr': 14, 'pc': 15}

def nregs(ops):
    body = ops[ops.find('{') + 1:ops.find('}')] if '{' in ops else ''
    n = 0
    for part in filter(None, (p.strip() for p in body.split(','))):
        if '-' in part:
            a, b = (REGS.get(r, int(r[1:]) if r[1:].isdigit() else 0) for r in part.split('-'))
            n += b - a + 1
        else:
            n += 1
    return max(1, n)

def cycles(mn, ops):
    """(lower, upper) issue cycles of one ARM instruction, ARM9E-S TRM ch. 8."""
    m = BRANCH.match(mn)
    if m:
        return (3, 3) if not m.group(2) else (1, 3)
    if mn.startswith(('ldm', 'pop', 'stm', 'push')):
        n = max(2, nregs(ops))
        extra = 4 if 'pc' in ops and mn.startswith(('ldm', 'pop')) else 0
        return (n + extra, n + extra + 1)
    if mn.startswith('ldr'):
        return (5, 5) if ops.startswith('pc') else (1, 2)
    if mn.startswith('str'):
        return (1, 1)
    if mn.startswith(('umull', 'smull', 'umlal', 'smlal')):
        return (3, 5)
    if mn.startswith(('mul', 'mla')):
        return (2, 4)
    if ops.startswith('pc') and not mn.startswith(('cmp', 'cmn', 'tst', 'teq')):
        return (3, 3)  # a data-processing write to the PC
    return (1, 1)

def count(path):
    blocks, execs = {}, Counter()
    cur, sym = None, ''
    with open(path, errors='replace') as f:
        for line in f:
            if line.startswith('IN:'):
                sym = line[3:].strip()
                cur = None
            elif line.startswith('0x') and ':  ' in line:
                parts = line.split(None, 3)
                pc = int(parts[0].rstrip(':'), 16)
                mn = parts[2] if len(parts) > 2 else ''
                ops = parts[3].strip() if len(parts) > 3 else ''
                if cur is None:
                    cur = pc
                    blocks[cur] = (sym, [])
                blocks[cur][1].append((mn, ops))
            elif line.startswith('Trace'):
                m = re.search(r'\[[0-9a-f]+/([0-9a-f]+)/', line)
                if m:
                    execs[int(m.group(1), 16)] += 1
                cur = None
            else:
                cur = None
    ins = soft = lo = hi = 0
    for pc, k in execs.items():
        if pc not in blocks:
            continue
        s, insns = blocks[pc]
        ins += k * len(insns)
        if SOFT.match(s):
            soft += k * len(insns)
        for mn, ops in insns:
            a, b = cycles(mn, ops)
            lo += k * a
            hi += k * b
    return ins, soft, lo, hi

z = count(sys.argv[1])
f = count(sys.argv[2])
n = int(sys.argv[3])
d = [(b - a) / n for a, b in zip(z, f)]
ins, soft, lo, hi = d
print(f'{sys.argv[4]}: {ins:,.0f} instructions per sample ({100 * soft / ins:.0f} % in soft-float '
      f'routines); {lo:,.0f}-{hi:,.0f} cycles = {lo / 300:,.0f}-{hi / 300:,.0f} us at 300 MHz '
      f'({100 * lo / 300 / 4000:.1f}-{100 * hi / 300 / 4000:.1f} % of the 4 ms period) '
      f'[{sys.argv[5]}]')
PY
done
