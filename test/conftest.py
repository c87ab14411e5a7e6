# SPDX-License-Identifier: Apache-2.0
"""Test hygiene shared by every test, ROS tests especially.

* ``ROS_LOG_DIR`` in a temp dir, ``AMENT_PREFIX_PATH`` = the venv (for message definitions and
  package lookups), ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` distinct
  per test session (derived from the pid; per worker under pytest-xdist), set before anything
  imports rclpy.
* ``wait_for(predicate, timeout)`` and ``wait_for_matched(...)`` wait for DDS discovery with a
  timeout instead of sleeping.
* Tests needing the venv's test extras (``rosbags``, ``faultdiagnosistoolbox``, colcon, the
  ``spacecraft-fdi`` console script: setup.py ``TEST``) are marked ``@pytest.mark.venv(...)`` or
  call :func:`need_extra`. In the project venv (``./run test``) a missing extra fails the test;
  elsewhere (``colcon test`` on a ROS install, which has none of them) the test is skipped with
  the reason. A ``ModuleNotFoundError`` for one of :data:`VENV_ONLY_MODULES` is treated the same
  way, so an unmarked test does not fail there either. ``SPACECRAFT_FDI_REQUIRE_EXTRAS=1``/``0``
  forces either behaviour.
* The test processes run under the collector setting of the package's own processes
  (``spacecraft_fdi/gcpolicy.py``): the tests run library code in-process, and the CLIs and
  nodes they start apply it themselves. ``SPACECRAFT_FDI_GC=default`` runs the suite under
  the interpreter's setting instead (bench/RESULTS.md, "Test suite": the A/B).
* ``SPACECRAFT_FDI_TEST_CPU=FILE``: every test appends a line ``nodeid wall_s cpu_s end_s
  worker`` (setup, call and teardown; CPU of the test process and of the child processes it
  reaped, ROS nodes and campaign workers included; the epoch time it ended, the xdist worker)
  to FILE: where the suite's CPU goes and what runs last (bench/RESULTS.md, "Test suite").
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import pytest

_SESSION_TMP = Path(tempfile.mkdtemp(prefix="spacecraft_fdi_test_"))
os.environ["ROS_LOG_DIR"] = str(_SESSION_TMP / "ros_log")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# Domain ids 0..101 are safe for Fast DDS port arithmetic; avoid 0 (the default users run on).
# Under pytest-xdist (``./run test`` runs the suite on every core) each worker takes the run's
# base id plus its own index, so two workers of one run never share a domain.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID", "")
if _WORKER.startswith("gw") and _WORKER[2:].isdigit() and _RUN:
    _BASE = int(hashlib.sha256(_RUN.encode()).hexdigest(), 16)
    os.environ["ROS_DOMAIN_ID"] = str(1 + (_BASE + int(_WORKER[2:])) % 100)
else:
    os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# progress lines (stderr, every 5 s off a terminal) would come before the one-line errors the
# tests compare, on a loaded machine whenever a command runs over 5 s: off in the suite unless
# a test sets its own interval (test_progress.py, test_budget.py)
os.environ.setdefault("SPACECRAFT_FDI_PROGRESS_INTERVAL", "3600")
# the test processes run library code in-process under the collector setting of the package's
# own processes (spacecraft_fdi/gcpolicy.py; the CLIs and nodes the tests start apply it
# themselves): without it the collector was a fifth of a worker's CPU
from spacecraft_fdi import gcpolicy  # noqa: E402

gcpolicy.apply()

ROOT = Path(__file__).resolve().parent.parent


VENV_ONLY_MODULES = frozenset({"rosbags", "faultdiagnosistoolbox"})
"""Test-only imports a ROS install may lack (``venv_only`` in test/data/rosdep_keys.yaml, and
rosbags, a test_depend pip key that ``rosdep install --skip-keys`` may have left out)."""


def extras_required() -> bool:
    """Whether a missing venv test extra fails the test (True) or skips it (False).

    True in the project's own venv (``.venv``, what ``./run test`` uses); False elsewhere, e.g.
    ``colcon test`` with a ROS install's Python. ``SPACECRAFT_FDI_REQUIRE_EXTRAS`` overrides.
    """
    flag = os.environ.get("SPACECRAFT_FDI_REQUIRE_EXTRAS", "").strip()
    if flag in ("0", "1"):
        return flag == "1"
    return Path(sys.prefix).resolve() == (ROOT / ".venv").resolve()


def need_extra(what: str, why: str) -> None:
    """Fail (project venv) or skip (ROS install) a test that lacks the venv test extra ``what``."""
    message = (f"{what} is not installed ({why}); it comes with the venv's test extras: "
               f"pip install -e '.[test]'")
    if extras_required():
        pytest.fail(message, pytrace=False)
    pytest.skip(message)


def importable(module: str) -> bool:
    """Whether ``module`` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def pytest_runtest_setup(item) -> None:
    """``@pytest.mark.venv("module", ..., reason=...)``: the modules must be importable."""
    for mark in item.iter_markers("venv"):
        for module in mark.args:
            if not importable(module):
                need_extra(module, mark.kwargs.get("reason", "a venv-only test dependency"))


