"""Writes problems/ngd_random_n{64,96,128}.toml with bench/compare.py's recipe and seeds
(A = randn(n,n)/sqrt(n)*1.2, B = randn(n,n/4), PBH-controllable, W = 1e-4 I, seed 20250107 + n),
the larger siblings of bench/problems/ngd_random_n*.toml.  Run: python3 make_plants.py"""
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "bench"))
import compare  # noqa: E402

for n in (64, 96, 128):
    m = max(1, n // 4)
    A, B = compare.random_plant(np.random.default_rng(compare.SEED + n), n, m)
    text = (
        f"# Random stabilizable plant (crates/ngd-ipm/make_plants.py, bench/compare.py's recipe, seed {compare.SEED + n}):\n"
        f"# A = randn({n},{n})/sqrt({n})*1.2, B = randn({n},{m}), redrawn until PBH-controllable; W = 1e-4 I.\n"
        f'name = "random_n{n}"\nsample_time = 0.01\nW = 1e-4\n'
        f"A = {compare.toml_matrix(A)}\nB = {compare.toml_matrix(B)}\n"
    )
    with open(os.path.join(HERE, "problems", f"ngd_random_n{n}.toml"), "w") as fh:
        fh.write(text)
print("wrote problems/ngd_random_n{64,96,128}.toml")
