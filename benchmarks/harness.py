"""The one benchmark harness: every script's forked child with a hard limit, tables, "met", the shifted
geometric mean, JSON records, and the machine, versions and commit a result came from.

The scripts (``bench_*.py``, ``run.py``) import these instead of keeping copies:
:func:`fork` (a child process with a pipe, killed at its limit), :func:`run_case` (one case
in one child), :func:`table`, :func:`met`, :func:`sgm`, :func:`fmt_time`, :func:`plain`,
:func:`write_json`, :func:`machine`, :func:`loadavg`, :func:`versions`, :func:`git_commit`.

Every case runs in a forked child process (``multiprocessing`` "fork" context): the child
inherits the imported modules, times the solve itself with ``time.perf_counter`` and
reports ``ru_maxrss``; the parent kills it when the case's wall-clock budget runs out and
records a timeout (a failure). Results are plain dicts, written as JSON under
``benchmarks/results/`` for ``benchmarks/run.py`` to render.

Solver names
------------
- ``"osqp"``, ``"clarabel"``, ``"daqp"``: frpqp's persistent backends (no fallbacks);
- ``"qpsolvers:<name>"``: frpqp's generic backend (problem rebuilt through qpsolvers each QP);
- ``"peer:piqp"``, ``"peer:proxqp"``: persistent PIQP / ProxQP (benchmarks/peers/persistent_qp.py);
- ``"peer:cvxpy"``: the same SCP with each QP modelled in CVXPY (benchmarks/peers/cvxpy_scp.py);
- ``"peer:casadi"``: the non-convex problem handed to CasADi + IPOPT (benchmarks/peers/casadi_ipopt.py);
- ``"auto"``: frpqp's defaults (``frpqp.solve_problem(problem, assign=...)``: backend "auto",
  method "auto"); FRPQP_BENCH_SWARM_BACKEND=<name> forces a backend instead;
- ``"method:<m>"``: frpqp's default backend with ``method=<m>`` (``"split"``, ``"central"``).

Every certified record also has ``lb`` (the cost of the unconstrained minimum-energy
trajectories with the same boundary data, :func:`corpus.unconstrained`, of the problem solved,
after goal assignment) and ``j_lb`` = cost / lb.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata as md
import inspect
import json
import math
import multiprocessing as mp
import os
import platform
import resource
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS_DIR = HERE / "results"
QUICK = os.environ.get("FRPQP_BENCH_QUICK", "") not in ("", "0")

if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))


def swarm_backend(n: int) -> str:
    """The backend the swarm benchmarks use: frpqp's default (override: FRPQP_BENCH_SWARM_BACKEND)."""
    forced = os.environ.get("FRPQP_BENCH_SWARM_BACKEND")
    if forced:
        return forced
    return str(inspect.signature(_solve_problem()).parameters["backend"].default)


def _solve_problem() -> Any:
    import frpqp

    return frpqp.solve_problem


# ---- instances -------------------------------------------------------------------------------


def make_problems(spec: dict[str, Any]) -> list[Any]:
    """The problems of a case: the paper's four reconfigurations, one protocol instance, or a show transition.

    ``"shapes"``: from the point cloud ``spec["from"]`` to ``spec["to"]``
    (:func:`frpqp.instances.shapes.show_shape`, ``spacing`` apart, both centred 20 m up), ``T``,
    ``eps``, K = 6.
    """
    if spec["instance"] == "paper":
        from frpqp import paper

        return [paper.problem(a, b) for a, b in paper.reconfigurations()]
    if spec["instance"] == "shapes":
        import frpqp
        from frpqp.instances.shapes import show_shape

        n, spacing = int(spec["n"]), float(spec.get("spacing", 1.0))
        start, goal = (show_shape(spec[k], n, spacing=spacing, center=(0.0, 0.0, 20.0)) for k in ("from", "to"))
        return [frpqp.Problem(initial=start, final=goal, T=float(spec.get("T", 20.0)), eps=float(spec["eps"]), K=6)]
    from frpqp.instances import protocol_problem

    return [protocol_problem(int(spec["n"]), float(spec["rho"]), int(spec.get("seed", 0)))]


# ---- one solve -------------------------------------------------------------------------------


def _make_backend(name: str) -> Any:
    if name == "peer:cvxpy":
        from peers.cvxpy_scp import CvxpyBackend

        return CvxpyBackend()
    if name == "peer:piqp":
        from peers.persistent_qp import PIQPBackend

        return PIQPBackend()
    if name == "peer:proxqp":
        from peers.persistent_qp import ProxQPBackend

        return ProxQPBackend()
    from frpqp.qp import make_backend

    return make_backend(name)


