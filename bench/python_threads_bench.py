#!/usr/bin/python3
"""Wall time of transfers called from Python threads (the GIL is released
while the library works).

Measures, in one run on one machine: one transfer alone, two transfers one
after the other, and two transfers in two Python threads at once; each the
median of --repeats runs, for the library's own thread count 1 and 0 (all
cores). Google Benchmark has no Python binding among Debian's packages, so
this script times with time.perf_counter and prints the same kind of table.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_threads_bench.py [--json out.json]
"""
import argparse
import json
import statistics
import threading
import time

import libblend


def case(resolution):
    patch = libblend.generate("bump", count=4, patch={"resolution": resolution})
    base = libblend.generate("cylinder", radius=1.5, height=3.0, n_around=384, n_along=192)
    placed = libblend.place_patch(patch.mesh, [1.5, 0, 1.5], [1, 0, 0], size=1.0, lift=0.01)
    return placed, base


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def concurrently(fn, n):
    threads = [threading.Thread(target=fn) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--resolution", type=int, default=257, help="patch vertices along a side")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", help="also write the results as JSON")
    args = parser.parse_args()
    patch, base = case(args.resolution)
    results = []
    print(f"patch {patch.n_vertices} vertices, base {base.n_vertices} vertices; "
          f"median of {args.repeats}")
    print(f"{'num_threads':>11} {'one call s':>11} {'two in a row s':>15} {'two threads s':>14} "
          f"{'speed-up':>9}")
    for num_threads in (1, 0):
        def one():
            libblend.transfer(patch, base, num_threads=num_threads)

        one()  # warm-up: the worker pool, the allocator
        alone = statistics.median(timed(one) for _ in range(args.repeats))
        serial = statistics.median(timed(lambda: (one(), one())) for _ in range(args.repeats))
        threaded = statistics.median(timed(lambda: concurrently(one, 2))
                                     for _ in range(args.repeats))
        results.append({"num_threads": num_threads, "one": alone, "two_serial": serial,
                        "two_threads": threaded, "speedup": serial / threaded})
        print(f"{num_threads:>11} {alone:11.3f} {serial:15.3f} {threaded:14.3f} "
              f"{serial / threaded:9.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"patch_vertices": patch.n_vertices, "base_vertices": base.n_vertices,
                       "repeats": args.repeats, "results": results}, f, indent=2)


if __name__ == "__main__":
    main()
