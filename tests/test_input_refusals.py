"""Inputs that used to run silently wrong are refused up front, with one line naming the
field (issue 20, items 4, 17 and 18): a missing optional extra in every command that takes
controllers, names that differ only in case, current limits <= 0 in a tune spec."""

import copy
import sys
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from suspensionlab.apps.cli import app
from suspensionlab.controllers import hinf
from suspensionlab.infra.checks import SpecError
from suspensionlab.studies.compare import plan
from suspensionlab.studies.tune.spec import spec_from_dict

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY = tomllib.loads((EXAMPLES / "tune_tiny.toml").read_text())
MESSAGE = 'the hinf controller needs slycot (GPL, an optional extra): pip install ' \
          '"suspensionlab[hinf]"'


@pytest.fixture
def no_slycot(monkeypatch):
    """An environment without slycot (and with no cached design)."""
    monkeypatch.setitem(sys.modules, "slycot", None)  # `import slycot` raises ImportError
    monkeypatch.setattr(hinf, "_CACHE", {})


def _tiny(**changes) -> dict:
    d = copy.deepcopy(TINY)
    for path, value in changes.items():
        *head, last = path.split("__")
        node = d
        for k in head:
            node = node.setdefault(k, {})
        node[last] = value
    return d


# ------------------------------------------------------------- item 4: a missing extra

def test_compare_without_slycot_is_refused_with_runs_message(no_slycot):
    runner = CliRunner()
    ref = runner.invoke(app, ["run", "--system", "hinf", "--case", "1", "--t-end", "0.5"])
    r = runner.invoke(app, ["compare", "--controllers", "passive,hinf", "--roads", "case1",
                            "--budgets", "ideal", "--workers", "1"])
    assert r.exit_code == ref.exit_code == 2
    assert r.stderr.strip() == ref.stderr.strip()
    assert MESSAGE in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_every_runner_that_takes_controllers_refuses_hinf_without_slycot(no_slycot):
    from suspensionlab import Params
    from suspensionlab.studies import robustness
    from suspensionlab.studies.sweep import SweepSection

    with pytest.raises(ValueError, match="needs slycot"):
        plan("passive,hinf", "case1")
    with pytest.raises(SpecError, match=r"spec.study.controller: the hinf controller needs "
                       "slycot"):
        spec_from_dict(_tiny(study__controller="hinf", parameters={
            "hinf_noise": {"low": 0.01, "high": 0.1}}))
    with pytest.raises(ValueError, match="needs slycot"):
        SweepSection(systems=["passive", "hinf"], cases=[1])
    with pytest.raises(ValueError, match="needs slycot"):
        robustness.run([("h", "hinf", Params())], ["case1"], n=2, workers=1)


def test_a_gym_policy_of_hinf_without_slycot_is_refused(no_slycot):
    import suspensionlab.gym as sg

    env = sg.QuarterCarEnv(road="case1", t_end=0.1)
    with pytest.raises(ImportError, match="needs slycot"):
        sg.ControllerPolicy("hinf", env)


# ------------------------------------------------------- item 17: case, current limits

@pytest.mark.parametrize("controllers, roads, match", [
    ("passive,PASSIVE", "case1", "controllers: 'PASSIVE' and 'passive' are one"),
    ("passive", "case1,CASE1", "roads: 'CASE1' and 'case1' are one"),
    ("passive", "iso:C@20:len=20,ISO:c@20:LEN=20", "roads: 'ISO:c@20:LEN=20' and"),
    ("passive", "iso:C@20:len=20:seed=1,iso:C@20:seed=1:len=20",
     "'iso:C@20:seed=1:len=20' is the road 'iso:C@20:len=20:seed=1' again"),
])
def test_names_differing_only_in_case_are_refused_not_run_twice(controllers, roads, match):
    with pytest.raises(ValueError, match=match):
        plan(controllers, roads)


def test_a_tune_spec_road_given_twice_in_two_cases_is_refused():
    with pytest.raises(SpecError, match=r"roads.specs\[1\]: 'CASE1' given twice"):
        spec_from_dict(_tiny(roads__specs=["case1", "CASE1"], roads__t_end={}))


@pytest.mark.parametrize("value", [-5.0, 0.0, 0])
def test_a_tune_current_limit_at_or_below_zero_is_refused(value):
    with pytest.raises(SpecError, match="spec.constraints.current_limit_mA"):
        spec_from_dict(_tiny(constraints__current_limit_mA=value))
    with pytest.raises(SpecError, match="spec.hardware.u_max_mA"):
        spec_from_dict(_tiny(hardware__u_max_mA=value))
