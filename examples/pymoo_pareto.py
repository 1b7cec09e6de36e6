"""The comfort / road-holding Pareto front of the MR suspension at one speed, with pymoo.

NSGA-II varies the spring stiffness ks (N/m) and the MR damper's force scale; each generation is
ONE batch for suspgpu (population × roads trajectories). The objectives are J1 (RMS sprung-mass
force, N) and J2 (RMS dynamic tyre load, N); the constraint keeps the RMS suspension travel below
a limit. The paper's weighted optimum (J = 0.15 J1 + 0.85 J2, from `suspgpu run` on the same
roads) is then placed relative to the front.

    pip install ./python pymoo
    cargo build --release
    python examples/pymoo_pareto.py --population 40 --generations 30
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.optimize import minimize

import suspgpu

# The study's default search bounds (`suspgpu config --default`, [search]).
KS_BOUNDS = (4_000.0, 60_000.0)
SCALE_BOUNDS = (0.25, 4.0)
WEIGHTS = (0.15, 0.85)


class Suspension(Problem):
    """Minimise (J1, J2) subject to RMS travel <= limit, one batch per generation."""

    def __init__(self, evaluator, travel_limit):
        super().__init__(
            n_var=2,
            n_obj=2,
            n_ieq_constr=1,
            xl=np.array([KS_BOUNDS[0], SCALE_BOUNDS[0]]),
            xu=np.array([KS_BOUNDS[1], SCALE_BOUNDS[1]]),
        )
        self.evaluator = evaluator
        self.travel_limit = travel_limit

    def _evaluate(self, x, out, *args, **kwargs):
        r = self.evaluator.evaluate(x[:, 0], damper_scale=x[:, 1])
        # A design that failed on every road has J = inf: pymoo needs finite numbers.
        worst = np.finfo(np.float64).max
        out["F"] = np.minimum(np.column_stack([r.J1[:, 0], r.J2[:, 0]]), worst)
        out["G"] = np.minimum(r.travel_rms[:, 0] - self.travel_limit, worst)


def weighted_optimum(args):
    """ks* and damper_scale* of `suspgpu run` (mixed objective) on the same roads and speed."""
    out = tempfile.mkdtemp(prefix="suspgpu-pareto-")
    try:
        subprocess.run(
            [
                args.suspgpu, "run", "--model", "mr", "--genome", "stiffness-damping",
                "--speeds", str(args.speed), "--roads", str(args.roads),
                "--length", str(args.length), "--seed", str(args.seed),
                "--population", str(args.population), "--generations", str(args.generations),
                "--bootstrap", "0", "--backend", args.backend, "--quiet", "--out", out,
            ],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        with open(os.path.join(out, "results.json")) as f:
            optimum = json.load(f)["runs"][0]["speeds"][0]["optimum"]
        return optimum["ks"], optimum["damper_scale"]
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--speed", type=float, default=20.0, help="m/s")
    p.add_argument("--roads", type=int, default=8, help="road realisations (class A)")
    p.add_argument("--length", type=float, default=100.0, help="road length, m")
    p.add_argument("--seed", type=int, default=1, help="seed of the roads and of NSGA-II")
    p.add_argument("--population", type=int, default=40)
    p.add_argument("--generations", type=int, default=30)
    p.add_argument("--travel-limit", type=float, default=5e-3, help="RMS travel limit, m")
    p.add_argument("--backend", default="auto", choices=["auto", "gpu", "cpu"])
    p.add_argument(
        "--suspgpu",
        default=shutil.which("suspgpu") or "target/release/suspgpu",
        help="the suspgpu binary, for the weighted optimum",
    )
    args = p.parse_args(argv)

    ev = suspgpu.Evaluator(
        model="mr", speeds=[args.speed], roads=args.roads, length=args.length,
        seed=args.seed, backend=args.backend,
    )
    print(ev.backend_line, file=sys.stderr)
    problem = Suspension(ev, args.travel_limit)
    res = minimize(
        problem, NSGA2(pop_size=args.population), ("n_gen", args.generations),
        seed=args.seed, verbose=False,
    )
    if res.X is None:
        sys.exit(f"no design keeps the RMS travel below {args.travel_limit} m")
    x = np.atleast_2d(res.X)
    front = ev.evaluate(x[:, 0], damper_scale=x[:, 1])
    j1, j2, travel = front.J1[:, 0], front.J2[:, 0], front.travel_rms[:, 0]
    order = np.argsort(j1)
    print(f"Pareto front at {args.speed} m/s, {args.roads} roads, RMS travel <= "
          f"{args.travel_limit * 1e3:.2f} mm ({len(order)} designs):")
    print(f"{'ks [N/m]':>10} {'scale':>7} {'J1 [N]':>9} {'J2 [N]':>9} {'travel [mm]':>11} {'J [N]':>9}")
    for i in order:
        j = WEIGHTS[0] * j1[i] + WEIGHTS[1] * j2[i]
        print(f"{x[i, 0]:10.0f} {x[i, 1]:7.3f} {j1[i]:9.2f} {j2[i]:9.2f} {travel[i] * 1e3:11.3f} {j:9.2f}")

    ks, scale = weighted_optimum(args)
    w = ev.evaluate([ks], damper_scale=[scale])
    wj1, wj2, wtravel = w.J1[0, 0], w.J2[0, 0], w.travel_rms[0, 0]
    dominated = int(np.sum((j1 <= wj1) & (j2 <= wj2) & ((j1 < wj1) | (j2 < wj2))))
    print(f"weighted optimum of `suspgpu run` (J = 0.15 J1 + 0.85 J2): ks = {ks:.0f} N/m, "
          f"scale = {scale:.3f}: J1 = {wj1:.2f} N, J2 = {wj2:.2f} N, travel = {wtravel * 1e3:.3f} mm")
    if wtravel > args.travel_limit:
        print("  it breaks the travel constraint: it lies outside the feasible front")
    elif dominated:
        print(f"  {dominated} front designs dominate it: it lies behind the front")
    else:
        beats = int(np.sum((wj1 <= j1) & (wj2 <= j2) & ((wj1 < j1) | (wj2 < j2))))
        print(f"  no front design dominates it: it lies on the front (it dominates {beats} of them)")

if __name__ == "__main__":
    main()
