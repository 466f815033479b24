"""The task schedule behind a cold ``reproduce`` (issue 20, item 13; docs/numerics.md "Cold
start"): :func:`suspensionlab.infra.parallel.run_tasks` runs each task after what it waits
for, at most ``slots`` at a time, the costliest ready task first; the report's graph compiles
each kernel group once, each after the groups whose kernels it reuses."""

from __future__ import annotations

import operator
import os
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab.apps import report as R
from suspensionlab.infra.parallel import Task, process_pool, run_tasks
from suspensionlab.studies import onhardware as H
from suspensionlab.studies.paper import experiments as E
from suspensionlab.studies.paper.experiments import (
    WARM_AFTER,
    WARM_COST,
    WARM_GROUPS,
    Plan,
    case_tasks,
    sweep_tasks,
    warm_group,
    warm_key,
    with_warm_up,
)


def _sum(*xs):
    return sum(xs)


@st.composite
def graphs(draw):
    """A random acyclic task graph: task i waits for some of 0..i-1 (as ``after`` or as
    ``inputs``), with a random cost; listed in a shuffled order."""
    n = draw(st.integers(1, 10))
    tasks = []
    for i in range(n):
        deps = draw(st.lists(st.integers(0, max(0, i - 1)), unique=True, max_size=i)) if i else []
        split = draw(st.integers(0, len(deps)))
        tasks.append(Task(i, _sum, (i,), after=tuple(deps[:split]), inputs=tuple(deps[split:]),
                          cost=draw(st.sampled_from([0.0, 1.0, 2.5, 7.0]))))
    return draw(st.permutations(tasks))


def _reference(tasks):
    """The value of each task computed by recursion: its own argument plus its inputs'."""
    by = {t.key: t for t in tasks}
    memo = {}

    def value(k):
        if k not in memo:
            t = by[k]
            memo[k] = _sum(*t.args, *(value(i) for i in t.inputs))
        return memo[k]

    return {k: value(k) for k in by}


@settings(max_examples=150, deadline=None)
@given(graphs())
def test_in_process_each_task_after_its_prerequisites_and_the_costliest_first(tasks):
    """Serially: every result is the reference value, each task finishes after everything it
    waits for, and at every step the task started is the costliest of those ready (ties in
    the given order): Graham's list schedule, recomputed here independently."""
    seen = []
    got = run_tasks(tasks, done=lambda k, v: seen.append(k))
    assert got == _reference(tasks)
    pos = {k: i for i, k in enumerate(seen)}
    for t in tasks:
        assert all(pos[d] < pos[t.key] for d in (*t.after, *t.inputs))
    order = {t.key: i for i, t in enumerate(tasks)}
    finished: set = set()
    for k in seen:
        ready = [t for t in tasks if t.key not in finished
                 and all(d in finished for d in (*t.after, *t.inputs))]
        best = min(ready, key=lambda t: (-t.cost, order[t.key]))
        assert k == best.key
        finished.add(k)


def _stamp(key, pause):
    """A task that records when it ran, in which process."""
    t0 = time.time()
    time.sleep(pause)
    return (key, os.getpid(), t0, time.time())


def _peak(spans):
    """The most intervals open at once."""
    events = sorted([(s, 1) for s, _ in spans] + [(e, -1) for _, e in spans])
    level = peak = 0
    for _, d in events:
        level += d
        peak = max(peak, level)
    return peak


