"""What a Taichi parallel loop costs to dispatch on this machine, against the same loop serial.

Each line times 1,700 launches (one rollout's substeps) of a kernel with one loop that clears
``n`` nodes of a crawling-sized grid slot (grid_v_in, grid_m, grid_contact), or does nothing but
one store per iteration, parallel and serial, with the given number of Taichi threads. The
simulator's kernels are serial on the CPU because of what this prints (docs/simulator.md).

    python benchmarks/taichi_dispatch.py            # threads 1 and 2, each in its own process
"""

import argparse
import json
import subprocess
import sys
import time

SUBSTEPS, CELLS = 17, 131072  # one frame's grid slots at the solver's smallest grid capacity
LAUNCHES = 1700  # 100 frames x 17 substeps


def worker(threads: int) -> list[dict]:
    import taichi as ti

    ti.init(arch=ti.cpu, cpu_max_num_threads=threads, log_level=ti.ERROR)
    gv = ti.Vector.field(3, ti.f32, shape=(SUBSTEPS, CELLS))
    gm = ti.field(ti.f32, shape=(SUBSTEPS, CELLS))
    gc = ti.field(ti.f32, shape=(SUBSTEPS, CELLS))

    def clear(serial: bool):
        @ti.kernel
        def k(s: ti.i32, n: ti.i32):
            ti.loop_config(serialize=serial)
            for i in range(n):
                gv[s, i] = ti.Vector.zero(ti.f32, 3)
                gm[s, i] = 0.0
                gc[s, i] = 0.0
        return k

    def store_one(serial: bool):
        @ti.kernel
        def k(s: ti.i32, n: ti.i32):
            ti.loop_config(serialize=serial)
            for _ in range(n):
                gm[s, 0] = 0.0
        return k

    rows = []
    for body, make in (("clear", clear), ("store one", store_one)):
        for serial in (False, True):
            kernel = make(serial)
            for n in (13770, 1000):  # crawling's quick grid, and a small loop
                kernel(0, n)  # compile
                ti.sync()
                t = time.perf_counter()
                for r in range(LAUNCHES):
                    kernel(r % SUBSTEPS, n)
                ti.sync()
                us = (time.perf_counter() - t) / LAUNCHES * 1e6
                rows.append(dict(threads=threads, body=body, loop="serial" if serial else "parallel", n=n,
                                 us_per_launch=round(us, 1)))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    p.add_argument("--threads", default="1,2", help="Taichi CPU thread counts, one process each")
    a = p.parse_args()
    if a.worker is not None:
        print(json.dumps(worker(a.worker)))
        return
    print("| threads | loop body | loop | iterations | us per launch |")
    print("|---:|---|---|---:|---:|")
    for threads in (int(t) for t in a.threads.split(",")):
        out = subprocess.run([sys.executable, __file__, "--worker", str(threads)], check=True,
                             capture_output=True, text=True).stdout
        for r in json.loads(out.strip().splitlines()[-1]):
            print(f"| {r['threads']} | {r['body']} | {r['loop']} | {r['n']:,} | {r['us_per_launch']} |")


if __name__ == "__main__":
    main()