def _scp_solve(problem: Any, backend: str, assign: bool, max_iter: int) -> Any:
    """frpqp's SCP with exactly one QP backend (central QP: the backend does the work)."""
    import frpqp
    from frpqp.plan.assignment import assign_goals
    from frpqp.plan.scp import SCPOptions, run_scp

    if backend == "auto":
        if os.environ.get("FRPQP_BENCH_SWARM_BACKEND"):
            return frpqp.solve_problem(
                problem, backend=swarm_backend(problem.n_vehicles), assign=assign, max_iter=max_iter
            )
        return frpqp.solve_problem(problem, assign=assign, max_iter=max_iter)
    if backend.startswith("method:"):
        return frpqp.solve_problem(problem, assign=assign, max_iter=max_iter, method=backend.split(":", 1)[1])
    fields = {f.name for f in dataclasses.fields(SCPOptions)}
    tol = inspect.signature(frpqp.solve_problem).parameters["tol"].default
    kw: dict[str, Any] = dict(backend=(_make_backend(backend),), tol=tol, max_iter=max_iter)
    if "method" in fields:
        kw["method"] = "central"
    perm = None
    if assign:
        problem, perm = assign_goals(problem)
    sol = run_scp(problem, SCPOptions(**kw))
    return dataclasses.replace(sol, permutation=perm) if perm is not None else sol


def _failure_fields(exc: BaseException) -> dict[str, Any]:
    out: dict[str, Any] = {"error": f"{type(exc).__name__}: {str(exc)[:300]}"}
    for attr in ("kind", "pair", "time", "violation"):
        v = getattr(exc, attr, None)
        if v is not None:
            out[f"fail_{attr}"] = plain(v)
    traj = getattr(exc, "solution", None)
    if traj is not None:
        try:
            from frpqp import certify

            cert = certify(traj)
            out.update(
                min_separation=cert.min_separation,
                worst_pair=list(cert.pair),
                worst_time=cert.time,
                slack=cert.eps - cert.min_separation,
                cost=float(traj.cost),
            )
            lb = lower_bound([traj])
            if lb:
                out.update(lb=lb, j_lb=float(traj.cost) / lb)
        except Exception as e2:  # noqa: BLE001 - inspection only
            out["inspect_error"] = repr(e2)[:200]
    return out


def plain(v: Any) -> Any:
    """``v`` as JSON data: numpy scalars and arrays as Python numbers and lists, non-finite floats as strings."""
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else str(f)
    if isinstance(v, (tuple, list, np.ndarray)):
        return [plain(x) for x in v]
    return v


def execute(spec: dict[str, Any]) -> dict[str, Any]:
    """Run a case in this process: ``rounds`` repetitions, the last one's answers kept."""
    problems = make_problems(spec)
    solver, assign = spec["solver"], bool(spec.get("assign", False))
    max_iter = int(spec.get("max_iter", 100))
    times: list[float] = []
    out: dict[str, Any] = {}
    profile = spec.get("profile")
    for r in range(int(spec.get("rounds", 1))):
        sols: list[Any] = []
        failure: dict[str, Any] | None = None
        prof = None
        if profile and r == 0:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        t0 = time.perf_counter()
        for p in problems:
            try:
                if solver == "peer:casadi":
                    from peers.casadi_ipopt import solve_ipopt

                    sols.append(solve_ipopt(p, assign=assign))
                else:
                    sols.append(_scp_solve(p, solver, assign, max_iter))
            except Exception as exc:  # an uncertified answer or a solver failure is a result
                failure = _failure_fields(exc)
                if spec.get("trace"):
                    failure["traceback"] = traceback.format_exc()[-2000:]
                break
        times.append(time.perf_counter() - t0)
        if prof is not None:
            prof.disable()
            out["profile"] = _profile_text(prof, int(spec.get("profile_top", 25)))
            out["profile_top"] = _profile_rows(prof, int(spec.get("profile_top", 25)))
            out["profile_cum"] = _profile_rows(prof, int(spec.get("profile_top", 25)), cumulative=True)
        if failure is not None:
            out.update(failure)
            out["certified"] = False
            break
        out.update(_summary(sols))
    out["times"] = times
    out["time"] = float(np.median(times))
    return out


