"""Library builds and simulation batches on a Dask LocalCluster of 2 worker processes."""

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from frpqp import paper  # noqa: E402
from frpqp.cli import main  # noqa: E402
from frpqp.executors import ClusterError, dask_executor, map_tasks  # noqa: E402
from frpqp.hybrid.batch import simulate_batch  # noqa: E402
from frpqp.hybrid.library import build_library  # noqa: E402
from frpqp.hybrid.tracking import Wind  # noqa: E402
from frpqp.io import (  # noqa: E402
    LibraryFile,
    dump_formations,  # noqa: E402
    load_library,
)
from frpqp.paper.run import paper_library  # noqa: E402

pytestmark = pytest.mark.slow  # seconds each; make test-fast skips them

PAIRS = [("line", "diamond"), ("diamond", "wedge"), ("wedge", "line")]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    ) as c:
        yield c


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster) as cl:
        yield cl


@pytest.fixture(scope="module")
def local_library():
    return paper_library(PAIRS, workers=1)


def _same_library(a, b):
    assert list(a.entries) == list(b.entries)
    assert a.params == b.params
    for pair, ra in a.entries.items():
        rb = b.entries[pair]
        np.testing.assert_allclose(rb.accel_coeffs, ra.accel_coeffs, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rb.pos_coeffs, ra.pos_coeffs, rtol=0, atol=1e-12)
        assert rb.cost == pytest.approx(ra.cost, rel=1e-12)
        assert rb.certificate.holds and rb.certificate.min_separation >= paper.eps * (1 - 1e-9)


def test_library_on_cluster_equals_local_build(client, local_library, tmp_path):
    lib = paper_library(PAIRS, executor=client.get_executor(), store=LibraryFile(tmp_path / "lib.json"))
    _same_library(lib, local_library)
    _same_library(load_library(tmp_path / "lib.json"), local_library)


def test_cli_library_build_through_scheduler_address(cluster, local_library, tmp_path):
    forms = tmp_path / "forms.json"
    dump_formations(paper.formations, forms)
    out = tmp_path / "lib.json"
    pairs = [f"{a}:{b}" for a, b in PAIRS]
    code = main(
        [
            "--no-progress",
            "library",
            "build",
            str(forms),
            "-o",
            str(out),
            "--pairs",
            *pairs,
            "--scheduler",
            cluster.scheduler_address,
            "--center",
            *map(str, paper.center),
        ]
    )
    assert code == 0
    lib = load_library(out)
    # the CLI has no region flag: compare with a local build without UAV1's region
    local = build_library(
        paper.formation_set(), PAIRS, T=paper.T, eps=paper.eps, K=paper.K, center=paper.center, workers=1
    )
    _same_library(lib, local)


def test_simulation_batch_on_cluster_equals_local(client, local_library):
    kw = dict(
        center=paper.center,
        v_max=paper.v_max,
        a_max=paper.a_max,
        dt=0.05,
        hold=1.0,
        wind=[Wind((0,), [0.15, -0.1], gust=0.2, gust_time=3.0)],
        noise=0.01,
    )
    seq = ["line", "diamond", "wedge"]
    local = simulate_batch(local_library, seq, [0, 1], **kw)
    remote = simulate_batch(local_library, seq, [0, 1], executor=client.get_executor(), **kw)
    assert remote == local
    assert [r.status for r in local] == ["completed", "completed"]
    assert local[0].max_error != local[1].max_error  # the seeds differ


def test_map_tasks_keeps_order_and_reraises(client):
    ex = client.get_executor()
    assert map_tasks(abs, [-3, 2, -1], executor=ex) == [3, 2, 1]
    with pytest.raises(TypeError):
        map_tasks(abs, [1, "x"], executor=ex)


@pytest.mark.parametrize(
    "address, match",
    [("not an address!", "not a scheduler address"), ("tcp://127.0.0.1:9", "no Dask scheduler answers")],
)
def test_bad_scheduler_is_a_cluster_error(address, match):
    with pytest.raises(ClusterError, match=match), dask_executor(address, timeout=1.0):
        pass


def test_cli_bad_scheduler_is_one_line_exit_2(tmp_path, capsys):
    forms = tmp_path / "forms.json"
    dump_formations(paper.formations, forms)
    code = main(
        [
            "library",
            "build",
            str(forms),
            "-o",
            str(tmp_path / "l.json"),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--scheduler-timeout",
            "1",
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no Dask scheduler answers" in err[0]
    assert not (tmp_path / "l.json").exists()