@pytest.mark.parametrize("slots", [1, 2])
def test_in_a_pool_no_task_starts_before_what_it_waits_for_and_slots_bound_the_work(slots):
    """Three processes, ``slots`` tasks handed out at once: never more than ``slots`` run at
    once (the pool alone would run three), a task starts only after the tasks it waits for
    have ended, and the long task, listed after cheap ones, is handed out first (a pool's
    own queue would run them in the given order)."""
    tasks = [Task("a", _stamp, ("a", 0.05), cost=1.0),
             *[Task(f"s{i}", _stamp, (f"s{i}", 0.1), after=("a",), cost=0.5) for i in range(6)],
             Task("long", _stamp, ("long", 0.4), after=("a",), cost=9.0),
             Task("z", _stamp, ("z", 0.0), after=("long", "s0", "s5"), cost=0.0)]
    with process_pool(3) as ex:
        got = run_tasks(tasks, ex, slots)
    span = {k: (v[2], v[3]) for k, v in got.items()}
    for t in tasks:
        for d in t.after:
            assert span[d][1] <= span[t.key][0], (d, t.key)
    assert _peak(list(span.values())) <= slots
    after_a = sorted((k for k in span if k not in ("a", "z")), key=lambda k: span[k][0])
    assert after_a[0] == "long" if slots == 1 else "long" in after_a[:2]
    if slots == 2:
        assert _peak(list(span.values())) == 2 and len({v[1] for v in got.values()}) >= 2


def test_inputs_are_passed_in_order_after_the_own_arguments():
    tasks = [Task("x", operator.add, (1, 2)), Task("y", operator.mul, (2, 5)),
             Task("z", operator.sub, (), inputs=("y", "x"))]
    with process_pool(2) as ex:
        assert run_tasks(tasks, ex, 2)["z"] == 10 - 3
    assert run_tasks(tasks)["z"] == 7


def test_a_bad_cost_or_slot_count_is_refused():
    with pytest.raises(ValueError, match="cost must be a finite number"):
        Task("a", abs, (1,), cost=float("nan"))
    with pytest.raises(ValueError, match="cost must be a finite number"):
        Task("a", abs, (1,), cost=True)
    with pytest.raises(ValueError, match="slots must be a whole number >= 1"):
        run_tasks([Task("a", abs, (1,))], slots=0)


@pytest.mark.parametrize("tasks, match", [
    ([Task("a", abs, (1,)), Task("a", abs, (2,))], "key 'a' is given twice"),
    ([Task("a", abs, (1,), after=("b",))], "waits for 'b', which is not a task"),
    ([Task("a", abs, (1,), inputs=("b",)), Task("b", abs, (1,), after=("a",))], "cycle"),
])
def test_a_bad_graph_is_refused_before_anything_runs(tasks, match):
    ran = []
    tasks = [Task(t.key, lambda *a: ran.append(a), t.args, t.after, t.inputs) for t in tasks]
    with pytest.raises(ValueError, match=match):
        run_tasks(tasks)
    assert ran == []


def _boom():
    raise ZeroDivisionError("in the worker")


def _touch(path):
    with open(path, "w") as f:
        f.write("ran")


def test_a_failing_task_raises_its_error_and_nothing_after_it_runs(tmp_path):
    tasks = [Task("bad", _boom, cost=5.0),
             Task("next", _touch, (str(tmp_path / "next"),), after=("bad",))]
    with process_pool(2) as ex, pytest.raises(ZeroDivisionError, match="in the worker"):
        run_tasks(tasks, ex, 2)
    assert not (tmp_path / "next").exists()


# --- the report's graph -------------------------------------------------------------------

def _report_tasks(tmp_path, quick=False):
    """The report's own graph, every compile included (whatever the cache holds)."""
    plan = Plan.quick() if quick else Plan.full()
    prm = E.Params()
    _, runs = R._hardware_jobs(quick)
    return R.report_tasks(plan, prm, prm.replace(tire_contact="linear"), "linear tire: ",
                          H.tasks(runs), tmp_path, skip_cached=False)


