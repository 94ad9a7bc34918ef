#!/usr/bin/env python3
"""ngd-ipm against Clarabel with an input limit (docs/benchmarks.md, "ngd-ipm with limits"):
`design --u-max U --solver clarabel|ipm` alternately REPS times (argv[1], default 3) on the
bundled plant (U = 10 V) and bench/problems/ngd_random_n16/n32 (U = 2x the peak |u| of the
unlimited Clarabel design from x0 = 0.1*ones), medians of the wall time, the steps, and
||K_ipm - K_clarabel||/||K_clarabel||. Needs `cargo build --release` and numpy."""
import json, pathlib, statistics, subprocess, sys, tempfile, time, tomllib

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
OUT = tempfile.mkdtemp() + "/o"
B = str(HERE.parent / "target/release/ngdctl")
def run(args):
    t0 = time.perf_counter()
    r = subprocess.run(["nice", B, "design", *args, "--out", OUT, "--quiet"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    s = json.load(open(OUT + "/summary.json"))
    return wall, s
def plant(path):
    if not path:
        return None
    d = tomllib.load(open(path, "rb"))
    return np.array(d["A"]), np.array(d["B"])
reps = int(sys.argv[1]) if len(sys.argv) > 1 else 3
for path, alpha in [("", "0.018"), (str(HERE / "problems/ngd_random_n16.toml"), "0.01"), (str(HERE / "problems/ngd_random_n32.toml"), "0.01")]:
    base = ([path] if path else []) + ["--alpha", alpha]
    if path:
        A, Bm = plant(path)
        _, s = run(base)
        K = np.array(s["gain"]); x = np.full(A.shape[0], 0.1); acl = A + Bm @ K
        peak = 0.0
        for _ in range(20000):
            peak = max(peak, np.abs(K @ x).max()); x = acl @ x
        umax = 2 * peak
    else:
        umax = 10.0
    lim = base + ["--u-max", f"{umax:.6g}"]
    res = {"clarabel": [], "ipm": []}
    for _ in range(reps):
        for solver in ["clarabel", "ipm"]:
            wall, s = run(lim + ["--solver", solver])
            att = s["solver"]["attempts"]
            res[solver].append((wall, s["solver"]["name"], [(a["settings"]["label"], a["status"], a["iterations"], round(a["solve_time"], 4)) for a in att], np.array(s["gain"]), s["certificate"]["limits"]["input_ratios"]))
    kc, ki = res["clarabel"][-1][3], res["ipm"][-1][3]
    med = {k: statistics.median(r[0] for r in v) for k, v in res.items()}
    print(f"{pathlib.Path(path).name if path else 'bundled'} u_max {umax:.6g}: clarabel {med['clarabel']:.3f} s, ipm {med['ipm']:.3f} s, ratio {med['clarabel']/med['ipm']:.2f}; dK {np.linalg.norm(ki-kc)/np.linalg.norm(kc):.3g}")
    for k in res:
        r = res[k][-1]
        print(f"   {k}: {r[1]} attempts {r[2]} max input ratio {max(x for x in r[4] if x is not None):.3f}")
