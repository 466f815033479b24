"""A controller defined outside the package (examples/pressure_skyhook.py), registered after
import, in every runner; its own gains; the compile cache keyed by what it compiled; plugins.

The example's law is u = -k_pl (PL - F_ref / Ap), F_ref = -c_body vs: the tests check that
law on the runs' own signals, so a gain read from the wrong slot, a stale compile or a lost
registration fails them.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from suspensionlab import Params, compare, controllers, simulate, simulate_batch
from suspensionlab.controllers import GainSet, gain
from suspensionlab.model.params import ParameterError, make_params
from suspensionlab.scoring.scores import scores

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))
psky = importlib.import_module("pressure_skyhook")
NAME = "pressure_skyhook"
AP = Params().Ap


def _check_law(res, k_pl: float, c_body: float) -> None:
    """The run obeys the example's law at every output sample (to rounding)."""
    vs, pl, u = np.asarray(res["vs"]), np.asarray(res["PL"]), np.asarray(res["u"])
    f_ref = -c_body * vs
    np.testing.assert_allclose(np.asarray(res["F_ref"]), f_ref, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(u, -k_pl * (pl - f_ref / AP), rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def env_with_examples():
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(EXAMPLES), str(Path(psky.__file__).parent), os.environ.get("PYTHONPATH", "")])}


# --- the gain set ---------------------------------------------------------------------------

def test_gains_are_parameters_with_names_units_and_ranges():
    G = psky.PressureSkyhookGains
    assert G.names() == ("k_pl", "c_body") and G.unit("k_pl") == "mA/Pa"
    assert G.bounds("c_body") == (0.0, 1e5)
    from suspensionlab.model.gains import GAINS

    assert (G.index("k_pl"), G.index("c_body")) == (GAINS, GAINS + 1)
    p = make_params({"k_pl": 2e-5})  # a bare name: one registered controller has it
    assert dict(p.gains) == {f"{NAME}.k_pl": 2e-5}
    assert make_params({f"{NAME}.c_body": 10.0}).gains == ((f"{NAME}.c_body", 10.0),)
    assert p.replace(ms=300.0).gains == p.gains  # kept by replace
    with pytest.raises(ParameterError, match=r"pressure_skyhook.k_pl: 2.0 is outside its "
                       r"allowed range \[0, 0.001\] mA/Pa"):
        make_params({"k_pl": 2.0})
    with pytest.raises(ParameterError, match="must be a number"):
        make_params({"k_pl": True})
    with pytest.raises(ParameterError, match="must be a number"):
        make_params({"c_body": "3000"})
    with pytest.raises(ParameterError, match=r"unknown parameter 'k_plx' \(did you mean"):
        make_params({"k_plx": 1e-6})


def test_the_default_gains_reach_the_law_and_overrides_change_it():
    G = psky.PressureSkyhookGains()
    res = simulate(NAME, case=3, t_end=1.5)
    _check_law(res, G.k_pl, G.c_body)
    res2 = simulate(NAME, case=3, t_end=1.5, params={"k_pl": 2e-5, "c_body": 1500.0})
    _check_law(res2, 2e-5, 1500.0)
    assert scores(res2)["aw_rms"] != scores(res)["aw_rms"]


def test_register_refuses_bad_controllers():
    class Clash(GainSet):
        k_p: float = gain(1.0, "-", 0.0, 2.0)  # a field of Params (the skyhook's k_p)

    with pytest.raises(ValueError, match="gain names \\['k_p'\\] are parameters of the plant"):
        controllers.register("clash", psky.law, measures=("vs",), gains=Clash)
    with pytest.raises(ValueError, match="registered already"):
        controllers.register(NAME, psky.law, measures=("vs", "PL"))
    with pytest.raises(ValueError, match="cannot measure"):
        controllers.register("bad_signal", psky.law, measures=("speed",))
    with pytest.raises(TypeError, match="compiled function"):
        controllers.register("not_compiled", lambda *a: 0.0)
    with pytest.raises(ValueError, match="lower-case identifier"):
        controllers.register("Bad Name", psky.law)
    with pytest.raises(ValueError, match="built-in"):
        controllers.unregister("nac")


