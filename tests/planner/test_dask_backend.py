"""planner.dask_backend at the unit level: target parsing (what test_dask.py does not try), the code
identity two machines must share, DaskBackend.open's checks of a cluster (against a stand-in client:
no scheduler, no worker, other Dask, no spacerrt, other code, workers of other numerics) and what it
closes, describe() and
close(), and run()'s contract on an in-process cluster (every result once, errors, JobFailed, the
initializer per call).  Real clusters, worker processes and killed workers are in
tests/planner/campaign/test_dask.py."""
from __future__ import annotations

import os
import platform

import numpy
import pytest

from planner import dask_backend
from planner.dask_backend import CONNECT_TIMEOUT_S, DaskBackend, DaskTarget, code_identity, parse_target
from planner.errors import UserError
from planner.numerics import numerics_identity
from planner.parallel import JobFailed


def test_targets_are_stripped_and_ports_checked_at_both_ends():
    assert parse_target("  local:2 \n") == DaskTarget("local:2", 2, None)
    assert parse_target("tcp://10.0.0.7:1").address == "tcp://10.0.0.7:1"
    assert parse_target("tls://node-3.cluster.lab:65535") == DaskTarget("tls://node-3.cluster.lab:65535", None,
                                                                        "tls://node-3.cluster.lab:65535")
    with pytest.raises(UserError, match=r"^--dask 'tcp://h:65536': local:N"):
        parse_target("tcp://h:65536")


def test_a_bad_target_names_the_option_it_came_from():
    with pytest.raises(UserError, match=r"^--cluster local:-1: local:N with N an integer >= 1"):
        parse_target("local:-1", option="--cluster")
    with pytest.raises(UserError, match=r"^--cluster 'tcp://-h:1': local:N \(a cluster of N processes here\)"):
        parse_target("tcp://-h:1", option="--cluster")


def test_code_identity_names_the_sources_python_and_the_packages():
    identity = code_identity(("no-such-package-for-spacerrt",))
    assert set(identity) == {"spacerrt sources sha256", "python", "numpy", "scipy", "sympy", "casadi",
                             "no-such-package-for-spacerrt"}
    assert len(identity["spacerrt sources sha256"]) == 64 and int(identity["spacerrt sources sha256"], 16) >= 0
    assert identity["python"] == platform.python_version() and identity["numpy"] == numpy.__version__
    assert identity["no-such-package-for-spacerrt"] is None
    assert code_identity(("no-such-package-for-spacerrt",)) == identity          # deterministic


def test_the_source_hash_covers_python_and_c_sources_only(tmp_path, monkeypatch):
    for name, text in {"planner/a.py": "x = 1\n", "planner/sub/k.c": "int k;\n", "modelgen/h.h": "#pragma once\n",
                       "planner/README.md": "notes\n"}.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    monkeypatch.setattr(dask_backend, "__file__", str(tmp_path / "planner" / "dask_backend.py"))
    digest = lambda: code_identity()["spacerrt sources sha256"]
    base = digest()
    (tmp_path / "planner" / "README.md").write_text("other notes\n")                  # not a source
    (tmp_path / "planner" / "__pycache__").mkdir()
    (tmp_path / "planner" / "__pycache__" / "a.py").write_text("cache\n")            # not a source either
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x.py").write_text("y = 2\n")                                # not spacerrt's
    assert digest() == base
    for name, text in (("planner/sub/k.c", "int k2;\n"), ("modelgen/h.h", "#pragma once\n\n"),
                       ("planner/a.py", "x = 2\n")):
        (tmp_path / name).write_text(text)
        assert digest() != base, name
        base = digest()
    (tmp_path / "planner" / "a.py").rename(tmp_path / "planner" / "b.py")            # same bytes, another file
    assert digest() != base


