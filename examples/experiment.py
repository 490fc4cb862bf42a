"""The paper's experiment: run it (synchronous and asynchronous switching) and write its figures to out/."""

import sys
from pathlib import Path

import numpy as np

from frpqp import paper
from frpqp.paper.figures import all_figures
from frpqp.paper.run import paper_library


def main(out: str = "out") -> list[Path]:
    library = paper_library()
    written = []
    for communication in ("sync", "async"):
        rec = paper.experiment(seed=0, communication=communication, library=library)
        err = np.linalg.norm(rec.actual - rec.desired, axis=-1)
        print(f"{communication}: {rec.status} after {rec.t[-1]:.1f} s; modes {' -> '.join(rec.modes)}")
        print(f"  max tracking error: UAV1 {err[:, 0].max():.3f} m, virtual {err[:, 1:].max():.2e} m")
        for e in rec.log:
            if e.kind in ("invariant-violated", "held", "stopped"):
                print(f"  t = {e.time:7.2f} s  {e.kind}: {e.message}")
        written += all_figures(rec, out)
    for p in written:
        print("wrote", p)
    return written


if __name__ == "__main__":
    main(*sys.argv[1:])
