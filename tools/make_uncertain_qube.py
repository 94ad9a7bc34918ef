"""Writes plants/qube_servo2_uncertain.toml: the QUBE-Servo 2 model of
plants/qube_servo2_continuous.toml (Quanser's parameters, docs/qube-model.md), discretised by
zero-order hold at Ts = 0.01 s, with four uncertain physical parameters in the affine form
A(d) = A0 + sum d_i A_i, B(d) = B0 + sum d_i B_i, d_i in [lo_i, hi_i] the relative change of
the parameter (Mp -> Mp (1 + d)):

    pendulum mass Mp +-10 %, motor conductance 1/Rm +-15 % (Rm from 7.30 to 9.88 Ohm, i.e.
    -13 % to +18 %: Ac is affine in 1/Rm, not in Rm), arm damping Dr +-50 %, pendulum
    damping Dp +-50 %.

A0, B0 are the ZOH of the nominal model. A_i, B_i are the central differences
(Ad(+h e_i) - Ad(-h e_i)) / (2h), h = 1e-6, of the exact ZOH, i.e. the first-order
sensitivity of the discrete model to d_i. The affine model is then exact to first order; at
the corners of the box it differs from the exact ZOH by the second-order terms, which this
script reports (max |entry| error over the 16 corners) and writes into the file's comment.
Run: python tools/make_uncertain_qube.py (needs numpy, scipy).
"""

import itertools
import pathlib

import numpy as np
import scipy.signal

ROOT = pathlib.Path(__file__).resolve().parents[1]
TS = 0.01
NOMINAL = dict(Rm=8.4, kt=0.042, km=0.042, Mr=0.095, Lr=0.085, Dr=0.0015, Mp=0.024, Lp=0.129, Dp=0.0005, g=9.81)
PARAMS = [("pendulum_mass", "Mp", 0.10), ("motor_conductance", "Gm", 0.15), ("arm_damping", "Dr", 0.50),
          ("pendulum_damping", "Dp", 0.50)]


def continuous(p):
    Jr = p["Mr"] * p["Lr"] ** 2 / 12
    Jp = p["Mp"] * p["Lp"] ** 2 / 12
    l = p["Lp"] / 2
    Jpp = Jp + p["Mp"] * l ** 2
    J0 = Jr + p["Mp"] * p["Lr"] ** 2
    c = p["Mp"] * l * p["Lr"]
    det = J0 * Jpp - c ** 2
    D = p["Dr"] + p["kt"] * p["km"] / p["Rm"]
    g, Dp, ku = p["g"], p["Dp"], p["kt"] / p["Rm"]
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [0, c * p["Mp"] * g * l / det, -Jpp * D / det, -c * Dp / det],
                  [0, J0 * p["Mp"] * g * l / det, -c * D / det, -J0 * Dp / det]], dtype=float)
    B = np.array([[0], [0], [Jpp * ku / det], [c * ku / det]], dtype=float)
    return A, B


def discrete(d):
    p = dict(NOMINAL)
    for (_, key, _), di in zip(PARAMS, d):
        if key == "Gm":  # the motor's conductance 1/Rm: Ac is affine in it
            p["Rm"] = NOMINAL["Rm"] / (1 + di)
        else:
            p[key] = NOMINAL[key] * (1 + di)
    A, B = continuous(p)
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), TS, method="zoh")
    return Ad, Bd


def rows(m):
    return "[\n" + "".join("  [" + ", ".join(repr(float(x)) for x in r) + "],\n" for r in m) + "]"