def lower_bound(sols: list[Any]) -> float | None:
    """Sum over ``sols`` of LB, the unconstrained minimum-energy cost of the problem each solved."""
    try:
        from corpus import unconstrained

        return float(sum(unconstrained(s.problem).cost for s in sols))
    except Exception:  # noqa: BLE001 - a figure for the tables only
        return None


def _summary(sols: list[Any]) -> dict[str, Any]:
    certs = [s.certificate for s in sols]
    worst = min(range(len(certs)), key=lambda k: certs[k].min_separation)
    c = certs[worst]
    hist = [h for s in sols for h in getattr(s, "history", [])]
    rows = [h.get("rows") for h in hist if h.get("rows") is not None]
    pairs = [h.get("pairs") for h in hist if h.get("pairs") is not None]
    cost = float(sum(s.cost for s in sols))
    lb = lower_bound(sols)
    return dict(
        certified=all(bool(x.holds) for x in certs),
        cost=cost,
        lb=lb,
        j_lb=cost / lb if lb else None,
        iterations=int(sum(getattr(s, "iterations", 0) for s in sols)),
        min_separation=float(c.min_separation),
        worst_pair=[int(x) for x in c.pair],
        worst_time=float(c.time),
        slack=float(c.eps - c.min_separation),
        status=",".join(str(getattr(s, "status", "")) for s in sols),
        backend_used=",".join(sorted({str(getattr(s, "backend", "")) for s in sols})),
        max_rows=int(max(rows)) if rows else None,
        max_pairs=int(max(pairs)) if pairs else None,
    )


def _profile_text(prof: Any, top: int) -> str:
    import io
    import pstats

    buf = io.StringIO()
    st = pstats.Stats(prof, stream=buf)
    st.sort_stats("cumulative").print_stats(top)
    buf.write("\n--- by internal time ---\n")
    st.sort_stats("tottime").print_stats(top)
    text = buf.getvalue()
    root = str(Path(__file__).resolve().parents[1]) + "/"
    return text.replace(root, "")


def _profile_rows(prof: Any, top: int, cumulative: bool = False) -> list[dict[str, Any]]:
    """Top functions by internal time (or, with ``cumulative``, frpqp's own by cumulative time)."""
    import pstats

    st = pstats.Stats(prof)
    root = str(Path(__file__).resolve().parents[1]) + "/"
    rows = []
    for (file, line, func), (_cc, nc, tt, ct, _) in st.stats.items():  # type: ignore[attr-defined]
        rows.append(dict(function=f"{file.replace(root, '')}:{line}({func})", calls=nc, tottime=tt, cumtime=ct))
    if cumulative:
        rows = [r for r in rows if r["function"].startswith("frpqp/")]
        rows.sort(key=lambda r: -r["cumtime"])
    else:
        rows.sort(key=lambda r: -r["tottime"])
    return rows[:top]


def _child(spec: dict[str, Any], conn: Any) -> None:
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    try:
        out = execute(spec)
    except BaseException as exc:  # noqa: BLE001 - report, never hang the parent
        out = {
            "certified": False,
            "error": f"{type(exc).__name__}: {str(exc)[:300]}",
            "traceback": traceback.format_exc()[-2000:],
        }
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out["base_rss_mb"] = base / 1024.0
    conn.send(out)
    conn.close()


_WARM: set[tuple[str, bool]] = set()


def warm(solver: str, assign: bool) -> None:
    """Solve a 4-vehicle protocol instance in this process once per (solver, assign).

    Forked children inherit what this imported and cached (lazily imported modules, bases),
    so a case's time is the solve, not first-call set-up.
    """
    if (solver, assign) in _WARM:
        return
    _WARM.add((solver, assign))
    names = [solver] + (["daqp", "clarabel", "method:split", "method:central"] if solver == "auto" else [])
    for name in names:
        try:
            execute(dict(instance="protocol", n=4, rho=5.0, seed=0, assign=assign, solver=name))
        except Exception:  # noqa: BLE001 - warming only; the case itself reports failures
            pass


@dataclasses.dataclass(frozen=True)
class Child:
    """A forked child process, the reading end of its pipe, and when it started (``perf_counter``)."""

    proc: Any
    conn: Any
    t0: float

    def kill(self) -> None:
        """End the child now (its limit has run out, or its answer is in) and reap it."""
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)


