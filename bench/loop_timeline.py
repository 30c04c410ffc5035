#!/usr/bin/env python3
"""Lays out the parallel loops of transfers recorded by `uvp-perf --loop-trace FILE` (a build
configured with -DUVP_LOOP_TRACE=ON; see bench/README.md).

usage: loop_timeline.py TRACE BINARY [--all]
       loop_timeline.py TRACE BINARY --compare TRACE2

For the last transfer in TRACE (or every one with --all): each stage mark and parallel loop with
its time since the transfer's start, the gap since the previous event ended (a stretch no second
thread shares), the loop's call site (resolved with addr2line in BINARY), its duration and its
index count. Then, over all transfers in TRACE: the serial time (sum of the gaps) and the loop time,
minimum and median.

--compare TRACE2: the same transfer recorded in two traces (say at 1 thread in TRACE and at 2 in
TRACE2), event by event: the median gap before each event and the median duration of each loop in
both, and the loop's speed-up (TRACE's duration over TRACE2's). Transfers whose event sequence
differs from the first one's are left out.
"""
import statistics
import os
import subprocess
import sys


def read(path):
    events = []
    try:
        f = open(path, errors='replace')
    except OSError as e:
        sys.exit(f'{path}: {e.strerror}')
    with f:
        for line in f:
            p = line.split()
            try:
                if len(p) >= 3 and p[0] == 'MARK':
                    events.append({'mark': ' '.join(p[2:]), 'start': float(p[1]), 'end': float(p[1])})
                elif len(p) == 5 and p[0] == 'LOOP':
                    events.append({'site': p[1], 'start': float(p[2]), 'end': float(p[3]), 'count': int(p[4])})
            except ValueError:
                sys.exit(f'{path}: not a loop trace (line: {line.strip()[:60]})')
    events.sort(key=lambda e: (e['start'], e['end']))
    runs, current = [], None
    for e in events:
        if e.get('mark') == 'start':
            current = []
            runs.append(current)
        if current is not None:
            current.append(e)
    return runs


def sites(binary, offsets):
    names = {}
    for off in sorted(offsets):
        out = subprocess.run(['addr2line', '-i', '-e', binary, off], capture_output=True, text=True).stdout.split('\n')
        frames = [x for x in out if x and '/usr/' not in x and '??' not in x]
        names[off] = os.path.basename(frames[0]) if frames else off
    return names


def layout(run, names=None):
    """The run's time between loops (serial) and in loops; printed event by event with names."""
    t0 = last = run[0]['start']
    serial = loops = 0.0
    for e in run:
        gap = e['start'] - last
        if names is not None:
            if 'mark' in e:
                print(f"{e['start'] - t0:9.2f}  gap {gap:7.2f}  {e['mark']}")
            else:
                print(f"{e['start'] - t0:9.2f}  gap {gap:7.2f}  loop {names[e['site']]:28s} "
                      f"{e['end'] - e['start']:8.2f} ms  n={e['count']}")
        serial += max(gap, 0.0)
        if 'site' in e:
            loops += e['end'] - e['start']
        last = max(last, e['end'])
    return serial, loops


def medians(runs, names):
    """Per event of the first run: (label, median gap before it, median duration), over the runs
    with the same sequence of events."""
    same = [r for r in runs if [e.get('mark') or e['site'] for e in r] == [e.get('mark') or e['site'] for e in runs[0]]]
    rows = []
    for i, e in enumerate(runs[0]):
        gaps, durations = [], []
        for r in same:
            before = max(x['end'] for x in r[:i]) if i else r[0]['start']
            gaps.append(r[i]['start'] - before)
            durations.append(r[i]['end'] - r[i]['start'])
        label = e['mark'] if 'mark' in e else f"{names[e['site']]} n={e['count']}"
        rows.append((label, statistics.median(gaps), statistics.median(durations), 'site' in e))
    return rows, len(same)


def compare(first, second, binary):
    a, b = read(first), read(second)
    if not a or not b:
        sys.exit('--compare: a trace holds no transfer (a "start" mark)')
    names = sites(binary, {e['site'] for r in a + b for e in r if 'site' in e})
    ra, na = medians(a, names)
    rb, nb = medians(b, names)
    if [r[0] for r in ra] != [r[0] for r in rb]:
        sys.exit('--compare: the two traces record different sequences of loops (not the same transfer)')
    print(f'# medians over {na} and {nb} transfers (ms): gap before, duration, speed-up of each loop')
    for x, y in zip(ra, rb):
        speed = f'{x[2] / y[2]:6.2f}x' if x[3] and y[2] > 0.005 else ''
        print(f'{x[0]:40s} gap {x[1]:7.2f} {y[1]:7.2f}   duration {x[2]:7.2f} {y[2]:7.2f}  {speed}')


def main():
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    if '--compare' in sys.argv:
        if len(args) != 3:
            sys.exit(__doc__)
        return compare(args[0], args[2], args[1])
    if len(args) != 2:
        sys.exit(__doc__)
    runs = read(args[0])
    if not runs:
        sys.exit(f'{args[0]}: no transfer recorded (a "start" mark)')
    names = sites(args[1], {e['site'] for r in runs for e in r if 'site' in e})
    totals = []
    for i, run in enumerate(runs):
        show = '--all' in sys.argv or i == len(runs) - 1
        if show:
            print(f'# transfer {i + 1} of {len(runs)}')
        serial, loops = layout(run, names if show else None)
        totals.append((run[-1]['end'] - run[0]['start'], serial, loops))

    def stat(k):
        v = sorted(t[k] for t in totals)
        return f'min {v[0]:.2f}  median {v[len(v) // 2]:.2f} ms'
    print(f'\n{len(totals)} transfers: whole {stat(0)}; between loops (serial) {stat(1)}; in loops {stat(2)}')


if __name__ == '__main__':
    main()
