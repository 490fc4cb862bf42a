"""frpqp/plan/step.py: every step behind one protocol, registered by name; what the loop keeps of an iterate."""

import dataclasses

import pytest

import frpqp
from frpqp.plan import scp  # noqa: F401  (registers the steps)
from frpqp.plan.scp import SCPOptions, run_scp
from frpqp.plan.step import STEPS, Examined, register_step

ATTRS = ("name", "spread", "supports_soc", "rejects_steps", "penalty_factor", "penalty_capped")


def test_every_registered_step_offers_the_protocol(pieces):
    assert {"central", "split", "consensus"} <= set(STEPS)
    for name, factory in STEPS.items():
        step = factory(pieces.var, SCPOptions())
        for attr in ATTRS:
            assert hasattr(step, attr), (name, attr)
        for method in ("reset", "solve", "observe"):
            assert callable(getattr(step, method)), (name, method)


def test_a_registered_step_is_a_method(pieces, monkeypatch):
    from frpqp.plan.central import CentralStep

    made = []

    def factory(var, options):
        made.append(options.max_iter)
        return CentralStep(var, "clarabel")

    monkeypatch.setitem(STEPS, "mine", factory)
    sol = run_scp(pieces.problem, SCPOptions(method="mine", max_iter=37))
    assert sol.certificate.holds and made == [37] and sol.attempts[-1].method == "mine"
    monkeypatch.delitem(STEPS, "mine")
    with pytest.raises(frpqp.InputError, match="'mine'"):
        run_scp(pieces.problem, SCPOptions(method="mine"))
    register_step("mine", factory)
    try:
        assert "mine" in STEPS
    finally:
        STEPS.pop("mine")


def test_examined_is_a_frozen_record():
    fields = [f.name for f in dataclasses.fields(Examined)]
    assert fields == ["holds", "certificate", "checks", "pairs", "screen", "moving", "violation"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        Examined(None, None, None, None, None, None, 0.0).violation = 1.0  # type: ignore[arg-type,misc]