def fork(target: Any, *args: Any, duplex: bool = False) -> Child:
    """Run ``target(*args, conn)`` in a forked child (``multiprocessing`` "fork"); it sends on ``conn``.

    The child inherits what the parent imported and warmed, so its times are the solve's; the
    parent waits on ``Child.conn`` for as long as its limit allows, then :meth:`Child.kill`.
    With ``duplex`` the parent can also send on ``Child.conn`` (jobs for a long-lived worker).
    """
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=duplex)
    t0 = time.perf_counter()
    proc = ctx.Process(target=target, args=(*args, child), daemon=True)
    proc.start()
    child.close()
    return Child(proc, parent, t0)


def run_case(spec: dict[str, Any], budget: float) -> dict[str, Any]:
    """Run ``spec`` in a forked child with a wall-clock budget (s); a timeout is a failure."""
    warm(str(spec["solver"]), bool(spec.get("assign", False)))
    child = fork(_child, spec)
    proc, t0 = child.proc, child.t0
    out: dict[str, Any]
    if child.conn.poll(budget):
        try:
            out = child.conn.recv()
        except EOFError:
            out = {"certified": False, "error": "child died without an answer"}
        proc.join(10)
    else:
        child.kill()
        out = {
            "certified": False,
            "timeout": True,
            "time": None,
            "error": f"timeout: no answer within the {budget:g} s budget",
        }
    if proc.exitcode not in (0, None) and "error" not in out:
        out["error"] = f"child exit code {proc.exitcode}"
    out["wall"] = time.perf_counter() - t0
    out["budget"] = budget
    out["spec"] = {k: v for k, v in spec.items() if k != "profile"}
    out.setdefault("timeout", False)
    return out


# ---- records ---------------------------------------------------------------------------------


class Recorder:
    """Collects the records of one bench script and rewrites its JSON after every case."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.path = RESULTS_DIR / f"{name}.json"
        self.records: list[dict[str, Any]] = []
        self.started = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def add(self, key: str, record: dict[str, Any], **extra: Any) -> dict[str, Any]:
        rec = {"key": key, **extra, **record}
        self.records.append(rec)
        self.write()
        return rec

    def write(self) -> None:
        write_json(self.path, {"name": self.name, "quick": QUICK, "records": self.records})


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.integer, np.floating, np.ndarray)):
        return plain(o)
    return str(o)


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` atomically (a temporary file beside it, then a rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_json_default))
    tmp.replace(path)


# ---- tables ----------------------------------------------------------------------------------


def sgm(values: list[float], shift: float) -> float:
    """Shifted geometric mean, as qpbenchmark's ``shgeom``: exp(mean(log(v + shift))) - shift (NaN if empty)."""
    if not len(values):
        return math.nan
    return math.exp(sum(math.log(v + shift) for v in values) / len(values)) - shift


def table(head: list[str], rows: list[list[Any]]) -> str:
    """A markdown table."""
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def met(ok: bool | None) -> str:
    """A target's verdict: **met**, **not met**, or - (not evaluable)."""
    return "-" if ok is None else ("**met**" if ok else "**not met**")


def fmt_time(t: float | None) -> str:
    """Seconds, with a readable unit."""
    if t is None or not math.isfinite(t):
        return "-"
    if t < 1e-3:
        return f"{t * 1e6:.0f} us"
    if t < 1:
        return f"{t * 1e3:.1f} ms"
    return f"{t:.2f} s"


# ---- where a result came from ----------------------------------------------------------------

_REPO = Path(__file__).resolve().parent.parent


def machine() -> dict[str, str]:
    """CPU (lscpu), memory and the load average now: the machine a result came from."""
    info: dict[str, str] = {}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            if k.strip() in (
                "Model name",
                "CPU(s)",
                "Thread(s) per core",
                "Core(s) per socket",
                "Architecture",
            ):
                info[k.strip()] = v.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                info["Memory"] = f"{int(line.split()[1]) / 1024**2:.1f} GiB"
    except OSError:
        pass
    info["Load average at render"] = loadavg()
    return info


def loadavg() -> str:
    """The 1, 5 and 15 minute load averages now ("?" where /proc has none)."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def versions(packages: list[str]) -> dict[str, str]:
    """Python and the given packages' versions ("not installed" where absent)."""
    v = {"python": platform.python_version()}
    for p in packages:
        try:
            v[p] = md.version(p)
        except md.PackageNotFoundError:
            v[p] = "not installed"
    return v


def git_commit() -> str:
    """HEAD, and whether frpqp/ has uncommitted changes."""
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=_REPO,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "frpqp"],
            cwd=_REPO,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        return rev + (" (frpqp/ with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "?"