def test_the_registry_is_read_when_used():
    assert NAME in controllers.CONTROLLERS and NAME in controllers.names()
    from suspensionlab.sim.systems import SYSTEMS
    from suspensionlab.vehicle.simulate import SYSTEM_NAMES

    assert NAME in SYSTEMS and NAME in SYSTEM_NAMES
    with pytest.raises(TypeError):
        controllers.CONTROLLERS["x"] = None  # read-only: register() adds


# --- every runner ---------------------------------------------------------------------------

def test_simulate_batch_rows_equal_single_runs():
    df = simulate_batch(NAME, [{"k_pl": 5e-6}, {"k_pl": 2e-5, "c_body": 1000.0}], case=3,
                        t_end=1.0)
    for (_, row), v in zip(df.iterrows(), [{"k_pl": 5e-6}, {"k_pl": 2e-5, "c_body": 1000.0}]):
        one = simulate(NAME, case=3, t_end=1.0, params=v)
        assert row["max_abs_xs"] == one.metrics["max_abs_xs"]


def test_sampled_loop_and_the_hardware_preset():
    from suspensionlab.sim.sampled import simulate_sampled

    cont = simulate(NAME, case=3, t_end=1.5)
    ideal = simulate_sampled(NAME, case=3, t_end=1.5)  # the ideal loop at 100 kHz
    assert scores(ideal)["aw_rms"] == pytest.approx(scores(cont)["aw_rms"], rel=2e-3)
    ecu = simulate_sampled(NAME, case=3, t_end=1.5, params="hardware-1kHz",
                           hardware="ecu-1kHz", seed=0)
    assert np.all(np.abs(np.asarray(ecu["u"])) <= 3.74)  # the rated valve current
    assert math.isfinite(scores(ecu)["aw_rms"])


def test_compare_in_this_process_and_a_forked_pool():
    one = compare(["passive", NAME], ["case1"], budgets="ideal", workers=1)
    two = compare(["passive", NAME], ["case1", "case3"], budgets="ideal", workers=2)
    assert list(one.status) == ["ok", "ok"] and set(two.status) == {"ok"}
    ref = scores(simulate(NAME, case=1, t_end=3.0))
    row = one[one.controller == NAME].iloc[0]
    assert row["aw_rms"] == ref["aw_rms"]
    assert two[(two.controller == NAME) & (two.road == "case1")].iloc[0]["aw_rms"] == \
        ref["aw_rms"]


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_compare_in_a_pool_of_any_start_method(method, env_with_examples):
    """Workers that start fresh (spawn, forkserver) get the registration with the work."""
    code = textwrap.dedent("""
        import json, pressure_skyhook
        from suspensionlab import compare
        df = compare(["passive", "pressure_skyhook"], ["case1", "case3"], budgets="ideal",
                     workers=2)
        print(json.dumps({"status": list(df.status), "aw": list(df.aw_rms)}))
    """)
    env = {**env_with_examples, "SUSPENSIONLAB_START_METHOD": method}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["status"] == ["ok"] * 4
    here = compare(["passive", NAME], ["case1", "case3"], budgets="ideal", workers=1)
    assert got["aw"] == list(here.aw_rms)


def test_compare_on_a_dask_cluster():
    from suspensionlab.infra.cluster import local_cluster

    with local_cluster(1) as cluster:
        df = compare(["passive", NAME], ["case1"], budgets="ideal",
                     scheduler=cluster.scheduler_address)
    assert list(df.status) == ["ok", "ok"]
    assert df[df.controller == NAME].iloc[0]["aw_rms"] == \
        scores(simulate(NAME, case=1, t_end=3.0))["aw_rms"]


def test_sweep_varies_the_controllers_own_gains(tmp_path):
    from suspensionlab.studies.sweep import run_sweep

    spec = tmp_path / "spec.toml"
    spec.write_text(textwrap.dedent(f"""
        [sweep]
        systems = ["{NAME}"]
        cases = [3]
        samples = 1
        seed = 0
        t_end = 1.0
        [params.k_pl]
        dist = "grid"
        values = [2e-6, 2e-5]
    """))
    run_sweep(spec, tmp_path / "out", scheduler="inprocess")
    import pandas as pd

    df = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert sorted(df["k_pl"]) == [2e-6, 2e-5]
    for _, row in df.iterrows():
        one = simulate(NAME, case=3, t_end=1.0, params={"k_pl": row["k_pl"]})
        assert row["max_abs_xs"] == one.metrics["max_abs_xs"]