def _skip_missing_venv_module(exc: BaseException) -> None:
    name = (getattr(exc, "name", None) or "").split(".")[0]
    if isinstance(exc, ModuleNotFoundError) and name in VENV_ONLY_MODULES:
        need_extra(name, "imported by this test")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    try:
        return (yield)
    except ModuleNotFoundError as exc:
        _skip_missing_venv_module(exc)
        raise


@pytest.hookimpl(wrapper=True)
def pytest_fixture_setup(fixturedef, request):
    try:
        return (yield)
    except ModuleNotFoundError as exc:
        _skip_missing_venv_module(exc)
        raise


REAL_TIME_DIRS = ("test/hil/", "test/ros/")
"""Files whose tests mostly wait on processes running in real time (DDS nodes): under
pytest-xdist (``./run test``: ``--dist loadgroup``) each of their tests is a work unit of its
own, so the long ones spread over the workers instead of queueing behind each other on one;
every other file stays one unit (its module fixtures built once)."""


SHARED_UNITS: dict[str, tuple[str, ...]] = {
    # the thermal loop's MSO18, derived symbolically (~35 s of CPU, most of it one
    # sympy.solve): the second test finds its solves in the process memo (residuals/memo.py)
    "thermal-mso18": (
        "test/scenarios/test_scenarios_thermal.py::test_the_loop_mso_gets_a_residual",
        "test/residuals/test_residuals_loops.py::"
        "test_every_runnable_fdt_generator_of_the_thermal_example_has_ours"),
}
"""Tests of different files that derive the same costly thing: under ``--dist loadgroup``
each group is one work unit, so they run in one worker process and the second reuses the
first's per-process memos instead of repeating the work on another worker."""


def pytest_collection_modifyitems(session, config, items) -> None:
    """Work units for ``--dist loadgroup`` (:data:`REAL_TIME_DIRS`) and their order: the
    real-time units (slow ones first) alternate with the other files (those with the most
    slow tests first), so that at any time some workers wait on DDS nodes while the others
    compute, and the long units start first and the short ones fill the tail (longest
    first, the classic makespan heuristic). A file's tests stay together and in order."""
    # the controller has ``dist``; xdist's workers (which collect) have ``dist = "no"`` and
    # ``loadgroup`` set instead
    if not (getattr(config.option, "loadgroup", False)
            or getattr(config.option, "dist", "no") == "loadgroup"):
        return
    shared = {nodeid: name for name, ids in SHARED_UNITS.items() for nodeid in ids}
    files: dict[str, list] = {}
    for item in items:
        if item.nodeid in shared:
            item.add_marker(pytest.mark.xdist_group(shared[item.nodeid]))
        files.setdefault(item.nodeid.split("::")[0], []).append(item)

    def slow(tests: list) -> int:
        return sum(1 for t in tests if t.get_closest_marker("slow"))

    real_time: list[list] = []
    other: list[list] = []
    for path, tests in files.items():
        alone = path.startswith(REAL_TIME_DIRS)
        for t in tests:
            if not t.get_closest_marker("xdist_group"):
                t.add_marker(pytest.mark.xdist_group(t.nodeid if alone else path))
        if alone:
            real_time += [[t] for t in tests]
        else:
            other.append(tests)
    real_time.sort(key=lambda unit: -slow(unit))      # stable: collection order otherwise
    other.sort(key=lambda unit: -slow(unit))
    order: list[list] = []
    for k in range(max(len(real_time), len(other))):
        order += [u[k] for u in (real_time, other) if k < len(u)]
    items[:] = [item for unit in order for item in unit]


def _cpu_s() -> float:
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    out = os.environ.get("SPACECRAFT_FDI_TEST_CPU")
    if not out:
        return (yield)
    wall, cpu = time.monotonic(), _cpu_s()
    try:
        return (yield)
    finally:
        with open(out, "a", encoding="utf-8") as f:
            f.write(f"{item.nodeid}\t{time.monotonic() - wall:.3f}\t{_cpu_s() - cpu:.3f}\t"
                    f"{time.time():.1f}\t{_WORKER or '-'}\n")


