"""How --jobs workers start: forked from a server that has imported pyrender for the batch's backend,
or spawned when this process's server was started for another one."""

from __future__ import annotations

import argparse
import os
import signal

import pytest

from support.workerprobe import environment_value, what_the_worker_had_loaded, whose_child


def probe_jobs(backend: str, count: int) -> list[argparse.Namespace]:
    return [argparse.Namespace(motion=f"m{i}", backend=backend, work=what_the_worker_had_loaded) for i in range(count)]


def run(pool, jobs) -> list[list[str]]:
    results = dict(pool.run(jobs))
    assert all(r is not None for r in results.values()), results
    return [results[i].text.split() for i in range(len(jobs))]


@pytest.mark.slow
def test_workers_are_forked_with_pyrender_loaded_for_their_backend_or_spawned_for_another():
    from preview.batch import workers

    first = workers._FORKSERVER.backend or "osmesa"      # this process's server, or the one about to start
    other = "egl" if first == "osmesa" else "osmesa"
    with workers.Pool(2, first) as pool:
        forked = run(pool, probe_jobs(first, 4))
    # Before its first job a worker had OpenGL loaded for the batch's backend: the server imported it.
    assert {(before, after) for before, after, _, _ in forked} == {(first, first)}, forked
    # Its parent is the server, not this process; both workers have the same one.
    parents = {int(parent) for _, _, _, parent in forked}
    assert len(parents) == 1 and parents != {os.getpid()}, forked
    assert len({pid for _, _, pid, _ in forked}) == 2, forked
    # The server cannot switch platforms: a pool for another backend spawns fresh workers instead.
    with workers.Pool(1, other) as pool:
        spawned = run(pool, probe_jobs(other, 1))
    assert spawned[0][:2] == ["None", other] and int(spawned[0][3]) == os.getpid(), spawned


def test_the_server_outlives_the_signals_a_group_gets():
    """Ctrl-C or a cancelled CI job signals the whole group, the forkserver too. It must go on until
    the batch's own process is done: the batch learns of its workers' ends through it."""
    from preview.batch import workers

    backend = workers._FORKSERVER.backend or "osmesa"
    with workers.Pool(1, backend) as pool:
        server = int(run(pool, probe_jobs(backend, 1))[0][3])
    os.kill(server, signal.SIGTERM)
    os.kill(server, signal.SIGINT)
    # Had either signal ended it, it would have died before serving the next worker.
    with workers.Pool(1, backend) as pool:
        assert int(run(pool, probe_jobs(backend, 1))[0][3]) == server


def test_a_worker_has_the_environment_of_its_start_not_of_the_servers(monkeypatch):
    """As a spawned worker would: a variable set (or removed) after the server started is seen so."""
    from preview.batch import workers

    backend = workers._FORKSERVER.backend or "osmesa"
    with workers.Pool(1, backend) as pool:       # the server is started by now
        run(pool, probe_jobs(backend, 1))
    monkeypatch.setenv("MOT_PREVIEW_WORKER_PROBE", "set after the server started")
    monkeypatch.delenv("HOME", raising=False)
    jobs = [argparse.Namespace(motion=name, variable=name, work=environment_value)
            for name in ("MOT_PREVIEW_WORKER_PROBE", "HOME")]
    with workers.Pool(1, backend) as pool:
        assert [r[0] for r in run(pool, jobs)] == ["set", "-"]


def test_a_forkserver_that_cannot_start_workers_is_a_warning_and_they_are_spawned(monkeypatch, caplog):
    from multiprocessing import forkserver

    from preview.batch import workers

    backend = workers._FORKSERVER.backend or "osmesa"

    def refused(*args, **kwargs):
        raise OSError("No usable temporary directory found")

    monkeypatch.setattr(forkserver, "connect_to_new_process", refused)
    with workers.Pool(1, backend) as pool:
        (result,) = run(pool, [argparse.Namespace(motion="m", work=whose_child)])
        assert pool.context.get_start_method() == "spawn"
    assert int(result[1]) == os.getpid(), result
    assert [r.getMessage() for r in caplog.records] == [
        "cannot start a worker from the forkserver (OSError: No usable temporary directory found); "
        "starting each worker as a new Python instead"]


@pytest.mark.slow
def test_an_egl_batch_and_check_update_with_jobs_in_a_fresh_process(tmp_path):
    """As a user runs them: the workers load egl and say so (the backend is recorded where it is
    loaded, whichever PyOpenGL serves it). Before, PyOpenGL 4's one Linux class for egl and glx
    read as "linux" and every motion failed."""
    from conftest import ROOT, run_cli

    motions = [ROOT / "assets/motions/wolf_trot.mot", ROOT / "assets/motions/wolf_idle.mot"]
    skeleton = ROOT / "assets/skeletons/wolf.json"
    common = ["--skeleton", skeleton, "--backend", "egl", "--jobs", "2", "--size", "48x48"]
    render = run_cli(*motions, *common, "-o", tmp_path / "out/")
    assert render.returncode == 0, render.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["wolf_idle.gif", "wolf_trot.gif"]
    check = run_cli("check", *motions, *common, "--golden", tmp_path / "golden", "--update", "--frames", "0,10")
    assert check.returncode == 0, check.stderr
    assert "2 motions: 2 ok, 0 failed, 0 errors" in check.stderr, check.stderr
    assert sorted(p.name for p in (tmp_path / "golden").iterdir()) == ["wolf_idle", "wolf_trot"]