def test_the_report_compiles_each_group_once_each_after_the_groups_it_reuses(tmp_path):
    """Every group the report's runs need is compiled by exactly one task; every ECU group
    waits for the ECU loop's (``ecu_lqr``), the NAC's ECU group also for the closed loop's
    (its law), and every run waits for its own group."""
    tasks = _report_tasks(tmp_path)
    warm = [t for t in tasks if t.key[0] == "warm"]
    groups = [t.key[1] for t in warm]
    assert len(groups) == len(set(groups))
    assert set(groups) == {"closed_loop", "passive", *(f"ecu_{s}" for s in E.ECU_SYSTEMS
                                                       if s in {e.system for e in
                                                                H.default_entries()})}
    by = {t.key: t for t in tasks}
    for g in groups:
        if g.startswith("ecu_") and g != "ecu_lqr":
            assert warm_key("ecu_lqr") in by[warm_key(g)].after, g
    assert warm_key("closed_loop") in by[warm_key("ecu_nac")].after
    for t in tasks:
        if t.key[0] in ("case", "sweep"):
            assert t.after == (warm_key(warm_group(t.key[-2])),), t.key
        if t.key[0] == "hardware":
            assert len(t.after) == 1 and t.after[0][0] == "warm"
    # the two longest compiles (they share only the plant's kernels) start first, one each
    ready = [t for t in warm if not t.after]
    first = sorted(ready, key=lambda t: -t.cost)[:2]
    assert {t.key[1] for t in first} == {"ecu_lqr", "closed_loop"}


def test_the_warm_up_tables_cover_every_group():
    assert set(WARM_COST) == set(WARM_GROUPS)
    for g, deps in WARM_AFTER.items():
        assert g in WARM_GROUPS and set(deps) <= set(WARM_GROUPS)
    # every group that runs the ECU loop loads it from ecu_lqr's compile (hw_loop)
    for g in WARM_GROUPS:
        if (g.startswith("ecu_") and g != "ecu_lqr") or g == "hardware":
            assert "ecu_lqr" in WARM_AFTER[g], g
    assert warm_group("passive", ecu=True) == "passive"
    assert warm_group("annc") == "closed_loop" and warm_group("skyhook") is None
    assert warm_group("my_law", ecu=True) == "ecu_lqr"  # reuses the loop, compiles its own
    with pytest.raises(ValueError, match="unknown group 'nope'"):
        with_warm_up([], ["nope"])
    assert set(E.WARM_MARKS) == set(WARM_GROUPS)


def test_a_group_already_in_the_cache_is_not_compiled_again(monkeypatch):
    """A group whose kernels are on disk gets no compile task and its runs do not wait for
    it; without a usable cache folder no group is warmed (no worker would see the others'
    compile); the other groups stay."""
    plan = Plan(2e-3, (10.0,), 1.0)
    tasks = case_tasks(plan, E.Params())
    monkeypatch.setattr(E, "CACHE_DIR", "/a/usable/cache")
    monkeypatch.setattr(E, "on_disk", lambda *names: "engine.dopri5_passive" in names)
    got = with_warm_up(tasks)
    assert [t.key for t in got if t.key[0] == "warm"] == [warm_key("closed_loop")]
    for t in got:
        if t.key[0] == "case":
            assert t.after == ((warm_key("closed_loop"),) if t.key[2] != "passive" else ())
    monkeypatch.setattr(E, "CACHE_DIR", None)
    got = with_warm_up(tasks)
    assert all(t.key[0] != "warm" and t.after == () for t in got)
    assert len(with_warm_up(tasks, skip_cached=False)) == len(tasks) + 2