class FakeClient:
    """A stand-in for distributed.Client: what open() and _check() ask of one."""
    behaviour: dict = {}
    made: list = []

    def __init__(self, address, timeout):
        if self.behaviour.get("unreachable"):
            raise OSError("connection refused")
        self.address, self.timeout, self.closed, self.runs = address, timeout, False, []
        self.scheduler = type("Scheduler", (), {"address": address})()
        FakeClient.made.append(self)

    def wait_for_workers(self, n, timeout):
        if self.behaviour.get("no workers"):
            raise TimeoutError

    def get_versions(self, check):
        if self.behaviour.get("versions"):
            raise ValueError(self.behaviour["versions"])

    def run(self, fn, *args):
        self.runs.append((fn, args))
        if self.behaviour.get("no spacerrt"):
            raise ModuleNotFoundError("No module named 'planner'")
        identity = fn(*args)
        theirs = self.behaviour.get("their numerics" if fn is numerics_identity else "theirs", {})
        workers = {"tcp://w2:1": identity, "tcp://w1:1": {**identity, **theirs}}
        if self.behaviour.get("third worker"):
            workers["tcp://w3:1"] = identity
        return workers

    def close(self):
        self.closed = True


@pytest.fixture
def fake_client(monkeypatch):
    distributed = pytest.importorskip("distributed", reason="needs the 'dask' extra")
    monkeypatch.setattr(distributed, "Client", FakeClient)
    FakeClient.made = []
    return FakeClient


def test_open_checks_the_workers_with_this_machines_identity(fake_client):
    fake_client.behaviour = {}
    backend = DaskBackend.open("tcp://sched:8786", packages=("scipy",), timeout=3.0)
    [client] = fake_client.made
    assert backend.client is client and backend.cluster is None and backend.target.address == "tcp://sched:8786"
    assert (client.address, client.timeout) == ("tcp://sched:8786", 3.0)
    assert client.runs == [(code_identity, (("scipy",),)), (numerics_identity, ())]
    assert backend.numerics == numerics_identity()
    assert backend.label == "dask tcp://sched:8786"
    with backend:
        pass
    assert client.closed


@pytest.mark.parametrize("behaviour, message", [
    ({"no workers": True},
     "the scheduler has no workers after 2.5 s (start them with 'dask worker tcp://sched:8786 --nthreads 1')"),
    ({"versions": "msgpack 1 != 2"}, "the workers' Dask environment differs from this one: msgpack 1 != 2"),
    ({"no spacerrt": True}, "the workers cannot run spacerrt (ModuleNotFoundError: No module named 'planner'); "
                            "install it there (pip install \"spacerrt[dask]\") at the same version"),
    ({"theirs": {"numpy": "0.0", "python": None}},
     f"worker tcp://w1:1 differs from this machine: python None (here {platform.python_version()}); numpy 0.0 "
     f"(here {numpy.__version__}); every machine needs the same spacerrt and packages"),
    ({"their numerics": {"blas": "openblas 0.3.31 Prescott"}},
     f"the workers compute with different numerics (tcp://w1:1: blas openblas 0.3.31 Prescott; tcp://w2:1: blas "
     f"{numerics_identity()['blas']}); their runs would differ in the last digits (docs/reproducibility.md): use "
     f"workers on machines of one kind"),
    ({"their numerics": {"libm": "glibc 2.36 sse2"}, "third worker": True},        # the odd one named last
     f"the workers compute with different numerics (tcp://w2:1, tcp://w3:1: libm {numerics_identity()['libm']}; "
     f"tcp://w1:1: libm glibc 2.36 sse2); their runs would differ in the last digits (docs/reproducibility.md): "
     f"use workers on machines of one kind"),
], ids=["no workers", "other Dask", "no spacerrt", "other code", "other numerics", "one odd worker"])
def test_open_refuses_a_cluster_it_cannot_use_and_closes_the_connection(fake_client, behaviour, message):
    fake_client.behaviour = behaviour
    with pytest.raises(UserError) as info:
        DaskBackend.open(DaskTarget("tcp://sched:8786", None, "tcp://sched:8786"), timeout=2.5)
    assert str(info.value) == "--dask tcp://sched:8786: " + message
    assert [c.closed for c in fake_client.made] == [True]