def test_workers_and_their_server_start_with_the_stop_signals_blocked_and_unblock_them_once_handled(monkeypatch):
    """A group signal while the forkserver or a worker is still importing is held by the kernel until
    that process has its handler (or ignores it): never a KeyboardInterrupt traceback from its start-up."""
    import contextlib

    from preview import interrupt
    from preview.batch import workers
    from support.workerprobe import blocked_signals

    seen, real = [], workers._server_environment

    @contextlib.contextmanager
    def environment(context):          # entered around each worker's start
        seen.append(set(signal.pthread_sigmask(signal.SIG_BLOCK, [])))
        with real(context):
            yield

    monkeypatch.setattr(workers, "_server_environment", environment)
    backend = workers._FORKSERVER.backend or "osmesa"
    with workers.Pool(1, backend) as pool:
        jobs = [argparse.Namespace(motion="m", backend=backend, work=blocked_signals)]
        during_job = set(map(int, run(pool, jobs)[0]))
    assert seen and set(interrupt.SIGNALS) <= seen[0]                  # inherited by what starts
    assert not set(interrupt.SIGNALS) & set(signal.pthread_sigmask(signal.SIG_BLOCK, []))   # and given back
    assert not {int(s) for s in interrupt.SIGNALS} & during_job         # the worker has its handler now


@pytest.mark.slow
def test_the_first_pool_of_a_process_starts_its_server_with_the_stop_signals_blocked():
    """multiprocessing starts its resource tracker with the first process, and then unblocks SIGINT and
    SIGTERM in the parent: the forkserver started next had them unblocked, and a Ctrl-C to the group
    while it imported was a KeyboardInterrupt traceback on the command's stderr. Each process
    multiprocessing starts (the tracker, the server) is seen with all three still blocked."""
    import json
    import subprocess
    import sys

    from conftest import ROOT

    script = (
        "import json, signal\n"
        "from multiprocessing import util\n"
        "from preview import interrupt\n"
        "from preview.batch import workers\n"
        "from support.workerprobe import whose_child\n"
        "import argparse\n"
        "seen, real = [], util.spawnv_passfds\n"
        "def spawn(path, args, passfds):\n"
        "    seen.append(sorted(int(s) for s in interrupt.SIGNALS\n"
        "                       if s not in signal.pthread_sigmask(signal.SIG_BLOCK, [])))\n"
        "    return real(path, args, passfds)\n"
        "util.spawnv_passfds = spawn\n"
        "with workers.Pool(1, 'osmesa') as pool:\n"
        "    results = dict(pool.run([argparse.Namespace(motion='m', work=whose_child)]))\n"
        "assert results[0] is not None, results\n"
        "print(json.dumps(seen))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests")]))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout)           # the signals left unblocked at each start
    assert len(seen) >= 2 and seen == [[]] * len(seen), seen


def test_a_signal_as_a_worker_closes_its_pipe_at_the_end_is_only_noted():
    """A worker whose jobs are over (told to go, or its pipe closed) may still get a SIGTERM as it
    closes its end (the parent stopping, multiprocessing's own clean-up at exit): no traceback then,
    and its exit status is its ending's, not an error's."""
    import argparse

    from preview.batch import workers
    from support.workerprobe import signal_when_closing

    backend = workers._FORKSERVER.backend or "osmesa"
    with workers.Pool(1, backend) as pool:
        assert run(pool, [argparse.Namespace(motion="m", work=signal_when_closing)])
        processes = [process for process, _ in pool.workers.values()]
    assert [p.exitcode for p in processes] == [0]


@pytest.mark.slow
def test_a_signal_held_while_a_worker_starts_stops_that_worker_too(monkeypatch):
    """A signal that comes while a worker starts is held until it has started (so that it starts
    whole) and raised right after: the pool knows of that worker by then, and stops it (a worker
    still starting ignores the first SIGTERM: it stops at the second, RESEND_S later)."""
    import argparse
    import contextlib
    import multiprocessing

    from preview import interrupt
    from preview.batch import workers
    from support.workerprobe import whose_child

    real = workers._server_environment

    @contextlib.contextmanager
    def environment(context):          # entered inside the block, around the worker's start
        os.kill(os.getpid(), signal.SIGTERM)
        with real(context):
            yield

    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()    # running already, as in any but the first pool of a process
    monkeypatch.setattr(workers, "_server_environment", environment)
    old = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    backend = workers._FORKSERVER.backend or "osmesa"
    try:
        interrupt.arm()
        interrupt.deliver()
        with pytest.raises(KeyboardInterrupt):
            with workers.Pool(1, backend) as pool:
                run(pool, [argparse.Namespace(motion="m", work=whose_child)])
        left = [p.name for p in multiprocessing.active_children() if p.name == "mot-preview-worker"]
    finally:
        interrupt.finish()
        for s, handler in old.items():
            signal.signal(s, handler)
        for process in multiprocessing.active_children():
            if process.name == "mot-preview-worker":
                process.kill()
                process.join()
    assert left == []
