"""Cost and time of the split (per-vehicle) QPs against the central QP on the same instances.

    .venv/bin/python benchmarks/split_vs_central.py [N] [rho] [seeds] [assign]

Prints one row per seed: method, certified, seconds, SCP iterations, cost J. The split method
is what ``method="auto"`` uses beyond 300 free coefficients; the central one is the same SCP
with one QP over all vehicles (Clarabel).
"""

from __future__ import annotations

import sys
import time

from frpqp.instances import protocol_problem
from frpqp.plan.assignment import assign_goals
from frpqp.plan.scp import SCPOptions, run_scp


def main(argv: list[str]) -> int:
    n = int(argv[0]) if argv else 100
    rho = float(argv[1]) if len(argv) > 1 else 5.0
    seeds = int(argv[2]) if len(argv) > 2 else 2
    assign = len(argv) > 3 and argv[3] == "assign"
    print(f"protocol N = {n}, rho = {rho}, {'optimal' if assign else 'fixed'} assignment")
    print(f"{'seed':>4} {'method':>8} {'certified':>9} {'s':>7} {'its':>4} {'cost J':>9}")
    for seed in range(seeds):
        problem = protocol_problem(n, rho, seed)
        if assign:
            problem, _ = assign_goals(problem)
        for method, backend in (("split", "daqp"), ("central", "clarabel")):
            t = time.perf_counter()
            sol = run_scp(problem, SCPOptions(method=method, backend=backend))
            print(
                f"{seed:>4} {method:>8} {sol.certificate.holds!s:>9} {time.perf_counter() - t:>7.2f} "
                f"{sol.iterations:>4} {sol.cost:>9.4f}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