def main():
    k = len(PARAMS)
    A0, B0 = discrete(np.zeros(k))
    h = 1e-6
    sens = []
    for i in range(k):
        e = np.zeros(k)
        e[i] = h
        (Ap, Bp), (Am, Bm) = discrete(e), discrete(-e)
        sens.append(((Ap - Am) / (2 * h), (Bp - Bm) / (2 * h)))
    worst_a = worst_b = 0.0
    for corner in itertools.product(*[(-r, r) for _, _, r in PARAMS]):
        Ae, Be = discrete(np.array(corner))
        Aa = A0 + sum(c * s[0] for c, s in zip(corner, sens))
        Ba = B0 + sum(c * s[1] for c, s in zip(corner, sens))
        worst_a = max(worst_a, np.max(np.abs(Ae - Aa)))
        worst_b = max(worst_b, np.max(np.abs(Be - Ba)))
    cont = (ROOT / "plants" / "qube_servo2_continuous.toml").read_text()
    W = None
    # W: the ZOH noise of the continuous file (Van Loan), as plants/qube_servo2_continuous.toml gives it.
    Ac, _ = continuous(NOMINAL)
    n = 4
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -Ac
    M[:n, n:] = 0.01 * np.eye(n)
    M[n:, n:] = Ac.T
    E = scipy.linalg.expm(M * TS)
    W = E[n:, n:].T @ E[:n, n:]
    W = (W + W.T) / 2
    out = [
        "# Quanser QUBE-Servo 2 with uncertain physical parameters (issue 29): the model of",
        "# plants/qube_servo2_continuous.toml (docs/qube-model.md), discretised by zero-order hold at",
        "# Ts = 0.01 s, in the affine form A(d) = A + sum d_i A_i, B(d) = B + sum d_i B_i with d_i the",
        "# relative change of a physical parameter. Written by tools/make_uncertain_qube.py: A, B are",
        "# the ZOH of the nominal model; A_i, B_i the central differences (h = 1e-6) of the exact ZOH",
        "# in d_i, so the affine form is exact to first order. At the 16 corners of the box it differs",
        f"# from the exact ZOH by at most {worst_a:.3e} in A and {worst_b:.3e} in B (tests/robust.rs",
        "# recomputes this). W is the Van Loan ZOH of the noise intensity 0.01 I of the continuous file.",
        "",
        'name = "qube_servo2_uncertain"',
        'description = "Quanser QUBE-Servo 2, ZOH at Ts = 0.01 s, Mp +-10 %, 1/Rm +-15 %, Dr and Dp +-50 % (affine, first order)"',
        "sample_time = 0.01",
        "",
        'states = ["theta", "delta", "theta_dot", "delta_dot"]',
        'state_units = ["rad", "rad", "rad/s", "rad/s"]',
        'inputs = ["u"]',
        'input_units = ["V"]',
        "x0 = [0.0, 0.1, 0.0, 0.0]",
        "",
        "A = " + rows(A0),
        "B = " + rows(B0),
        "W = " + rows(W),
        "",
        "# The two encoders, as plants/qube_servo2.toml (docs/qube-model.md: V from 2048 counts",
        "# per revolution, (2 pi / 2048)^2 / 12 rad^2); no parameter moves C.",
        'outputs = ["theta", "delta"]',
        'output_units = ["rad", "rad"]',
        "C = " + rows(np.eye(2, 4)),
        "V = " + rows((2 * np.pi / 2048) ** 2 / 12 * np.eye(2)),
    ]
    for (name, key, r), (Ai, Bi) in zip(PARAMS, sens):
        out += ["", "[[uncertain]]", f'name = "{name}"',
                (f"# 1/Rm -> (1/Rm)(1 + d), d in [-{r}, {r}]" if key == "Gm" else f"# {key} -> {key} (1 + d), d in [-{r}, {r}]"),
                f"range = [{-r}, {r}]",
                "A = " + rows(Ai), "B = " + rows(Bi)]
    (ROOT / "plants" / "qube_servo2_uncertain.toml").write_text("\n".join(out) + "\n")
    print(f"affine vs exact ZOH at the corners: max |dA| {worst_a:.3e}, max |dB| {worst_b:.3e}")


if __name__ == "__main__":
    import scipy.linalg  # noqa: F401  (expm)

    main()