def test_open_says_when_no_scheduler_answers(fake_client):
    fake_client.behaviour = {"unreachable": True}
    with pytest.raises(UserError) as info:
        DaskBackend.open("tcp://sched:8786")
    assert str(info.value).startswith(f"--dask tcp://sched:8786: no Dask scheduler answered within "
                                      f"{CONNECT_TIMEOUT_S:g} s (connection refused); start one with 'dask scheduler'")


def test_describe_summarises_the_schedulers_workers():
    pytest.importorskip("distributed", reason="needs the 'dask' extra")
    workers = {"a": {"host": "n2", "nthreads": 1}, "b": {"host": "n1", "nthreads": 2},
               "c": {"host": "n2", "nthreads": 1}}
    info = {"address": "tcp://s:8786", "workers": workers}
    client = type("Client", (), {"scheduler_info": lambda self: info})()
    backend = DaskBackend(parse_target("tcp://s:8786"), client)
    backend.numerics = {"blas": "checked"}
    d = backend.describe()
    assert {k: d[k] for k in ("kind", "target", "scheduler", "workers", "hosts", "threads", "numerics")} == {
        "kind": "dask", "target": "tcp://s:8786", "scheduler": "tcp://s:8786", "workers": 3, "hosts": ["n1", "n2"],
        "threads": 4, "numerics": {"blas": "checked"}}
    assert d["distributed"] == __import__("distributed").__version__


def test_close_stops_a_started_cluster_even_if_the_client_fails_to_close():
    closed = []

    class Client:
        def close(self):
            closed.append("client")
            raise OSError("already gone")

    class Cluster:
        def close(self):
            closed.append("cluster")

    with pytest.raises(OSError):
        DaskBackend(parse_target("local:1"), Client(), Cluster()).close()
    assert closed == ["client", "cluster"]


# --- run() on an in-process cluster (one worker thread in this process) ------------------------

ENV = "SPACERRT_TEST_DASK_INITIALIZED"


def _initialize(tag):
    os.environ[ENV] = os.environ.get(ENV, "") + tag + ";"


def _job(x):
    """The job's value and what the initializer left in this process."""
    if x < 0:
        raise ValueError(f"negative job {x}")
    return x * x, os.environ.get(ENV, "")


@pytest.fixture(scope="module")
def backend(tmp_path_factory):
    distributed = pytest.importorskip("distributed", reason="needs the 'dask' extra")
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                       local_directory=str(tmp_path_factory.mktemp("dask")))
    client = distributed.Client(cluster)
    with DaskBackend(parse_target("local:1"), client, cluster) as b:
        yield b


def test_run_hands_every_result_and_error_over_once(backend):
    results, errors = [], []
    backend.run(_job, [3, -2, 1, 4], on_result=lambda j, v: results.append((j, v[0])),
                on_error=lambda j, text: errors.append((j, text.strip().splitlines()[-1])))
    assert sorted(results) == [(1, 1), (3, 9), (4, 16)]
    assert errors == [(-2, "ValueError: negative job -2")]


def test_run_without_on_error_raises_job_failed_for_the_job(backend):
    with pytest.raises(JobFailed) as info:
        backend.run(_job, [-7], on_result=lambda j, v: None, label=lambda j: f"job{j}")
    assert info.value.job == -7 and "ValueError: negative job -7" in info.value.text


def test_an_exception_in_on_result_reaches_the_caller(backend):
    def on_result(job, value):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        backend.run(_job, [1, 2, 3], on_result=on_result, on_error=lambda *a: None)


def test_the_initializer_runs_once_per_call_before_its_jobs_and_again_for_another(backend, monkeypatch):
    """The worker (a thread of this process) runs a call's initializer before its first job, not before the
    others; another call with other arguments runs it again; one with the same initializer and arguments as
    the last does not (the docstring's token)."""
    monkeypatch.setenv(ENV, "")
    monkeypatch.setitem(dask_backend._ACTIVE, "token", None)      # whatever an earlier run left in this process
    a, b = "first", "second"
    seen = []
    for tag in (a, b, b):
        backend.run(_job, [1, 2, 3], on_result=lambda j, v: seen.append((tag, v[1])), initializer=_initialize,
                    initargs=(tag,))
    assert seen == [(a, "first;")] * 3 + [(b, "first;second;")] * 6