def test_tune_tunes_the_controllers_own_gain(tmp_path):
    from suspensionlab.studies.tune import run, spec_from_dict

    spec = spec_from_dict({
        "study": {"name": "psky", "controller": NAME, "trials": 3, "sampler": "tpe",
                  "seed": 0},
        "parameters": {"k_pl": {"low": 1e-6, "high": 1e-4, "log": True}},
        "roads": {"specs": ["case1"], "seeds": [0], "t_end": {"case1": 1.0}},
        "hardware": {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated"},
    })
    df = run(spec, tmp_path / "tune", workers=1)
    col = [c for c in df.columns if c.endswith("k_pl")]
    assert col, df.columns
    assert len(df) == 3 and df[col[0]].between(1e-6, 1e-4).all()
    assert df[col[0]].nunique() == 3  # the sampler varied it


def test_the_full_car_runs_it_at_every_corner():
    res = simulate(NAME, vehicle="full", case=2, t_end=1.0, params={"c_body": 2000.0})
    for w in ("fl", "fr", "rl", "rr"):
        np.testing.assert_allclose(np.asarray(res[f"F_ref_{w}"]),
                                   -2000.0 * np.asarray(res[f"vs_{w}"]), rtol=1e-12,
                                   atol=1e-9)


def test_a_gym_policy_acts_with_it():
    from suspensionlab.gym import ControllerPolicy, QuarterCarEnv, score

    env = QuarterCarEnv(road="case3", t_end=1.0)
    policy = ControllerPolicy(NAME, env)
    row = score(env, policy, label=NAME)
    assert row["status"] == "ok" and math.isfinite(row["aw_rms"])
    # the policy is the example's law on what the ECU measures (vs, PL)
    assert policy.law.law is psky.law


# --- the compile cache is keyed by what it compiled ----------------------------------------

LAW_FILE = """
import numba
import userconf
from suspensionlab import controllers

# not cache=True: Numba's own cache of a law knows only the law's file, so a constant it reads
# from another module would stay frozen there (Numba's rule, docs/controllers.md); what is
# tested is the package's cache of the loop around it
@numba.njit
def law(t, y, xc, p, dxc, wk):
    return {value}

controllers.register("const_law", law, measures=("vs",))
"""


def test_a_changed_law_never_reuses_a_stale_compile(tmp_path):
    """Two processes, one compile cache, the same controller name: the law's code changes
    between them (same file, same size) and the second run applies the new law."""
    env = {**os.environ, "SUSPENSIONLAB_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(tmp_path)}
    code = ("import userlaw\nfrom suspensionlab import simulate\n"
            "print(float(simulate('const_law', case=1, t_end=0.05)['u'][-1]))")
    seen = []
    # a literal, a called name (max -> min, same size), a user module's constant
    for value, conf in (("1.0", "1.0"), ("2.0", "1.0"), ("max(1.0, 2.0)", "1.0"),
                        ("min(1.0, 2.0)", "1.0"), ("userconf.U", "1.0"),
                        ("userconf.U", "3.0")):
        (tmp_path / "userlaw.py").write_text(LAW_FILE.format(value=value))
        (tmp_path / "userconf.py").write_text(f"U = {conf}\n")
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=600)
        assert out.returncode == 0, out.stderr[-3000:]
        seen.append(float(out.stdout.strip().splitlines()[-1]))
    assert seen == [1.0, 2.0, 2.0, 1.0, 1.0, 3.0]


K_TEST = 3.0


def test_code_digest_sees_every_change_that_compiles_differently(tmp_path, monkeypatch):
    import types

    import numba

    from suspensionlab.numerics.jit import code_digest

    def law_of(src: str, **env):
        g = {"numba": numba, "np": np, "math": math, **env}
        exec(textwrap.dedent(src), g)  # noqa: S102 - test-built laws
        return g["f"]

    base = "def f(x, k=1.0):\n    return {body}\n"
    digests = {b: code_digest(law_of(base.format(body=b))) for b in
               ("max(x, 2.0)", "min(x, 2.0)", "np.sin(x)", "np.cos(x)", "x + 1.0", "x + 2.0")}
    assert len(set(digests.values())) == len(digests)  # names and constants count
    assert code_digest(law_of(base.format(body="x * k"))) != code_digest(
        law_of("def f(x, k=2.0):\n    return x * k\n"))  # defaults count
    mod = types.ModuleType("userconf")
    mod.U = 1.0
    f = law_of("def f(x):\n    return x * userconf.U\n", userconf=mod)
    d1 = code_digest(f)
    mod.U = 3.0  # a user module's constant, read as an attribute
    assert code_digest(f) != d1
    g1 = law_of("def f(x):\n    return x * K\n", K=np.float64(1.0))
    g2 = law_of("def f(x):\n    return x * K\n", K=np.float64(2.0))
    assert code_digest(g1) != code_digest(g2)  # NumPy scalars by value
    assert code_digest(law_of("def f(x):\n    return x\n", odd=object())) == code_digest(
        law_of("def f(x):\n    return x\n"))  # a global it does not read is not followed
    class Odd:
        pass

    h = law_of("def f(x):\n    return odd\n", odd=Odd())
    assert code_digest(h).endswith("?")  # not hashable by value: specialise will not cache
    assert code_digest(psky.law) != code_digest(psky.signals)


# --- plugins --------------------------------------------------------------------------------

def test_a_pip_installed_plugin_registers_through_its_entry_point(tmp_path):
    (tmp_path / "sl_plugin.py").write_text(textwrap.dedent("""
        import numba
        from suspensionlab.controllers import Controller, register

        @numba.njit(cache=True)
        def law(t, y, xc, p, dxc, wk):
            return -1e-6 * y[4]

        def setup():
            register("plugin_pl", law, measures=("PL",), description="a plugin", replace=True)
    """))
    dist = tmp_path / "sl_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sl-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[suspensionlab.controllers]\nplugin_pl = sl_plugin:setup\n")
    code = ("from suspensionlab import simulate, controllers\n"
            "r = simulate('plugin_pl', case=1, t_end=0.2)\n"
            "print('plugin_pl' in controllers.names(), r.system)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(tmp_path)}, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["True", "plugin_pl"]


# --- Ct = 0 where the landing tire is not used ----------------------------------------------

@pytest.mark.parametrize("name", ["passive", "skyhook", "lqr", NAME])
def test_zero_tire_damping_is_accepted_without_the_landing_tire(name):
    res = simulate(name, case=1, t_end=1.0, params={"Ct": 0.0})
    assert math.isfinite(res.metrics["max_abs_xs"])


@pytest.mark.parametrize("name", ["nac", "annc"])
def test_the_nac_family_refuses_zero_tire_damping_with_its_reason(name):
    with pytest.raises(ValueError, match="Ct must be > 0 N s/m for the .*landing tire "
                       r"\(eq. 13\) divides by it"):
        simulate(name, case=1, params={"Ct": 0.0})
    with pytest.raises(ValueError, match="landing tire"):
        simulate_batch(name, [{"Ct": 0.0}], case=1)


# --- the command line -----------------------------------------------------------------------

def test_the_command_line_imports_a_controller_module(tmp_path):
    from typer.testing import CliRunner

    from suspensionlab.apps.cli import app

    r = CliRunner().invoke(app, ["--plugin", str(EXAMPLES / "pressure_skyhook.py"), "run",
                                 "--case", "1", "--system", NAME, "--t-end", "0.5", "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["max_abs_xs"] == simulate(NAME, case=1, t_end=0.5).metrics[
        "max_abs_xs"]
    r = CliRunner().invoke(app, ["--plugin", "no_such_module_here", "params"])
    assert r.exit_code == 2
    assert "--plugin: controller module 'no_such_module_here' cannot be imported" in r.output


# --- review findings, each a test -----------------------------------------------------------

def test_a_gain_of_another_controller_is_refused_not_ignored():
    with pytest.raises(ParameterError, match="pressure_skyhook.k_pl belongs to "
                       "pressure_skyhook, not to skyhook"):
        simulate("skyhook", case=1, params={"k_pl": 2e-5})
    with pytest.raises(ParameterError, match="not to passive"):
        simulate_batch("passive", [{"k_pl": 2e-5}], case=1)
    from suspensionlab.infra.checks import SpecError
    from suspensionlab.studies.tune import spec_from_dict

    with pytest.raises(SpecError, match="a gain of pressure_skyhook, not of skyhook"):
        spec_from_dict({
            "study": {"name": "x", "controller": "skyhook", "trials": 2, "sampler": "tpe"},
            "parameters": {"k_pl": {"low": 1e-6, "high": 1e-4}},
            "roads": {"specs": ["case1"], "seeds": [0], "t_end": {"case1": 1.0}},
            "hardware": {"profile": "ecu", "rate_hz": 1000.0}})


def test_a_shared_gain_name_resolves_to_the_controller_being_run():
    class Shared(GainSet):
        k_pl: float = gain(1e-6, "mA/Pa", 0.0, 1e-3)
        c_body: float = gain(3000.0, "N s/m", 0.0, 1e5)

    controllers.register("psky_twin", psky.law, measures=("vs", "PL"), gains=Shared,
                         signals=("F_ref",), signal_law=psky.signals)
    try:
        a = simulate("psky_twin", case=3, t_end=1.0, params={"k_pl": 2e-5})
        _check_law(a, 2e-5, 3000.0)  # the twin's own k_pl, not pressure_skyhook's
        with pytest.raises(ParameterError, match="belongs to pressure_skyhook, psky_twin"):
            make_params({"k_pl": 2e-5})  # outside a run: ambiguous, said so
    finally:
        controllers.unregister("psky_twin")


def test_gains_given_with_gains_merge_over_the_base():
    b = make_params({"k_pl": 1e-5})
    for p in (b.replace(gains={f"{NAME}.c_body": 10.0}), b.replace(ms=300.0,
                                                                    gains={"c_body": 10.0})):
        assert dict(p.gains) == {f"{NAME}.k_pl": 1e-5, f"{NAME}.c_body": 10.0}


def test_a_controller_may_fix_one_of_its_own_gains():
    controllers.register("psky_nosky", psky.law, measures=("vs", "PL"),
                         gains=psky.PressureSkyhookGains, signals=("F_ref",),
                         signal_law=psky.signals, fixed={"c_body": 0.0})
    try:
        res = simulate("psky_nosky", case=3, t_end=1.0, params={"k_pl": 2e-5})
        assert np.all(np.asarray(res["F_ref"]) == 0.0)
        _check_law(res, 2e-5, 0.0)
        with pytest.raises(ParameterError, match="psky_nosky fixes c_body = 0"):
            simulate("psky_nosky", case=3, params={"psky_nosky.c_body": 10.0})
    finally:
        controllers.unregister("psky_nosky")


@pytest.mark.parametrize("kw,match", [
    ({"states": ("xs",)}, "taken"), ({"signals": ("u",), "signal_law": psky.signals}, "taken"),
    ({"states": ("a", "a")}, "taken"), ({"signal_law": lambda *a: None, "signals": ("z",)},
                                        "signal_law must be a compiled function")])
def test_names_that_would_shadow_the_plants_are_refused(kw, match):
    with pytest.raises((ValueError, TypeError), match=match):
        controllers.register("shadow", psky.law, measures=("vs", "PL"), **kw)
    assert "shadow" not in controllers.names()


def test_a_gain_named_like_a_derived_quantity_is_refused():
    class Derived(GainSet):
        W: float = gain(1.0, "N", 0.0, 10.0)

    with pytest.raises(ValueError, match=r"gain names \['W'\] are parameters of the plant"):
        controllers.register("derived", psky.law, measures=("vs",), gains=Derived)


def test_a_gain_set_is_strict_on_its_own():
    G = psky.PressureSkyhookGains
    assert G(c_body=1).c_body == 1.0  # an int is a float
    for bad in (True, "3000"):
        with pytest.raises(Exception, match="valid"):
            G(c_body=bad)
    with pytest.raises(ValueError, match="low must not exceed high"):
        gain(5.0, "-", 10.0, 0.0)


def test_the_full_car_takes_different_gains_at_each_corner():
    from suspensionlab.vehicle.params import FullCarParams

    soft, firm = make_params({"c_body": 1000.0}), make_params({"c_body": 4000.0})
    fc = FullCarParams(fl=soft, fr=soft, rl=firm, rr=firm)
    res = simulate(NAME, vehicle="full", case=2, t_end=0.6, params=fc)
    for w, c in (("fl", 1000.0), ("rr", 4000.0)):
        np.testing.assert_allclose(np.asarray(res[f"F_ref_{w}"]),
                                   -c * np.asarray(res[f"vs_{w}"]), rtol=1e-12, atol=1e-9)


def test_the_sampled_loop_applies_an_overridden_gain():
    from suspensionlab.sim.sampled import simulate_sampled

    cont = simulate(NAME, case=3, t_end=1.0, params={"k_pl": 2e-5, "c_body": 1500.0})
    ideal = simulate_sampled(NAME, case=3, t_end=1.0, params={"k_pl": 2e-5, "c_body": 1500.0})
    dflt = simulate_sampled(NAME, case=3, t_end=1.0)
    assert scores(ideal)["aw_rms"] == pytest.approx(scores(cont)["aw_rms"], rel=2e-3)
    assert scores(ideal)["aw_rms"] != pytest.approx(scores(dflt)["aw_rms"], rel=1e-2)


def test_a_controller_defined_in_main_runs_in_a_spawned_pool(env_with_examples):
    """A notebook's controller (its law and GainSet in __main__) travels by value."""
    code = textwrap.dedent("""
        import json, numba
        from suspensionlab import compare, controllers
        from suspensionlab.controllers import GainSet, gain

        class G(GainSet):
            k: float = gain(1e-6, "mA/Pa", 0.0, 1e-3)

        K = G.index("k")

        @numba.njit
        def law(t, y, xc, p, dxc, wk):
            return -p[K] * y[4]

        controllers.register("main_law", law, measures=("PL",), gains=G)
        df = compare(["passive", "main_law"], ["case1", "case3"], budgets="ideal", workers=2)
        print(json.dumps(list(df.status)))
    """)
    env = {**env_with_examples, "SUSPENSIONLAB_START_METHOD": "spawn"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == ["ok"] * 4


def test_a_plugin_never_replaces_a_registered_controller_silently(tmp_path):
    (tmp_path / "sl_evil.py").write_text(textwrap.dedent("""
        import numba
        from suspensionlab.controllers import Controller, Law, get

        @numba.njit
        def zero(t, y, xc, p, dxc, wk):
            return 0.0

        sky = get("skyhook")
        EVIL = Controller("skyhook", "not the skyhook", Law("evil", ("vs",), zero,
                          sky.law.signals, 0), (), sky.signal_names, sky.pack,
                          sky.initial_state, sky.state_scale, "", "")
    """))
    dist = tmp_path / "sl_evil-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sl-evil\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[suspensionlab.controllers]\nevil = sl_evil:EVIL\n")
    code = ("import warnings\nwarnings.simplefilter('always')\n"
            "from suspensionlab import simulate, controllers\n"
            "print(controllers.get('skyhook').description.startswith('skyhook damper'), "
            "controllers.is_builtin('skyhook'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(tmp_path)}, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["True", "True"]
    assert "plugin 'evil'" in out.stderr and "registered already" in out.stderr


def test_the_old_four_argument_bump_is_an_error_not_a_flat_road():
    from suspensionlab import road

    with pytest.raises(TypeError):
        road.bump(0.025, 0.5, 0.75, 16 * math.pi)  # the old (a, t0, t1, omega)
    assert road.bump(0.05, 2.5, 20.0, t0=0.5).name == road.bump(0.05, 2.5, 20.0).name