def test_on_disk_reads_this_checkouts_cache_index_names(tmp_path, monkeypatch):
    """A kernel is on disk when its index file is, in the subfolder Numba uses for this
    checkout's source folder: a specialised name matches with its digest only (``..._lqr``
    is not ``..._lqr_preview``), and the same files written by another checkout of the same
    sources (another folder, so another subfolder) do not count, nor does another Python's
    index in our folder (a tox run of two Pythons sharing one cache)."""
    import sys

    from numba.core.caching import _CacheLocator

    from suspensionlab.numerics import jit
    from suspensionlab.sim import sampled

    py = f".py{sys.version_info[0]}{sys.version_info[1]}{sys.abiflags}.nbi"
    names = (f"sampled.ctrl_step_c_lqr_preview_d0e87b6d5882-120{py}",
             f"sampled.hw_loop_e664d075369c-204{py}", f"nac.law-184{py}",
             f"engine.dopri5_passive-80.py{sys.version_info[0]}{sys.version_info[1] + 1}.nbi")
    other = tmp_path / "sim_0123456789abcdef0123456789abcdef01234567"  # another checkout's
    other.mkdir()
    for n in names:
        (other / n).write_text("")
    monkeypatch.setattr(jit, "CACHE_DIR", str(tmp_path))
    assert not jit.on_disk("sampled.hw_loop")
    ours = tmp_path / _CacheLocator.get_suitable_cache_subpath(sampled.__file__)
    assert ours.name in jit._own_subfolders()
    ours.mkdir()
    for n in names:
        (ours / n).write_text("")
    assert jit.on_disk("sampled.hw_loop", "nac.law", "sampled.ctrl_step_c_lqr_preview")
    assert not jit.on_disk("sampled.ctrl_step_c_lqr")
    assert not jit.on_disk("sampled.hw_loop", "engine.dopri5_passive")  # another Python's
    monkeypatch.setattr(jit, "CACHE_DIR", None)
    assert not jit.on_disk("nac.law")


def test_run_all_and_run_cases_give_the_runs_simulate_gives():
    """The paper's runs through the schedule: the same Results as ``simulate`` in this
    process, bit for bit, with and without the warm-up; a frequency listed twice is refused."""
    import numpy as np

    from suspensionlab import simulate

    plan = Plan(2e-3, (10.0, 40.0), 1.0)
    runs, sweep = E.run_all(plan)
    assert sorted(runs) == sorted((s, c) for s in E.SYSTEMS for c in E.CASES)
    assert [(r["system"], r["omega"]) for r in sweep] == [
        (s, w) for s in E.SYSTEMS for w in plan.omegas]
    ref = simulate("passive", case=3, dt_out=plan.dt_out)
    assert np.array_equal(runs["passive", 3].xs, ref.xs)
    again = E.run_cases(plan, E.Params())
    assert np.array_equal(again["nac", 2].xs, runs["nac", 2].xs)
    assert E.run_all(plan, warm=())[0]["annc", 1].xs.tobytes() == runs["annc", 1].xs.tobytes()
    with pytest.raises(ValueError, match="10 rad/s is listed twice"):
        E.run_all(Plan(2e-3, (10.0, 10.0), 1.0))


def test_figure_tasks_draw_from_the_runs_they_name(tmp_path):
    """Each figure waits for exactly the runs it draws: the Case's three systems, the NAC's
    Case 1 run for the tracking figures, the whole sweep for Figure 12."""
    plan = Plan.quick()
    figs = {t.key[1]: t for t in R._figure_tasks(plan, tmp_path)}
    assert set(figs) == set(R.FIGURES)
    assert figs[5].inputs == (("case", "", "nac", 1),)
    assert figs[16].inputs == tuple(("case", "", s, 4) for s in E.SYSTEMS)
    assert len(figs[12].inputs) == len(E.SYSTEMS) * len(plan.omegas)
    keys = {t.key for t in case_tasks(plan, E.Params())} | {
        t.key for t in sweep_tasks(plan, E.Params())}
    for t in figs.values():
        assert set(t.inputs) <= keys


