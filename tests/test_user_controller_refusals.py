"""A user's controller that the loop would run wrongly is refused at register(), with its
reason (issue 20, item 20)."""

import numba
import pytest

from suspensionlab.controllers import get, register, unregister
from suspensionlab.controllers.base import Controller, Law, no_projection, no_signals
from suspensionlab.controllers.registry import names, undeclared_reads


@numba.njit
def _constant(t, y, xc, p, dxc, wk):
    return 100.0


@numba.njit
def _compares_vu(t, y, xc, p, dxc, wk):
    return 50.0 if y[3] > 0.0 else -50.0  # vu, y[3]: NaN if undeclared, so always -50


VU = 3


@numba.njit
def _reads_vu_by_name(t, y, xc, p, dxc, wk):
    return 10.0 * y[1] - 10.0 * y[VU]


def _plain(t, y, xc, p, dxc, wk):
    return 0.0


@numba.njit
def _five_args(t, y, xc, p, dxc):
    return 0.0


def _controller(name, law):
    sky = get("skyhook")
    return Controller(name, "test", law, (), (), sky.pack, sky.initial_state,
                      sky.state_scale, "", "")


@pytest.fixture
def cleanup():
    yield
    for n in ("mine", "cmp", "plain"):
        if n in names():
            unregister(n)


def test_a_law_named_like_a_builtins_law_is_refused(cleanup):
    law = Law("skyhook", ("vs",), _constant, no_signals, 0)
    with pytest.raises(ValueError, match="mine: its law is named 'skyhook'"):
        register(_controller("mine", law))
    assert "mine" not in names()


def test_a_builtins_own_law_under_a_new_name_is_an_ablation_and_allowed(cleanup):
    register(_controller("mine", get("skyhook").law))
    assert get("mine").law is get("skyhook").law


def test_a_law_that_compares_an_undeclared_signal_is_refused(cleanup):
    with pytest.raises(ValueError, match=r"cmp: the law reads vu .* declares only \(vs\)"):
        register("cmp", _compares_vu, measures=("vs",))
    with pytest.raises(ValueError, match="reads vu"):
        register("cmp", _reads_vu_by_name, measures=("vs",))
    register("cmp", _reads_vu_by_name, measures=("vs", "vu"))  # declared: fine


def test_undeclared_reads_sees_every_branch():
    assert undeclared_reads(_compares_vu, ()) == ["vu"]
    assert undeclared_reads(_reads_vu_by_name, ("vs",)) == ["vu"]
    assert undeclared_reads(get("hinf").law.law, ()) == ["xs", "vs", "xu", "PL"]


@pytest.mark.parametrize("law, match", [(_plain, "law must be a compiled function"),
                                        (_five_args, "law takes 5 arguments")])
def test_an_uncompiled_or_misshapen_law_in_a_controller_is_refused(cleanup, law, match):
    with pytest.raises(TypeError, match=match) as err:
        register(_controller("plain", Law("plain", ("vs",), law, no_signals, 0,
                                          no_projection)))
    assert "\n" not in str(err.value)
    with pytest.raises(TypeError, match=match.replace("law ", "law ")):
        register("plain", law, measures=("vs",))