def pytest_sessionfinish(session, exitstatus) -> None:
    """Remove this session's temp dir (ROS logs) unless the run failed (keep it to inspect)."""
    if exitstatus == 0:
        shutil.rmtree(_SESSION_TMP, ignore_errors=True)


def wait_for(predicate: Callable[[], bool], timeout: float = 30.0, *, interval: float = 0.02,
             what: str = "condition") -> None:
    """Poll ``predicate`` until true; fail the test with ``what`` after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval)
    pytest.fail(f"timed out after {timeout:.1f} s waiting for {what}")


def wait_for_matched(entity, count: int = 1, timeout: float = 30.0, *, spin=None) -> None:
    """Wait until a publisher has ``count`` matched subscriptions (or a subscription publishers).

    ``spin`` (optional) is called on each poll, e.g.
    ``lambda: rclpy.spin_once(node, timeout_sec=0)``.
    """
    getter = getattr(entity, "get_subscription_count", None) or entity.get_publisher_count

    def matched() -> bool:
        if spin is not None:
            spin()
        return getter() >= count

    topic = getattr(entity, "topic_name", entity)
    wait_for(matched, timeout, what=f"{count} DDS match(es) on {topic}")


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for child processes (nodes) of this test session."""
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture(scope="session")
def nominal_epoch_40s():
    """40 s of the probe simulator's nominal run (seed 7, no truth), stamps shifted to
    epoch-like times (+1.7e9 s): ``{stream: (stamps_ns, values)}``. Simulated once for the
    bag tests (test_bag_crafted, test_fdi_replay_broken_bags), which only read it: copy the
    arrays before editing them."""
    from spacecraft_fdi.sim import load_sim_config
    from spacecraft_fdi.sim.scenario import scenario_from_dict
    from spacecraft_fdi.sim.simulator import simulate

    t0 = 1_700_000_000 * 10**9
    res = simulate(load_sim_config(), scenario_from_dict({"duration": 40.0, "seed": 7}),
                   truth=False)
    out = {}
    for s, d in res.streams.items():
        stamps, values = d.stamps_ns + t0, d.values
        stamps.setflags(write=False)
        values.setflags(write=False)
        out[s] = (stamps, values)
    return out


@pytest.fixture(scope="session")
def simulated_case():
    """``simulated_case(scenario, seed=None, duration=None)``: ``simulate_streams`` of a
    packaged probe scenario (``(streams, onset_s)``), simulated once per session and
    arguments and shared read-only (the arrays refuse writes: copy before editing). The
    paper-case, dropped-sample and nominal-seed tests ask for the same runs."""
    from spacecraft_fdi.fdi.calibration import simulate_streams

    done: dict[tuple, tuple] = {}

    def get(scenario: str, seed: int | None = None, duration: float | None = None):
        key = (scenario, seed, duration)
        if key not in done:
            streams, onset = simulate_streams(scenario, seed=seed, duration=duration)
            for stamps, values in streams.values():
                stamps.setflags(write=False)
                values.setflags(write=False)
            done[key] = (streams, onset)
        return done[key]

    return get


@pytest.fixture(scope="session")
def packaged_model():
    """The packaged deep_space_probe model."""
    from spacecraft_fdi.model import load_model

    return load_model()


# ---- shared batch evaluations (test speed, issue 24 item 6) ----------------------------------

@pytest.fixture(scope="session")
def batch_summary(simulated_case):
    """``batch_summary(arrs, scenario, seed=None, duration=None)``: the ``replay --json``
    summary (``summarize`` from 0 s to the last output, with the scenario's fault onset) of
    ``run_batch`` with the ARR set ``arrs`` (``resolve_arrs``: ``"paper"`` or a selection
    file) on ``simulated_case(scenario, seed, duration)``. Evaluated once per session and
    arguments (the paper-case and dropped-sample tests ask for the same runs); each call
    returns a fresh copy."""
    import copy

    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.batch import run_batch
    from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs
    from spacecraft_fdi.fdi.replay import summarize

    pipes: dict[str, object] = {}
    done: dict[tuple, dict] = {}

    def get(arrs, scenario: str, seed: int | None = None, duration: float | None = None):
        key = (str(arrs), scenario, seed, duration)
        if key not in done:
            if str(arrs) not in pipes:
                pipes[str(arrs)] = build_pipeline(FdiConfig.default(arrs=resolve_arrs(arrs)))
            pipe = pipes[str(arrs)]
            streams, onset = simulated_case(scenario, seed=seed, duration=duration)
            outs = run_batch(pipe, streams)
            done[key] = summarize(outs, residual_ids=pipe.residual_ids, start_s=0.0,
                                  end_s=outs[-1].stamp_s, fault_onset_s=onset)
        return copy.deepcopy(done[key])

    return get