def test_the_league_loads_each_run_from_its_group():
    """A league run in a local pool waits for the compile of its group: the ECU loop's for a
    controller in the ECU loop, the closed loop's for the NAC, none for the full car."""
    from suspensionlab.studies.compare.run import _warm_after, plan

    jobs = plan(["passive", "nac", "lqr"], ["case1"], 1, ["rated"], None, "quarter",
                "hand", "ecu-1kHz")
    assert {j.controller: _warm_after(j) for j in jobs} == {
        "passive": (warm_key("passive"),), "nac": (warm_key("ecu_nac"),),
        "lqr": (warm_key("ecu_lqr"),)}
    cont = plan(["nac", "skyhook"], ["case1"], 1, ["ideal"], None, "quarter", "hand", None)
    assert [_warm_after(j) for j in cont] == [(warm_key("closed_loop"),), ()]
    full = plan(["nac"], ["pothole:0.05x2@15:wheels=left"], 1, ["ideal"], None, "full",
                "hand", None)
    assert [_warm_after(j) for j in full] == [()]


def test_run_in_pool_starts_no_more_processes_than_tasks(monkeypatch):
    """Its own pool: the tasks run in worker processes, at most one per task, and the pool
    is shut down; a pool given is used as it is, none started, and ``workers`` is checked."""
    import suspensionlab.infra.parallel as P

    tasks = [Task(i, _stamp, (i, 0.05)) for i in range(2)]
    got = P.run_in_pool(tasks, 8)
    assert sorted(got) == [0, 1] and os.getpid() not in {v[1] for v in got.values()}
    asked = []
    real = P.process_pool

    def counted(n, *a, **k):
        asked.append(n)
        return real(n, *a, **k)

    monkeypatch.setattr(P, "process_pool", counted)
    assert P.run_in_pool(tasks, 8).keys() == {0, 1} and asked == [2]
    assert P.run_in_pool([Task("x", operator.add, (1, 2))], 3)["x"] == 3 and asked == [2, 1]
    with ThreadPoolExecutor(2) as ex:
        assert P.run_in_pool([Task("x", operator.add, (1, 2))], 2, ex) == {"x": 3}
        with pytest.raises(ValueError, match="workers must be a whole number"):
            P.run_in_pool([Task("x", operator.add, (1, 2))], True, ex)
    assert asked == [2, 1]  # the given pool, none started


class _Held(Executor):
    """An executor that fails the first task it is given at once and never starts the
    others (they stay pending, as in a busy pool's queue)."""

    def __init__(self):
        self.futures = []

    def submit(self, fn, *args, **kwargs):
        fut = Future()
        if not self.futures:
            fut.set_exception(RuntimeError("first task failed"))
        self.futures.append(fut)
        return fut


def test_a_failing_task_cancels_the_tasks_not_started():
    """The error is the task's own, and what was handed to the pool but not started is
    cancelled, so that a caller's pool does not run on with work nobody will collect."""
    ex = _Held()
    tasks = [Task("a", operator.add, (1, 1), cost=3.0), Task("b", operator.add, (1, 2)),
             Task("c", operator.add, (1, 3)), Task("d", operator.add, (1, 4), after=("a",))]
    with pytest.raises(RuntimeError, match="first task failed"):
        run_tasks(tasks, ex, 3)
    assert len(ex.futures) == 3  # d waited for a, and never went in
    assert [f.cancelled() for f in ex.futures] == [False, True, True]


def test_run_in_pool_sizes_its_pool_by_the_work_it_is_told(monkeypatch):
    """A league's compile tasks start no worker of their own: the pool is as large as the
    runs (``size``), never as the runs plus their warm-ups (issue 20, item 16)."""
    import suspensionlab.infra.parallel as P

    asked = []

    def pool(n, *a, **k):
        asked.append(n)
        return ThreadPoolExecutor(n)

    monkeypatch.setattr(P, "process_pool", pool)
    warm = Task("warm", operator.add, (0, 0))
    runs = [Task(i, operator.add, (i, 1), after=("warm",)) for i in range(2)]
    assert P.run_in_pool([warm, *runs], 8, size=2) == {"warm": 0, 0: 1, 1: 2}
    assert P.run_in_pool([warm, *runs], 8) == {"warm": 0, 0: 1, 1: 2}
    assert asked == [2, 3]

